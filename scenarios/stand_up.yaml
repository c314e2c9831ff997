# Stand up from sitting: shortest legs, body level, wheels on the ground, motors idle; the
# stand-up request at 0.2 s must raise the robot to its leg-length command and balance.
description: From sitting (shortest legs) stand up to the mid leg length and balance.
duration_s: 6.0
start:
  pose: sitting
commands:
  stand: {at_s: 0.2, request: stand_up, leg_length_frac: 0.5}
success:
  final_mode: balance
  balance_by_s: 4.0
  max_abs_pitch_rad: 0.3
  settle_time_s: 5.0
  settle_pitch_rad: 0.02
  max_leg_length_error_m: 0.01
  leg_settle_s: 3.5
