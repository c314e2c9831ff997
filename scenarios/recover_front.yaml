# Recover from lying on the front: the robot lies nose down on its body's front face (the plant's
# lying_front pose, settled with the hips holding the sitting legs), motors idle. The operator
# asks for recover: the runtime classifies the pose, tips the robot back onto its wheels with the
# legs stretched out, swings the legs under the body, catches it with the balance law and stands
# up (docs/runtime.md section 18).
description: Lying on the front, recover requested at 0.2 s; self-rights, stands up and balances.
duration_s: 8.0
start:
  pose: lying_front
commands:
  recover: {at_s: 0.2, request: recover}
success:
  final_mode: balance
  balance_by_s: 7.0
  settle_time_s: 7.5
  settle_pitch_rad: 0.05
  settle_speed_mps: 0.2
  settle_hold_s: 0.3
