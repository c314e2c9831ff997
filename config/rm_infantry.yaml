# An RoboMaster-size balance infantry (about 13.4 kg). Sources of every number: docs/robots.md.
# Lumped planar model: masses and inertias of both sides together.
name: rm_infantry

# Five-bar legs (kinematics/, docs/kinematics.md). Link lengths: the RM-size preset of issue 3
# (thigh 0.15 m, shank 0.27 m, motor spacing 0.15 m; the Reborn/PolarBear class of
# shared/reference/wheel-leg-practice.md section 3.3). Joint limits, zero offsets, directions
# and the per-motor torque bound are NOT published: documented bring-up defaults (knees out;
# limits symmetric about the vertical leg, phi4 = pi - phi1, wide enough for 0.11..0.35 m; right
# leg the mirror image of the left). Motor signs and zeros: can.motors direction and
# zero_offset_rad only (encoders zeroed so that the joint angle equals the five-bar angle).
five_bar:
  l1_m: 0.15                        # AB, rear thigh
  l2_m: 0.27                        # BC, rear shank
  l3_m: 0.27                        # DC, front shank
  l4_m: 0.15                        # ED, front thigh
  l5_m: 0.15                        # AE, hip motor spacing
  assembly_mode: knees_out
  phi1_limits_rad: [1.40, 3.70]     # derived bring-up range (docs/robots.md "Joint-angle limits")
  phi4_limits_rad: [-0.558407346, 1.741592654]   # mirror of phi1: pi - 3.70, pi - 1.40
  joint_torque_max_nm: 20.0         # default per DM8009-class hip, with room below its peak
  # No-load speed of the hip motor's torque-speed line: 40 rad/s, the value shared/reference/
  # jump-planning.md section 7 assumes for this very robot (13.4 kg, 20 N*m, 40 rad/s row). It is
  # an ASSUMPTION: the DM-J8009-2EC datasheet curve at the pack voltage is not in shared/reference
  # (its MIT VMAX register, 45 rad/s, is a scaling range); replace it with the datasheet value.
  joint_no_load_speed_radps: 40.0

# Which CAN motor (a key of can.motors below) drives which joint of each leg (robot/,
# docs/robots.md). Joint 1 is the rear hip motor A (five-bar angle phi1), joint 4 the front hip
# motor E (phi4). The motor's sign and zero are its can.motors direction and zero_offset_rad,
# the only motor -> joint mapping: positive = phi increasing in the five-bar frame (both legs
# described in the same frame, docs/kinematics.md) and, for a wheel, rolling the robot forward.
legs:
  left: {joint1_motor: left_hip_back, joint4_motor: left_hip_front, wheel_motor: left_wheel}
  right: {joint1_motor: right_hip_back, joint4_motor: right_hip_front, wheel_motor: right_wheel}

dynamics:
  gravity_mps2: 9.81
  wheel:
    radius_m: 0.076                 # Reborn / origincy111 wheel (wheel-leg-practice.md section 4)
    mass_kg: 1.6                    # two MF9025 hub-motor wheels (can: below), 0.8 kg each (estimate)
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

# Onboard runtime (runtime/, docs/runtime.md): balance law, auxiliary loops, mode thresholds.
# yaw/roll gains and the fallen damping are not given: derived from the masses (docs/runtime.md).
control:
  balance: lqr                      # lqr | mpc (u0 + K_mpc (x - x0) of a fresh plan, else LQR)
  # The loop's DARE weights: lqr.r = [1, 0.25] (Reborn's) leaves 3.2 ms of latency margin at
  # L0 = 0.11 m at 500 Hz, under the 4 ms target; r = [10, 4] gives 8.1 ms (docs/runtime.md 11).
  balance_weights: {q: [160, 160, 200, 120, 2000, 50], r: [10, 4]}
  wheel_stator: link2               # wheel motor on the rear shank BC (as the sim/ model)
  latency_compensation_periods: 1   # feedback is one 500 Hz CAN cycle old: predicted forward
  leg_length_range_m: [0.158, 0.35]  # the shortest legs reach only +-0.08 rad of hip angle
  stand_leg_length_m: 0.23
  leg_length: {natural_frequency_radps: 30, damping_ratio: 1.0, max_rate_mps: 0.2}
  anti_split: {stiffness_ratio: 5.0, damping_ratio: 0.7}
  speed: {max_mps: 1.0, max_accel_mps2: 1.0, max_position_error_m: 0.3}
  mpc: {max_age_s: 0.05, blend_s: 0.02, linear_solver: suitesparse}  # issue 12: the fast path
  planner: {linear_solver: suitesparse}  # 2x2-block LDL': faster than mumps (docs/bench.md)
  modes: {fall_pitch_rad: 0.6, fall_leg_angle_rad: 0.9, fall_roll_rad: 1.0, motor_max_age_s: 0.01,
          imu_max_age_s: 0.01, operator_max_age_s: 0.25}

# CAN buses and motors, read by drivers::CanConfig (docs/drivers.md). RM-size layout of SMBU
# PolarBear StandardRobot++ (wheel-leg-practice.md section 2 F: DM8009 joints in MIT mode and
# LK MF9025 hub wheels; USTB Reborn, section 2 C, also drives MF9025 hub wheels): one bus per
# side with two DM8009 hips and one MF9025, all replying to one command per cycle. Loop rate
# 500 Hz (PolarBear and ARUW run 500 Hz): per bus 3 x (command + reply) x 500 = 3000 frames/s
# = 33 % nominal / 41 % worst-case stuffing. DM8009 {12.5, 45, 54} from the official damiao.h
# table (read back at start-up). MF9025: 0xA1 torque current, 33/4096 A per LSB (protocol
# V2.35, reference section 3), clamped at +-2000 as Reborn does; torque constant 0.635 N*m/A
# from Reborn's iq = T / 0.00512 (0.00512 N*m per LSB / (33/4096) A per LSB): no datasheet
# value, identify it on the robot. The model's wheels (dynamics.wheel) are these direct-drive
# hub motors: no gearbox, no reflected rotor inertia. Directions: the right side is
# mirror-mounted (-1); check each sign on the robot before the first enable (docs/robots.md).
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
    left_wheel: {protocol: lk_tech, model: MF9025, bus: left, motor_id: 1, direction: 1,
                 torque_constant_nm_per_a: 0.635, amps_per_lsb: 0.008056640625,
                 iq_limit_raw: 2000, torque_limit_nm: 5.0, watchdog_s: 0.01}
    right_hip_front: {protocol: dm_mit, model: DM-J8009-2EC, bus: right, can_id: 0x03, master_id: 0x13,
                      direction: -1, torque_limit_nm: 20.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                      position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 54}
    right_hip_back: {protocol: dm_mit, model: DM-J8009-2EC, bus: right, can_id: 0x04, master_id: 0x14,
                     direction: -1, torque_limit_nm: 20.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                     position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 54}
    right_wheel: {protocol: lk_tech, model: MF9025, bus: right, motor_id: 2, direction: -1,
                  torque_constant_nm_per_a: 0.635, amps_per_lsb: 0.008056640625,
                  iq_limit_raw: 2000, torque_limit_nm: 5.0, watchdog_s: 0.01}
