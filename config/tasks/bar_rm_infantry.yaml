# Jump over a bar (jump-planning.md section 8, task 3 A): approach at 1.5 m/s, a bar 0.12 m high
# and 0.05 m deep 0.8 m ahead, land on flat ground and continue at 1.0 m/s.
task: bar
apex: {mode: none}
start: {leg_length_m: 0.20, speed_mps: 1.5}
end: {leg_length_m: 0.20, speed_mps: 1.0}
obstacle: {kind: bar, x_m: 0.8, height_m: 0.12, depth_m: 0.05, clearance_margin_m: 0.02}
phases:
  push: {intervals: 20, duration_s: [0.1, 1.2]}
  flight: {intervals: 40, duration_s: [0.03, 1.0]}   # the leg swing over the bar: RK4 tolerance (docs/planner.md)
  landing: {intervals: 20, duration_s: [0.05, 1.0]}
friction_coefficient: 0.6
max_normal_force_mg: 4.0
leg_force_max_n: 600.0              # both legs, lumped; the hip motors bound it through the joint rows
leg_length_range_m: [0.15, 0.35]   # the five-bar reaches only near vertical below 0.15 m
weights: {landing: 0.1}
