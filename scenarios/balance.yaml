# Balance in place: the robot starts on its wheels at the standing leg length, 0.02 rad nose up,
# motors idle; stand-up is requested at t = 0 and must hand over to balance.
# Format: docs/sim.md "Scenarios".
description: Start standing (0.02 rad nose up), stand up, balance in place.
duration_s: 5.0
start:
  pose: standing
  pitch_rad: 0.02
commands:
  stand: {at_s: 0.0, request: stand_up}
success:
  final_mode: balance
  balance_by_s: 2.0
  max_abs_pitch_rad: 0.05
  settle_time_s: 2.5          # from t = 0 (the last event)
  settle_pitch_rad: 0.01
  settle_speed_mps: 0.05
  max_speed_error_mps: 0.05   # drift once balanced
  speed_from_s: 3.0
  speed_to_s: 5.0
