# Lying on the side: not self-rightable with planar legs (the hips swing the legs in the sagittal
# plane only). In the generated model a robot turned onto its side rolls on over its top and comes
# to rest upside down (the tyres stick out beyond the body), so this start is "upside down"; both
# are classified not self-rightable. Recover waits with the joints damped until a person sets it
# upright (scripted: set_upright_at_s places it in the sitting pose, time kept), then stands up.
description: Lying on the side (settles upside down), recover waits; set upright at 2 s; stands up.
duration_s: 7.0
start:
  pose: lying_side
set_upright_at_s: 2.0
commands:
  recover: {at_s: 0.2, request: recover}
success:
  final_mode: balance
  balance_by_s: 6.0
  settle_time_s: 6.5
  settle_pitch_rad: 0.05
  settle_speed_mps: 0.2
  settle_hold_s: 0.3
