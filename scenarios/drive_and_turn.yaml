# Drive and turn: forward at 0.5 m/s, turn left at 1 rad/s while driving, straight again, stop.
description: Drive forward 0.5 m/s, turn left 1 rad/s while driving, straighten, stop.
duration_s: 8.0
start:
  pose: standing
commands:
  stand: {at_s: 0.0, request: stand_up}
  drive: {at_s: 1.5, forward_speed_mps: 0.5}
  turn: {at_s: 3.5, yaw_rate_radps: 1.0}
  straight: {at_s: 5.0, yaw_rate_radps: 0.0}
  stop: {at_s: 6.0, forward_speed_mps: 0.0}
success:
  final_mode: balance
  max_abs_pitch_rad: 0.25
  max_speed_error_mps: 0.1    # tracking while driving straight, after the speed-up
  speed_from_s: 2.75
  speed_to_s: 3.5
  min_travel_m: 1.2
  min_yaw_change_rad: 1.0
  settle_time_s: 2.0          # after the stop command
