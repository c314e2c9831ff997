# An RoboMaster-size balance infantry (about 13.4 kg). Sources of every number: docs/robots.md.
# Lumped planar model: masses and inertias of both sides together.
name: rm_infantry

# Five-bar legs (kinematics/, docs/kinematics.md). Link lengths: the RM-size preset of issue 3
# (thigh 0.15 m, shank 0.27 m, motor spacing 0.15 m; the Reborn/PolarBear class of
# shared/reference/wheel-leg-practice.md section 3.3). Joint limits, zero offsets, directions and the per-motor
# torque bound are NOT published: documented bring-up defaults (knees out; limits symmetric
# about the vertical leg, phi4 = pi - phi1, wide enough for 0.11..0.35 m; motor angle = five-bar
# angle; right leg the mirror image of the left).
five_bar:
  l1_m: 0.15                        # AB, rear thigh
  l2_m: 0.27                        # BC, rear shank
  l3_m: 0.27                        # DC, front shank
  l4_m: 0.15                        # ED, front thigh
  l5_m: 0.15                        # AE, hip motor spacing
  assembly_mode: knees_out
  phi1_limits_rad: [1.40, 3.70]     # default; phi1 = 1.40 is near full extension
  phi4_limits_rad: [-0.558407346, 1.741592654]   # mirror of phi1: pi - 3.70, pi - 1.40
  joint_torque_max_nm: 20.0         # default per DM8009-class hip, with room below its peak
  left:
    joint1: {zero_offset_rad: 0.0, direction: 1}   # default: motor angle = phi1
    joint4: {zero_offset_rad: 0.0, direction: 1}   # default: motor angle = phi4
  right: {mirror: true}             # same motors mounted mirrored: directions flip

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

# CAN buses and motors, read by drivers::CanConfig (docs/drivers.md). RM-size layout as in
# SMBU PolarBear StandardRobot++ (DM8009 joints, wheel-leg-practice.md section 2 row F) with
# DJI M3508 + C620 wheels (taproot/rm_control constants: gearbox 3591/187, 0.3 N*m/A at the
# output, +-20 A): one bus per side with two DM8009 hips and one C620 (ESC id 1, group frame
# 0x200, feedback 0x201 streamed at 1 kHz). Loop rate 500 Hz (PolarBear and ARUW run 500 Hz):
# per bus 2 x (command + reply) x 500 + 500 group frames + 1000 C620 feedback = 3500 frames/s
# = 39 % nominal / 47 % worst-case stuffing. DM8009 {12.5, 45, 54} from the official damiao.h
# table (read back at start-up). Right side mirror-mounted (-1): check on the robot.
can:
  loop_rate_hz: 500
  max_bus_load: 0.8
  buses:
    left: {interface: can0, bitrate_bps: 1000000}
    right: {interface: can1, bitrate_bps: 1000000}
  motors:
    left_hip_front: {protocol: dm_mit, model: DM-J8009-2EC, bus: left, can_id: 0x01, master_id: 0x11,
                     direction: 1, torque_limit_nm: 20.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                     position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 54}
    left_hip_back: {protocol: dm_mit, model: DM-J8009-2EC, bus: left, can_id: 0x02, master_id: 0x12,
                    direction: 1, torque_limit_nm: 20.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                    position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 54}
    left_wheel: {protocol: dji_c620, model: M3508, bus: left, esc_id: 1, direction: 1,
                 gear_ratio: 19.20320855614973, torque_constant_nm_per_a: 0.3,
                 torque_limit_nm: 5.0, watchdog_s: 0.01, feedback_rate_hz: 1000}
    right_hip_front: {protocol: dm_mit, model: DM-J8009-2EC, bus: right, can_id: 0x03, master_id: 0x13,
                      direction: -1, torque_limit_nm: 20.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                      position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 54}
    right_hip_back: {protocol: dm_mit, model: DM-J8009-2EC, bus: right, can_id: 0x04, master_id: 0x14,
                     direction: -1, torque_limit_nm: 20.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                     position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 54}
    right_wheel: {protocol: dji_c620, model: M3508, bus: right, esc_id: 1, direction: -1,
                  gear_ratio: 19.20320855614973, torque_constant_nm_per_a: 0.3,
                  torque_limit_nm: 5.0, watchdog_s: 0.01, feedback_rate_hz: 1000}
