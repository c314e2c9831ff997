# Drive and turn: forward at 0.5 m/s, turn left at 1 rad/s while driving, straight again, stop.
description: Drive forward 0.5 m/s, turn left 1 rad/s while driving, straighten, stop.
duration_s: 9.5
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
  max_speed_error_mps: 0.1    # tracking while driving (and turning), once the speed-up is over
  speed_from_s: 4.0
  speed_to_s: 5.9            # (the stop command comes at 6.0)
  min_travel_m: 1.2
  min_yaw_change_rad: 0.75    # half of the 1.5 rad commanded (1 rad/s for 1.5 s)
  settle_time_s: 3.0          # after the stop command (the position loop overshoots and returns)
