# Jump over a bar, dm_balance scaled (about 0.5x): a bar 0.05 m high, 0.03 m deep, 0.4 m ahead,
# approached at 0.8 m/s, continuing at 0.5 m/s.
task: bar
apex: {mode: none}
start: {leg_length_m: 0.10, speed_mps: 0.8}
end: {leg_length_m: 0.10, speed_mps: 0.5}
obstacle: {kind: bar, x_m: 0.4, height_m: 0.05, depth_m: 0.03, clearance_margin_m: 0.01}
phases:
  push: {intervals: 20, duration_s: [0.05, 1.2]}
  flight: {intervals: 40, duration_s: [0.03, 1.0]}   # the leg swing over the bar: RK4 tolerance (docs/planner.md)
  landing: {intervals: 40, duration_s: [0.03, 1.0]}   # RK4 tolerance (docs/planner.md)
friction_coefficient: 0.6
max_normal_force_mg: 4.0
leg_force_max_n: 80.0               # both legs, lumped; the hip motors bound it through the joint rows
leg_length_range_m: [0.10, 0.18]   # the five-bar reaches only near vertical at short legs
weights: {landing: 0.1}
