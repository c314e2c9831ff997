# Push recovery: balancing at the standing leg length, the body is pushed forward at its centre
# of mass by a series of growing impulses, each given as the speed change it gives the whole
# robot (impulse = total mass x speed change). The robot must recover from every one;
# `wheelleg sim compare` reports the largest one recovered.
description: Balance, then pushes of 0.1, 0.2, 0.3 and 0.4 m/s at the body's centre of mass, 2.25 s apart.
duration_s: 11.0
start:
  pose: standing
commands:
  stand: {at_s: 0.0, request: stand_up}
pushes:
  p1: {at_s: 2.0, speed_change_mps: 0.1}
  p2: {at_s: 4.25, speed_change_mps: 0.2}
  p3: {at_s: 6.5, speed_change_mps: 0.3}
  p4: {at_s: 8.75, speed_change_mps: 0.4}
success:
  final_mode: balance
  max_abs_pitch_rad: 0.4
  settle_time_s: 2.0          # after the last push (and for each push: before the next)
  settle_pitch_rad: 0.03
  settle_speed_mps: 0.2       # upright and back under control: the position loop then drives
                              # back to the start at up to ~0.15 m/s
  settle_hold_s: 0.2
