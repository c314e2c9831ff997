# A planned step-up (issue 11): the robot stands up, takes the task's approach leg length and
# speed (plan_leg_length / plan_speed: the task file's start values), and when its axle reaches
# x = 2.5 m (position-triggered, as an operator or a perception trigger at the step would) the
# runtime executes the plan of the preset's step-up task (config/tasks/step_up_{robot}.yaml: rm
# 0.20 m, dm 0.08 m): feed-forward plus time-varying LQR gains, phases switched on the detected
# lift-off / touch-down, balance after the landing at the plan's end speed. The step is put into
# the world from the task file (face at 2.5 m + obstacle.x_m, height ground.landing_m): the jump
# command's at_x_m is the plan's x = 0. Success: on the step top at the end, in balance, balanced
# within 1 s of the touch-down, the touch-down within 10 cm of the plan's.
description: Stand up, approach at the task's speed, jump onto the planned step, balance on it.
duration_s: 8.0
start:
  pose: standing
planner:
  task: config/tasks/step_up_{robot}.yaml
commands:
  stand: {at_s: 0.0, request: stand_up}
  approach: {at_s: 1.0, plan_leg_length: start, plan_speed: start}
  jump: {at_x_m: 2.5, request: jump, plan_speed: end}
success:
  final_mode: balance
  balanced_after_landing_s: 1.0
  max_landing_x_error_m: 0.1
  max_landed_height_error_m: 0.01
