#pragma once
// The robot of seed 001 section 4.1.3 `get_k_length`, typed from the seed (not from config/), so
// tests that use it are independent of the YAML loader.
#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::testing {

inline dynamics::WheelLegParams SeedGetKLengthParams() {
  dynamics::WheelLegParams p;
  p.gravity_mps2 = 9.8;
  p.wheel_radius_m = 0.0603;                         // R1
  p.wheel_mass_kg = 0.6;                             // mw1
  p.wheel_inertia_kgm2 = 0.5 * 0.6 * 0.0603 * 0.0603;  // Iw1 = 0.5 mw1 R1^2
  p.leg_mass_kg = 0.045;                             // mp1
  p.leg_com_ratio = 0.5;                             // L1 = LM1 = leg_length / 2
  p.leg_inertia_model = dynamics::LegInertiaModel::kRodWithWidth;
  p.leg_inertia_width_m = 0.048;                     // Ip1 = mp1((L1+LM1)^2 + 0.048^2)/12
  p.body_mass_kg = 1.44;                             // M1
  p.body_com_offset_m = 0.011;                       // l1
  p.body_inertia_kgm2 = 1.44 * (0.135 * 0.135 + 0.066 * 0.066) / 12.0;  // IM1
  p.leg_length_min_m = 0.065;
  p.leg_length_max_m = 0.18;
  return p;
}

}  // namespace wheelleg::testing
