# Leg-length change while balancing: squat to 20 % of the leg range, stretch to 90 %, back to
# the middle; the mean leg length must follow each command.
description: Balance while the leg length goes to 20 %, 90 % and 50 % of the robot's range.
duration_s: 8.0
start:
  pose: standing
commands:
  stand: {at_s: 0.0, request: stand_up}
  squat: {at_s: 1.5, leg_length_frac: 0.2}
  stretch: {at_s: 3.5, leg_length_frac: 0.9}
  middle: {at_s: 5.5, leg_length_frac: 0.5}
success:
  final_mode: balance
  max_abs_pitch_rad: 0.2
  max_leg_length_error_m: 0.01
  leg_settle_s: 1.5
  settle_time_s: 2.0
