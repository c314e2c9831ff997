# DM-balanceV1 desktop wheel-legged robot: the robot of seed 001 section 4.1.3 `get_k_length`.
# Sources of every number: docs/robots.md. The model is the seed's lumped planar robot (both
# wheels and both legs act as one); units are in the key names.
name: dm_balance

# Five-bar legs (kinematics/, docs/kinematics.md). Link lengths: DM-balanceV1 (seed 001 section
# 4.2 robot, docs/robots.md): l1 = l4 = 0.075, l2 = l3 = 0.14, l5 = 0.08 m. Joint limits, zero
# offsets, directions and the per-motor torque bound are NOT published for this robot: these are
# documented bring-up defaults (knees out; limits symmetric about the vertical leg,
# phi4 = pi - phi1, wide enough for the 0.065..0.18 m range below; right leg the mirror image
# of the left). Motor signs and zeros: can.motors direction / zero_offset_rad only (encoders
# zeroed so that the joint angle equals the five-bar angle, docs/robots.md).
five_bar:
  l1_m: 0.075                       # AB, rear thigh
  l2_m: 0.14                        # BC, rear shank
  l3_m: 0.14                        # DC, front shank
  l4_m: 0.075                       # ED, front thigh
  l5_m: 0.08                        # AE, hip motor spacing
  assembly_mode: knees_out          # as all test vectors of wheel-leg-practice.md section 3.3
  phi1_limits_rad: [1.40, 3.70]     # derived bring-up range (docs/robots.md "Joint-angle limits")
  phi4_limits_rad: [-0.558407346, 1.741592654]   # mirror of phi1: pi - 3.70, pi - 1.40
  joint_torque_max_nm: 3.0          # DM-bot clamps each DM4310 hip at 3 N*m
  # DM-J4310-2EC at 24 V: no-load speed 200 rpm = 20.94 rad/s at the output (Damiao J4310-2EC
  # V1.1 user manual, specification table; not in shared/reference: check it on the motor). Its
  # MIT VMAX register (30 rad/s, motor-can-protocols.md) is a scaling range, not this value.
  joint_no_load_speed_radps: 20.94

# Which CAN motor (a key of can.motors below) drives which joint of each leg (robot/,
# docs/robots.md). Joint 1 is the rear hip motor A (five-bar angle phi1), joint 4 the front hip
# motor E (phi4). The motor's sign and zero are its can.motors direction and zero_offset_rad,
# the only motor -> joint mapping: positive = phi increasing in the five-bar frame (both legs
# described in the same frame, docs/kinematics.md) and, for a wheel, rolling the robot forward.
legs:
  left: {joint1_motor: left_hip_back, joint4_motor: left_hip_front, wheel_motor: left_wheel}
  right: {joint1_motor: right_hip_back, joint4_motor: right_hip_front, wheel_motor: right_wheel}

dynamics:
  gravity_mps2: 9.8                 # seed get_k_length: g = 9.8
  wheel:
    radius_m: 0.0603                # R1
    mass_kg: 0.6                    # mw1
    inertia: {model: solid_disk}    # Iw1 = 0.5 mw1 R1^2
  leg:
    mass_kg: 0.045                  # mp1
    com_ratio: 0.5                  # L1 = LM1 = leg_length / 2
    inertia: {model: rod_with_width, width_m: 0.048}   # Ip1 = mp1 ((L1 + LM1)^2 + 0.048^2) / 12
  body:
    mass_kg: 1.44                   # M1
    com_offset_m: 0.011             # l1
    inertia: {model: box, length_m: 0.135, height_m: 0.066}  # IM1 = M1 (0.135^2 + 0.066^2) / 12
  leg_length_range_m: [0.065, 0.18] # DM-bot ps2_task.c leg-command clamp

limits:
  wheel_torque_max_nm: 2.0          # two DM6215 wheels clamped at 1 N*m each (DM-bot)
  hip_torque_max_nm: 4.0            # lumped Tp: DM4310 joints clamped at 3 N*m, leaving room for F
  theta_max_rad: 0.8                # planning bound on the leg angle
  phi_max_rad: 0.5                  # planning bound on body pitch

lqr:
  q: [1, 0.07, 10, 5, 300, 0.6]     # seed get_k_length: Q = diag([1 0.07 10 5 300 0.6])
  r: [20, 1]                        # seed get_k_length: R = [20 0; 0 1]
  schedule_step_m: 0.005            # K(L0) sampled every 5 mm over leg_length_range_m
  fit_degree: 3                     # cubic, as the seed's companion script (get_k.m)

# Onboard runtime (runtime/, docs/runtime.md): balance law, auxiliary loops, mode thresholds.
# yaw/roll gains and the fallen damping are not given: derived from the masses (docs/runtime.md).
control:
  balance: lqr                      # lqr | mpc (u0 + K_mpc (x - x0) of a fresh plan, else LQR)
  wheel_stator: link2               # wheel motor on the rear shank BC (as the sim/ model)
  latency_compensation_periods: 1   # feedback is one 500 Hz CAN cycle old: predicted forward
  leg_length_range_m: [0.088, 0.18]  # the shortest legs reach only +-0.15 rad of hip angle
  stand_leg_length_m: 0.1225
  leg_length: {natural_frequency_radps: 30, damping_ratio: 1.0, max_rate_mps: 0.2}
  anti_split: {stiffness_ratio: 5.0, damping_ratio: 0.7}
  speed: {max_mps: 1.0, max_accel_mps2: 1.0, max_position_error_m: 0.3}
  mpc: {max_age_s: 0.05, blend_s: 0.02, linear_solver: suitesparse}  # issue 12: the fast path
  planner: {linear_solver: suitesparse}  # 2x2-block LDL': faster than mumps (docs/bench.md)
  modes: {fall_pitch_rad: 0.6, fall_leg_angle_rad: 0.9, fall_roll_rad: 1.0, motor_max_age_s: 0.01,
          imu_max_age_s: 0.01, operator_max_age_s: 0.25}

# CAN buses and motors, read by drivers::CanConfig (docs/drivers.md). Layout of DM-bot
# (Burppp/DM-bot, User/APP/chassisR_task.c header comment; wheel-leg-practice.md section 4):
# one FDCAN bus per side, run as classic CAN at 1 Mbit/s, with two DM4310 hip joints and one
# DM6215 hub motor in MIT mode. Loop rate 500 Hz: 3 commands + 3 replies per cycle and bus =
# 3000 frames/s = 33 % nominal / 41 % worst-case stuffing (1 kHz would be 81 % worst case and
# fail the 80 % check). DM limits = the motors' default PMAX/VMAX/TMAX registers (official
# damiao.h table / Seeed J4310 spec; DM-H6215 {12.5, 45, 10} is unverified): the driver reads
# the registers back and refuses to enable a motor whose registers differ. Directions: the
# right side is mirror-mounted (-1); check each sign on the robot before the first enable.
can:
  loop_rate_hz: 500
  max_bus_load: 0.8
  buses:
    left: {interface: can0, bitrate_bps: 1000000}
    right: {interface: can1, bitrate_bps: 1000000}
  motors:
    left_hip_front: {protocol: dm_mit, model: DM-J4310-2EC, bus: left, can_id: 0x01, master_id: 0x11,
                     direction: 1, torque_limit_nm: 3.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                     position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}
    left_hip_back: {protocol: dm_mit, model: DM-J4310-2EC, bus: left, can_id: 0x02, master_id: 0x12,
                    direction: 1, torque_limit_nm: 3.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                    position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}
    left_wheel: {protocol: dm_mit, model: DM-H6215, bus: left, can_id: 0x03, master_id: 0x13,
                 direction: 1, torque_limit_nm: 1.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                 position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 10}
    right_hip_front: {protocol: dm_mit, model: DM-J4310-2EC, bus: right, can_id: 0x04, master_id: 0x14,
                      direction: -1, torque_limit_nm: 3.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                      position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}
    right_hip_back: {protocol: dm_mit, model: DM-J4310-2EC, bus: right, can_id: 0x05, master_id: 0x15,
                     direction: -1, torque_limit_nm: 3.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                     position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}
    right_wheel: {protocol: dm_mit, model: DM-H6215, bus: right, can_id: 0x06, master_id: 0x16,
                  direction: -1, torque_limit_nm: 1.0, watchdog_s: 0.01, comm_timeout_s: 0.1,
                  position_max_rad: 12.5, velocity_max_radps: 45, torque_max_nm: 10}
