# Jump over a bar (issue 11): the robot stands up, takes the task's approach leg length and speed
# (plan_leg_length / plan_speed: the task file's start values), and when its axle reaches
# x = 3.0 m (position-triggered) the runtime executes the plan of the preset's bar task
# (config/tasks/bar_{robot}.yaml: rm 0.12 m high, 0.05 m deep, 0.8 m ahead at 1.5 m/s; dm 0.05 m,
# 0.03 m, 0.4 m at 0.8 m/s): feed-forward plus time-varying LQR gains, phases switched on the
# detected lift-off / touch-down, balance after the landing at the plan's end speed. The bar is
# put into the world from the task file (front at 3.0 m + obstacle.x_m). Success: no contact of
# the robot with the bar (MuJoCo's contacts), on the floor and in balance at the end, balanced
# within 1 s of the touch-down, the touch-down within 10 cm of the plan's.
description: Stand up, approach at the task's speed, jump over the planned bar, balance again.
duration_s: 8.0
start:
  pose: standing
planner:
  task: config/tasks/bar_{robot}.yaml
commands:
  stand: {at_s: 0.0, request: stand_up}
  approach: {at_s: 1.0, plan_leg_length: start, plan_speed: start}
  jump: {at_x_m: 3.0, request: jump, plan_speed: end}
success:
  final_mode: balance
  no_bar_contact: true
  balanced_after_landing_s: 1.0
  max_landing_x_error_m: 0.1
  max_landed_height_error_m: 0.01
