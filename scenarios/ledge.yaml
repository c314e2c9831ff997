# Drive off a ledge (issue 11): the robot starts on a raised platform (the task's ledge height,
# -ground.landing_m: rm 0.30 m, dm 0.12 m) that ends at the edge (x = 2.5 m + obstacle.x_m), stands
# up, takes the task's approach leg length and speed, and when its axle reaches x = 2.5 m
# (position-triggered) the runtime executes the plan of the preset's ledge task
# (config/tasks/ledge_{robot}.yaml): rolling to the edge, the flight, the absorb phase on the
# floor, balance after the landing at the plan's end speed. Success: on the floor and in balance
# at the end, balanced within 1 s of the touch-down, the touch-down within 10 cm of the plan's.
description: Start on a platform, approach the edge at the task's speed, drive off, land, balance.
duration_s: 8.0
start:
  pose: standing
planner:
  task: config/tasks/ledge_{robot}.yaml
commands:
  stand: {at_s: 0.0, request: stand_up}
  approach: {at_s: 1.0, plan_leg_length: start, plan_speed: start}
  jump: {at_x_m: 2.5, request: jump, plan_speed: end}
success:
  final_mode: balance
  balanced_after_landing_s: 1.0
  max_landing_x_error_m: 0.1
  max_landed_height_error_m: 0.01
