# Drive off a ledge, dm_balance scaled (about 0.5x): 0.12 m at 0.6 m/s, the edge 0.3 m ahead.
task: ledge
apex: {mode: none}
start: {leg_length_m: 0.12, speed_mps: 0.6}
end: {leg_length_m: 0.10, speed_mps: 0.6}
ground: {push_m: 0.0, landing_m: -0.12}
obstacle: {kind: ledge, x_m: 0.3, clearance_margin_m: 0.0}
phases:
  push: {intervals: 20, duration_s: [0.05, 1.2]}
  flight: {intervals: 20, duration_s: [0.03, 1.0]}
  landing: {intervals: 60, duration_s: [0.03, 1.0]}   # the absorb transient: RK4 tolerance (docs/planner.md)
friction_coefficient: 0.6
max_normal_force_mg: 5.0
leg_force_max_n: 80.0               # both legs, lumped; the hip motors bound it through the joint rows
leg_length_range_m: [0.10, 0.18]   # the five-bar reaches only near vertical at short legs
weights: {landing: 0.1}
