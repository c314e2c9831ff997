# An RoboMaster-size balance infantry (about 13.4 kg). Sources of every number: docs/robots.md.
# Lumped planar model: masses and inertias of both sides together.
name: rm_infantry

dynamics:
  gravity_mps2: 9.81
  wheel:
    radius_m: 0.076                 # Reborn / origincy111 wheel (wheel-leg-practice.md section 4)
    mass_kg: 1.6                    # two hub wheels (MF9025-class), 0.8 kg each (estimate)
    inertia: {model: solid_disk}
  leg:
    mass_kg: 1.2                    # two five-bar legs, 0.6 kg each (estimate)
    com_ratio: 0.5                  # uniform-rod virtual leg, as the seed models it
    inertia: {model: rod_with_width, width_m: 0.05}
  body:
    mass_kg: 10.6                   # 13.4 kg total - 1.6 kg wheels - 1.2 kg legs
    com_offset_m: 0.03              # hip axis to body CoM (estimate)
    inertia: {model: box, length_m: 0.42, height_m: 0.18}
  leg_length_range_m: [0.11, 0.35]  # PolarBear / tulingzt usable range

limits:
  wheel_torque_max_nm: 10.0         # two wheels at 5 N*m each
  hip_torque_max_nm: 30.0           # lumped Tp, DM8009-class joints
  theta_max_rad: 0.8
  phi_max_rad: 0.5

lqr:
  q: [160, 160, 200, 120, 2000, 50] # USTB Reborn k_calc (wheel-leg-practice.md section 3.2)
  r: [1, 0.25]
  schedule_step_m: 0.01
  fit_degree: 3
