#pragma once
// The robot of seed 001 section 4.1.3 `get_k_length`, typed from the seed (not from config/), so
// tests that use it are independent of the YAML loader.
#include <Eigen/LU>

#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::testing {

inline dynamics::WheelLegParams SeedGetKLengthParams() {
  dynamics::WheelLegParams p;
  p.gravity_mps2 = 9.8;
  p.wheel_radius_m = 0.0603;                           // R1
  p.wheel_mass_kg = 0.6;                               // mw1
  p.wheel_inertia_kgm2 = 0.5 * 0.6 * 0.0603 * 0.0603;  // Iw1 = 0.5 mw1 R1^2
  p.leg_mass_kg = 0.045;                               // mp1
  p.leg_com_ratio = 0.5;                               // L1 = LM1 = leg_length / 2
  p.leg_inertia_model = dynamics::LegInertiaModel::kRodWithWidth;
  p.leg_inertia_width_m = 0.048;  // Ip1 = mp1((L1+LM1)^2 + 0.048^2)/12
  p.body_mass_kg = 1.44;          // M1
  p.body_com_offset_m = 0.011;    // l1
  p.body_inertia_kgm2 = 1.44 * (0.135 * 0.135 + 0.066 * 0.066) / 12.0;  // IM1
  p.leg_length_min_m = 0.065;
  p.leg_length_max_m = 0.18;
  return p;
}

// The symbols of get_k_length at one leg length, computed here from the seed's own formulas
// (R1, L1 = LM1 = leg_length/2, l1, mw1, mp1, M1, Iw1, Ip1, IM1, g = 9.8).
inline dynamics::WheelLegPhysical SeedGetKLengthPhysical(double leg_length) {
  dynamics::WheelLegPhysical p;
  p.R = 0.0603;
  p.L = leg_length / 2;
  p.LM = leg_length / 2;
  p.l = 0.011;
  p.mw = 0.6;
  p.mp = 0.045;
  p.M = 1.44;
  p.Iw = 0.5 * p.mw * p.R * p.R;
  p.Ip = p.mp * ((p.L + p.LM) * (p.L + p.LM) + 0.048 * 0.048) / 12.0;
  p.IM = p.M * (0.135 * 0.135 + 0.066 * 0.066) / 12.0;
  p.g = 9.8;
  return p;
}

// Hand linearization of an independent Lagrangian of the wheel-leg robot at q = (theta, x, phi)
// = 0 (derivation in docs/models/wheel_leg.md, section "Lagrangian check"):
//   M0 qdd = Kg q + G u with
//   M0 = [[mp L^2 + Ip + M H^2, mp L + M H, -M H l],
//         [mp L + M H, mw + Iw/R^2 + mp + M, -M l],
//         [-M H l, -M l, M l^2 + IM]],  H = L + LM,
//   Kg = diag((mp L + M H) g, 0, M g l), G = [[-1, 1], [1/R, 0], [0, 1]],
// expanded into the 6-state A, B of X = [theta, dtheta, x, dx, phi, dphi].
inline void LagrangianLinearization(const dynamics::WheelLegPhysical& p,
                                    dynamics::WheelLegStateMatrix* a,
                                    dynamics::WheelLegInputMatrix* b) {
  const double H = p.L + p.LM, s1 = p.mp * p.L + p.M * H;
  Eigen::Matrix3d m0;
  m0 << p.mp * p.L * p.L + p.Ip + p.M * H * H, s1, -p.M * H * p.l,  //
      s1, p.mw + p.Iw / (p.R * p.R) + p.mp + p.M, -p.M * p.l,       //
      -p.M * H * p.l, -p.M * p.l, p.M * p.l * p.l + p.IM;
  const Eigen::Matrix3d kg = Eigen::Vector3d(s1 * p.g, 0, p.M * p.g * p.l).asDiagonal();
  Eigen::Matrix<double, 3, 2> g;
  g << -1, 1, 1 / p.R, 0, 0, 1;
  const Eigen::Matrix3d aq = m0.inverse() * kg;
  const Eigen::Matrix<double, 3, 2> bq = m0.inverse() * g;
  a->setZero();
  b->setZero();
  for (int r = 0; r < 3; ++r) {
    (*a)(2 * r, 2 * r + 1) = 1.0;
    for (int c = 0; c < 3; ++c) (*a)(2 * r + 1, 2 * c) = aq(r, c);
    for (int c = 0; c < 2; ++c) (*b)(2 * r + 1, c) = bq(r, c);
  }
}

}  // namespace wheelleg::testing
