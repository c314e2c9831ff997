# Highest vertical jump of the dm_balance preset (apex maximised), from rest at L0 = 0.08 m.
task: highest_jump
apex: {mode: maximise, weight: 10.0, start_rise_m: 0.05}
start: {leg_length_m: 0.08}
end: {leg_length_m: 0.08}
phases:
  push: {intervals: 20, duration_s: [0.03, 0.6]}
  flight: {intervals: 40, duration_s: [0.03, 1.5]}   # RK4 tolerance (docs/planner.md)
  landing: {intervals: 20, duration_s: [0.1, 1.0]}
friction_coefficient: 0.6
leg_force_max_n: 80.0               # both legs, lumped; the hip motors bound it through the joint rows
leg_length_range_m: [0.08, 0.18]   # the five-bar reaches only near vertical at short legs
weights: {effort: 0.1, rate: 1.0}     # the input-rate term regularises the maximisation (docs/planner.md)
solver: {time_limit_s: 60.0}
