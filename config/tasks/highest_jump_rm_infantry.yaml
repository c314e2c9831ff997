# Highest vertical jump of the rm_infantry preset: the CoM apex maximised (weight 10 per m against
# an effort weight of 0.1 and a rate weight of 1), from rest at L0 = 0.15 m and back at rest.
task: highest_jump
apex: {mode: maximise, weight: 10.0}
start: {leg_length_m: 0.15}
end: {leg_length_m: 0.15}
phases:
  push: {intervals: 20, duration_s: [0.05, 0.6]}
  flight: {intervals: 40, duration_s: [0.03, 1.5]}   # RK4 tolerance (docs/planner.md)
  landing: {intervals: 20, duration_s: [0.1, 1.0]}
friction_coefficient: 0.6
leg_force_max_n: 600.0              # both legs, lumped; the hip motors bound it through the joint rows
leg_length_range_m: [0.15, 0.35]   # the five-bar reaches only near vertical below 0.15 m
weights: {effort: 0.1, rate: 1.0}     # the input-rate term regularises the maximisation (docs/planner.md)
solver: {time_limit_s: 60.0}
