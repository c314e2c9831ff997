# The highest vertical jump the motors allow (issue 11): stand up, legs to the shortest operating
# length, and on `request: jump` the runtime executes the plan of config/tasks/highest_jump_{robot}
# .yaml (apex maximised; re-planned here from and back to that leg length). Success: the CoM rise
# (MuJoCo's truth) at least 90 % of the planned one, balanced again within 1 s of the touch-down.
# Measured (docs/sim.md "Highest jump"): rm_infantry 0.3859 of 0.3876 m (99.6 %), dm_balance
# 0.1393 of 0.1336 m (104 %). A plan the planner does not accept refuses the run with its status.
description: Stand up, squat to the shortest legs, jump the highest planned jump, balance again.
duration_s: 7.0
start:
  pose: standing
planner:
  task: config/tasks/highest_jump_{robot}.yaml
  start_leg_length_frac: 0.0
  end_leg_length_frac: 0.0
commands:
  stand: {at_s: 0.0, request: stand_up}
  squat: {at_s: 0.5, leg_length_frac: 0.0}
  jump: {at_s: 4.0, request: jump}
success:
  final_mode: balance
  min_apex_fraction: 0.9
  balanced_after_landing_s: 1.0
