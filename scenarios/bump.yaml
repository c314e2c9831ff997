# Roll over a bump: a 1 cm high, 10 cm long box on the ground 0.6 m ahead; drive over it at
# 0.4 m/s and stop beyond it.
description: Drive at 0.4 m/s over a 1 cm x 10 cm bump 0.6 m ahead, stop behind it.
duration_s: 9.0
start:
  pose: standing
commands:
  stand: {at_s: 0.0, request: stand_up}
  drive: {at_s: 1.0, forward_speed_mps: 0.4}
  stop: {at_s: 5.5, forward_speed_mps: 0.0}
bumps:
  kerb: {x_m: 0.6, length_m: 0.1, height_m: 0.01}
success:
  final_mode: balance
  max_abs_pitch_rad: 0.3
  min_travel_m: 1.0           # past the bump (it ends at 0.7 m)
  settle_time_s: 3.0          # after the stop command (the position loop overshoots and returns)
