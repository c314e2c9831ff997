#include "wheelleg/planner/joint_constraints.hpp"

#include <cmath>
#include <string>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/common/range.hpp"
#include "wheelleg/dynamics/dual.hpp"
#include "wheelleg/kinematics/five_bar_generic.hpp"
#include "wheelleg/kinematics/leg_state.hpp"

namespace wheelleg::planner {
namespace {

using I = PlanarIndex;
namespace kg = kinematics::generic;

/// The reduced variables the rows depend on: y = (L0, phi0, dL0, dphi0, Tp, F).
constexpr int kNy = 6;
constexpr int kYLegLength = 0, kYPhi0 = 1, kYLegLengthDot = 2, kYPhi0Dot = 3, kYHipTorque = 4,
              kYLegForce = 5;
/// The entries of z each y depends on, each with slope 1 (-1: none): phi0 = theta + pi/2 + phi
/// and dphi0 = dtheta + dphi are affine with unit slopes (kinematics/leg_state.hpp).
constexpr std::array<std::array<int, 2>, kNy> kZOfY = {{
    {I::kLegLength, -1},
    {I::kTheta, I::kPhi},
    {I::kLegLengthDot, -1},
    {I::kThetaDot, I::kPhiDot},
    {kNs + I::kHipTorque, -1},
    {kNs + I::kLegForce, -1},
}};

std::array<double, kNy> ReducedValues(const double* z) {
  std::array<double, kNy> y{};
  y[kYLegLength] = z[I::kLegLength];
  y[kYPhi0] = kinematics::Phi0FromTheta(z[I::kTheta], z[I::kPhi]);
  y[kYLegLengthDot] = z[I::kLegLengthDot];
  y[kYPhi0Dot] = kinematics::Phi0RateFromThetaRate(z[I::kThetaDot], z[I::kPhiDot]);
  y[kYHipTorque] = z[kNs + I::kHipTorque];
  y[kYLegForce] = z[kNs + I::kLegForce];
  return y;
}

/// tau = J^T (F/2, Tp/2), w = J^-1 (dL0, dphi0) and q = (phi1, phi4) (IK, in the window of the
/// joint limits) of one leg, generic in the scalar type.
template <typename S>
bool Mapping(const kinematics::FiveBarParams& p, const S* y, S* tau, S* w, S* q) noexcept {
  S phi1, phi4, cx, cy;
  if (!kg::Inverse(p.geometry, p.assembly_mode, y[kYLegLength], y[kYPhi0], &phi1, &phi4, &cx,
                   &cy)) {
    return false;
  }
  const auto& lim = p.limits;
  // A constant shift by whole turns: the derivatives are those of the closed form.
  phi1 = phi1 + kg::JointWindowShiftRad(kg::ValueOf(phi1), lim.phi1_min_rad, lim.phi1_max_rad);
  phi4 = phi4 + kg::JointWindowShiftRad(kg::ValueOf(phi4), lim.phi4_min_rad, lim.phi4_max_rad);
  q[0] = phi1;
  q[1] = phi4;
  kg::Pose<S> pose;
  if (!kg::Forward(p.geometry, p.singular_sin_min, phi1, phi4, &pose)) return false;
  // The FK branch must reproduce the target (the wheel below B->D), as FiveBar::Inverse checks.
  const auto& g = p.geometry;
  const double scale = g.l1_m + g.l2_m + g.l3_m + g.l4_m + g.l5_m;
  const double ex = kg::ValueOf(pose.cx) - kg::ValueOf(cx);
  const double ey = kg::ValueOf(pose.cy) - kg::ValueOf(cy);
  if (!(std::sqrt(ex * ex + ey * ey) <= 1e-6 * scale)) return false;
  const S force = 0.5 * y[kYLegForce];
  const S torque = 0.5 * y[kYHipTorque];
  tau[0] = pose.j00 * force + pose.j10 * torque;
  tau[1] = pose.j01 * force + pose.j11 * torque;
  const S det = pose.j00 * pose.j11 - pose.j01 * pose.j10;
  if (!(std::abs(kg::ValueOf(det)) > 0.0)) return false;
  w[0] = (pose.j11 * y[kYLegLengthDot] - pose.j01 * y[kYPhi0Dot]) / det;
  w[1] = (pose.j00 * y[kYPhi0Dot] - pose.j10 * y[kYLegLengthDot]) / det;
  return true;
}

template <typename S>
bool Rows(const kinematics::FiveBarParams& p, double slope, const S* y, S* g) noexcept {
  S tau[2];
  S w[2];
  S q[2];
  if (!Mapping(p, y, tau, w, q)) return false;
  g[0] = tau[0];
  g[1] = tau[1];
  g[2] = tau[0] + slope * w[0];
  g[3] = tau[1] + slope * w[1];
  g[4] = q[0];
  g[5] = q[1];
  return true;
}

void Require(bool ok, const std::string& key, double value, const std::string& problem) {
  if (!ok) {
    throw common::ConfigError("parameters: joint motor limits " + key + " = " +
                              common::FormatNumber(value) + ": " + problem);
  }
}

}  // namespace

JointMotorLimits JointMotorLimitsOf(const kinematics::FiveBarParams& params) {
  return {params.joint_torque_max_nm, params.joint_no_load_speed_radps};
}

JointConstraints::JointConstraints(const kinematics::FiveBar& leg, const JointMotorLimits& limits)
    : params_(leg.params()), limits_(limits), slope_nm_per_radps_(0.0) {
  Require(std::isfinite(limits.torque_max_nm) && limits.torque_max_nm > 0.0, "torque_max_nm",
          limits.torque_max_nm, "must be finite and positive");
  Require(limits.no_load_speed_radps > 0.0, "no_load_speed_radps", limits.no_load_speed_radps,
          "must be positive (+infinity: no torque-speed line)");
  slope_nm_per_radps_ = limits.torque_max_nm / limits.no_load_speed_radps;  // 0 for +infinity
}

void JointConstraints::Bounds(double* lower, double* upper) const {
  for (int r = 0; r < kTorqueRows; ++r) {
    lower[r] = -limits_.torque_max_nm;
    upper[r] = limits_.torque_max_nm;
  }
  const kinematics::JointLimits& l = params_.limits;
  lower[kAngleRow1] = l.phi1_min_rad;
  upper[kAngleRow1] = l.phi1_max_rad;
  lower[kAngleRow4] = l.phi4_min_rad;
  upper[kAngleRow4] = l.phi4_max_rad;
}

bool JointConstraints::JointTorqueAndSpeed(const double* z, double* torque_nm,
                                           double* speed_radps) const noexcept {
  const std::array<double, kNy> y = ReducedValues(z);
  double q[2];
  if (!Mapping(params_, y.data(), torque_nm, speed_radps, q)) return false;
  return std::isfinite(torque_nm[0]) && std::isfinite(torque_nm[1]) &&
         std::isfinite(speed_radps[0]) && std::isfinite(speed_radps[1]);
}

bool JointConstraints::Evaluate(const double* z, double* g, double* jac) const noexcept {
  const std::array<double, kNy> y = ReducedValues(z);
  // The values always by the double path (the same bits with or without jac).
  if (!Rows(params_, slope_nm_per_radps_, y.data(), g)) return false;
  for (int r = 0; r < kRows; ++r) {
    if (!std::isfinite(g[r])) return false;
  }
  if (jac == nullptr) return true;
  using D = dynamics::Dual<double, kNy>;
  std::array<D, kNy> yd;
  for (int i = 0; i < kNy; ++i) yd[i] = D(y[i], i);
  std::array<D, kRows> gd;
  if (!Rows(params_, slope_nm_per_radps_, yd.data(), gd.data())) return false;
  for (int k = 0; k < kRows * kNzp; ++k) jac[k] = 0.0;
  for (int r = 0; r < kRows; ++r) {
    for (int i = 0; i < kNy; ++i) {
      if (!std::isfinite(gd[r].d[i])) return false;
      for (int zi : kZOfY[i]) {
        if (zi >= 0) jac[r * kNzp + zi] += gd[r].d[i];
      }
    }
  }
  return true;
}

bool JointConstraints::WeightedHessian(const double* z, const double* w,
                                       double* hess) const noexcept {
  const std::array<double, kNy> y = ReducedValues(z);
  using D1 = dynamics::Dual<double, kNy>;
  using D2 = dynamics::Dual<D1, kNy>;
  std::array<D2, kNy> yd;
  for (int i = 0; i < kNy; ++i) {
    D2 yi;
    yi.v = D1(y[i], i);
    yi.d.fill(D1(0.0));
    yi.d[i] = D1(1.0);
    yd[i] = yi;
  }
  std::array<D2, kRows> gd;
  if (!Rows(params_, slope_nm_per_radps_, yd.data(), gd.data())) return false;
  std::array<double, kNy * kNy> hy{};
  for (int r = 0; r < kRows; ++r) {
    if (w[r] == 0.0) continue;
    for (int a = 0; a < kNy; ++a) {
      for (int b = 0; b < kNy; ++b) hy[a * kNy + b] += w[r] * gd[r].d[a].d[b];
    }
  }
  for (int k = 0; k < kNzp * kNzp; ++k) hess[k] = 0.0;
  for (int a = 0; a < kNy; ++a) {
    for (int b = 0; b < kNy; ++b) {
      // Symmetric to the bit (the nested duals' d[a].d[b] and d[b].d[a] round differently).
      const double h = 0.5 * (hy[a * kNy + b] + hy[b * kNy + a]);
      if (!std::isfinite(h)) return false;
      for (int za : kZOfY[a]) {
        if (za < 0) continue;
        for (int zb : kZOfY[b]) {
          if (zb >= 0) hess[za * kNzp + zb] += h;
        }
      }
    }
  }
  return true;
}

std::array<bool, kNzp> JointConstraints::DependsOn() {
  std::array<bool, kNzp> depends{};
  for (const auto& zs : kZOfY) {
    for (int zi : zs) {
      if (zi >= 0) depends[static_cast<std::size_t>(zi)] = true;
    }
  }
  return depends;
}

const char* JointConstraints::RowName(int row) {
  switch (row) {
    case 0:
      return "hip torque 1";
    case 1:
      return "hip torque 4";
    case 2:
      return "torque-speed line 1";
    case 3:
      return "torque-speed line 4";
    case 4:
      return "hip angle 1";
    case 5:
      return "hip angle 4";
    default:
      return "";
  }
}

}  // namespace wheelleg::planner
