#include "wheelleg/kinematics/five_bar.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/common/range.hpp"

namespace wheelleg::kinematics {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
/// Rounding slack of a cosine argument before it counts as out of [-1, 1] (unreachable).
constexpr double kCosSlack = 1e-12;
/// Slack of the joint-limit test [rad] (IK round trips land on a limit to within rounding).
constexpr double kLimitSlack = 1e-12;

bool Finite(double v) { return std::isfinite(v); }

/// The representative a + 2*pi*k inside [lo, hi] if one exists, else the one nearest to it.
double IntoWindow(double a, double lo, double hi) {
  const double mid = 0.5 * (lo + hi);
  const double k = std::round((mid - a) / kTwoPi);
  double best = a + k * kTwoPi;
  for (double cand : {best - kTwoPi, best + kTwoPi}) {
    const bool cand_in = cand >= lo - kLimitSlack && cand <= hi + kLimitSlack;
    const bool best_in = best >= lo - kLimitSlack && best <= hi + kLimitSlack;
    if (cand_in && !best_in) best = cand;
  }
  return best;
}

void Require(bool ok, const std::string& key, double value, const std::string& problem) {
  if (!ok) {
    throw common::ConfigError("parameters: five_bar." + key + " = " + common::FormatNumber(value) +
                              ": " + problem);
  }
}

}  // namespace

std::string_view ToString(FiveBarStatus status) noexcept {
  switch (status) {
    case FiveBarStatus::kOk:
      return "ok";
    case FiveBarStatus::kNearSingular:
      return "near_singular";
    case FiveBarStatus::kTorqueLimited:
      return "torque_limited";
    case FiveBarStatus::kJointLimit:
      return "joint_limit";
    case FiveBarStatus::kSingular:
      return "singular";
    case FiveBarStatus::kUnreachable:
      return "unreachable";
    case FiveBarStatus::kInvalidInput:
      return "invalid_input";
  }
  return "invalid_input";
}

FiveBar::FiveBar(const FiveBarParams& params) : params_(params) {
  const auto& g = params.geometry;
  const auto positive = common::Range::Positive(2.0);
  Require(positive.Contains(g.l1_m), "l1_m", g.l1_m, "must be in " + positive.ToString());
  Require(positive.Contains(g.l2_m), "l2_m", g.l2_m, "must be in " + positive.ToString());
  Require(positive.Contains(g.l3_m), "l3_m", g.l3_m, "must be in " + positive.ToString());
  Require(positive.Contains(g.l4_m), "l4_m", g.l4_m, "must be in " + positive.ToString());
  Require(positive.Contains(g.l5_m), "l5_m", g.l5_m, "must be in " + positive.ToString());
  const auto& l = params.limits;
  const auto angle = common::Range::Closed(-kTwoPi, kTwoPi);
  Require(angle.Contains(l.phi1_min_rad), "phi1_limits_rad[0]", l.phi1_min_rad,
          "must be in " + angle.ToString());
  Require(angle.Contains(l.phi1_max_rad) && l.phi1_max_rad > l.phi1_min_rad, "phi1_limits_rad[1]",
          l.phi1_max_rad, "must be in " + angle.ToString() + " and above min");
  Require(angle.Contains(l.phi4_min_rad), "phi4_limits_rad[0]", l.phi4_min_rad,
          "must be in " + angle.ToString());
  Require(angle.Contains(l.phi4_max_rad) && l.phi4_max_rad > l.phi4_min_rad, "phi4_limits_rad[1]",
          l.phi4_max_rad, "must be in " + angle.ToString() + " and above min");
  const auto torque = common::Range::Positive(500.0);
  Require(torque.Contains(params.joint_torque_max_nm), "joint_torque_max_nm",
          params.joint_torque_max_nm, "must be in " + torque.ToString());
  const common::Range sin_range{0.0, 0.5, true, false};
  Require(sin_range.Contains(params.singular_sin_min), "singular_sin_min", params.singular_sin_min,
          "must be in " + sin_range.ToString());
}

bool FiveBar::WithinLimits(const JointVector& q_rad) const noexcept {
  const auto& l = params_.limits;
  return q_rad[0] >= l.phi1_min_rad - kLimitSlack && q_rad[0] <= l.phi1_max_rad + kLimitSlack &&
         q_rad[1] >= l.phi4_min_rad - kLimitSlack && q_rad[1] <= l.phi4_max_rad + kLimitSlack;
}

FiveBarStatus FiveBar::Forward(const JointVector& q_rad, FiveBarPose* pose) const noexcept {
  if (pose == nullptr || !Finite(q_rad[0]) || !Finite(q_rad[1]) || std::abs(q_rad[0]) > 1e6 ||
      std::abs(q_rad[1]) > 1e6) {
    return FiveBarStatus::kInvalidInput;
  }
  const auto& g = params_.geometry;
  const double phi1 = q_rad[0];
  const double phi4 = q_rad[1];
  // Unit vectors u_i = (cos phi_i, sin phi_i) of the links; sin(phi_a - phi_b) = u_b x u_a and
  // cos(phi_a - phi_b) = u_a . u_b, so J needs no further trigonometry.
  const Eigen::Vector2d u1(std::cos(phi1), std::sin(phi1));
  const Eigen::Vector2d u4(std::cos(phi4), std::sin(phi4));
  const Eigen::Vector2d b = g.l1_m * u1;
  const Eigen::Vector2d d = Eigen::Vector2d(g.l5_m, 0.0) + g.l4_m * u4;
  // Eq. 4.2.3: A0 cos(phi2) + B0 sin(phi2) = C0, i.e. cos(phi2 - psi) = C0 / (2 l2 |BD|) with psi
  // the direction B->D. The root with sin(phi2 - psi) >= 0 puts C on the +y (wheel) side of
  // B->D; it is the seed's 4.2.6 without its arctan, so no quadrant is lost.
  const Eigen::Vector2d bd = d - b;
  const double l_bd = bd.norm();
  if (!(l_bd > 1e-12 * (g.l2_m + g.l3_m))) return FiveBarStatus::kUnreachable;
  double cos_arg = (g.l2_m * g.l2_m + l_bd * l_bd - g.l3_m * g.l3_m) / (2.0 * g.l2_m * l_bd);
  if (!(std::abs(cos_arg) <= 1.0 + kCosSlack)) return FiveBarStatus::kUnreachable;
  cos_arg = std::clamp(cos_arg, -1.0, 1.0);
  const double sin_arg = std::sqrt(1.0 - cos_arg * cos_arg);
  const Eigen::Vector2d bd_unit = bd / l_bd;
  const Eigen::Vector2d u2(cos_arg * bd_unit.x() - sin_arg * bd_unit.y(),
                           sin_arg * bd_unit.x() + cos_arg * bd_unit.y());
  const Eigen::Vector2d c = b + g.l2_m * u2;  // eq. 4.2.7
  const Eigen::Vector2d dc = c - d;
  const double l_dc = dc.norm();  // = l3 up to rounding
  if (!(l_dc > 0.0)) return FiveBarStatus::kUnreachable;
  const Eigen::Vector2d u3 = dc / l_dc;
  const Eigen::Vector2d mc(c.x() - 0.5 * g.l5_m, c.y());
  const double leg_length = mc.norm();  // eq. 4.2.8
  if (!(leg_length > 1e-9 * (g.l1_m + g.l2_m))) return FiveBarStatus::kUnreachable;
  const Eigen::Vector2d u0 = mc / leg_length;
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& v) {
    return a.x() * v.y() - a.y() * v.x();
  };

  // Closed-form J (seed route 4.2.14-4.2.17 with l1 in the B velocity; docs/kinematics.md):
  //   dL0/dphi1 = l1 sin(phi0 - phi3) sin(phi1 - phi2) / sin(phi3 - phi2), and its siblings.
  const double knee_sin = cross(u2, u3);  // sin(phi3 - phi2)
  const double s_min = params_.singular_sin_min;
  const bool near_singular = knee_sin < s_min;
  const double s = std::max(knee_sin, s_min);
  const double a1 = g.l1_m * cross(u2, u1) / s;  // l1 sin(phi1 - phi2) / s
  const double a4 = g.l4_m * cross(u4, u3) / s;  // l4 sin(phi3 - phi4) / s
  const double phi2 = std::atan2(u2.y(), u2.x());
  const double phi3 = std::atan2(u3.y(), u3.x());
  const double phi0 = std::atan2(mc.y(), mc.x());  // eq. 4.2.8 with atan2

  pose->phi1_rad = phi1;
  pose->phi2_rad = phi2;
  pose->phi3_rad = phi3;
  pose->phi4_rad = phi4;
  pose->b_m = b;
  pose->c_m = c;
  pose->d_m = d;
  pose->leg_length_m = leg_length;
  pose->phi0_rad = phi0;
  pose->jacobian(0, 0) = a1 * cross(u3, u0);            // sin(phi0 - phi3)
  pose->jacobian(1, 0) = a1 * u0.dot(u3) / leg_length;  // cos(phi0 - phi3)
  pose->jacobian(0, 1) = a4 * cross(u2, u0);            // sin(phi0 - phi2)
  pose->jacobian(1, 1) = a4 * u0.dot(u2) / leg_length;  // cos(phi0 - phi2)
  pose->knee_sin = knee_sin;
  pose->near_singular = near_singular;
  if (!WithinLimits(q_rad)) return FiveBarStatus::kJointLimit;
  return near_singular ? FiveBarStatus::kNearSingular : FiveBarStatus::kOk;
}

FiveBarStatus FiveBar::Inverse(double leg_length_m, double phi0_rad,
                               JointVector* q_rad) const noexcept {
  if (q_rad == nullptr || !Finite(leg_length_m) || !Finite(phi0_rad) || !(leg_length_m > 0.0) ||
      std::abs(phi0_rad) > 1e6) {
    return FiveBarStatus::kInvalidInput;
  }
  const auto& g = params_.geometry;
  const Eigen::Vector2d c(0.5 * g.l5_m + leg_length_m * std::cos(phi0_rad),
                          leg_length_m * std::sin(phi0_rad));
  const Eigen::Vector2d e(g.l5_m, 0.0);
  // Each side is a two-link chain (A-B-C, E-D-C): law of cosines for the angle at the motor.
  const double r1 = c.norm();
  const double r4 = (c - e).norm();
  if (!(r1 > 0.0) || !(r4 > 0.0)) return FiveBarStatus::kUnreachable;
  const double cos1 = (g.l1_m * g.l1_m + r1 * r1 - g.l2_m * g.l2_m) / (2.0 * g.l1_m * r1);
  const double cos4 = (g.l4_m * g.l4_m + r4 * r4 - g.l3_m * g.l3_m) / (2.0 * g.l4_m * r4);
  if (!(std::abs(cos1) <= 1.0 + kCosSlack) || !(std::abs(cos4) <= 1.0 + kCosSlack)) {
    return FiveBarStatus::kUnreachable;
  }
  // Knees out: B behind the line A->C (phi1 above its direction), D in front of E->C.
  const double knee = params_.assembly_mode == AssemblyMode::kKneesOut ? 1.0 : -1.0;
  const double phi1 = std::atan2(c.y(), c.x()) + knee * std::acos(std::clamp(cos1, -1.0, 1.0));
  const double phi4 =
      std::atan2(c.y(), c.x() - g.l5_m) - knee * std::acos(std::clamp(cos4, -1.0, 1.0));
  const auto& l = params_.limits;
  const JointVector q(IntoWindow(phi1, l.phi1_min_rad, l.phi1_max_rad),
                      IntoWindow(phi4, l.phi4_min_rad, l.phi4_max_rad));
  // The wheel must hang below B->D (the FK branch); otherwise this target needs the other
  // assembly and is unreachable in ours.
  FiveBarPose pose;
  const FiveBarStatus fk = Forward(q, &pose);
  if (!HasResult(fk)) return FiveBarStatus::kUnreachable;
  const double scale = g.l1_m + g.l2_m + g.l3_m + g.l4_m + g.l5_m;
  if ((pose.c_m - c).norm() > 1e-6 * scale) return FiveBarStatus::kUnreachable;
  *q_rad = q;
  return fk;
}

FiveBarStatus FiveBar::VirtualToJoint(const FiveBarPose& pose, double force_n, double torque_nm,
                                      Eigen::Vector2d* joint_torque_nm) const noexcept {
  if (joint_torque_nm == nullptr || !Finite(force_n) || !Finite(torque_nm) ||
      !pose.jacobian.allFinite()) {
    return FiveBarStatus::kInvalidInput;
  }
  const Eigen::Vector2d t = pose.jacobian.transpose() * Eigen::Vector2d(force_n, torque_nm);
  if (!t.allFinite()) return FiveBarStatus::kInvalidInput;
  const double peak = t.cwiseAbs().maxCoeff();
  if (peak > params_.joint_torque_max_nm) {
    *joint_torque_nm = t * (params_.joint_torque_max_nm / peak);
    return FiveBarStatus::kTorqueLimited;
  }
  *joint_torque_nm = t;
  return pose.near_singular ? FiveBarStatus::kNearSingular : FiveBarStatus::kOk;
}

FiveBarStatus FiveBar::JointToVirtual(const FiveBarPose& pose,
                                      const Eigen::Vector2d& joint_torque_nm, double* force_n,
                                      double* torque_nm) const noexcept {
  if (force_n == nullptr || torque_nm == nullptr || !joint_torque_nm.allFinite() ||
      !pose.jacobian.allFinite()) {
    return FiveBarStatus::kInvalidInput;
  }
  const double s_min = params_.singular_sin_min;
  if (pose.near_singular || std::abs(std::sin(pose.phi1_rad - pose.phi2_rad)) < s_min ||
      std::abs(std::sin(pose.phi3_rad - pose.phi4_rad)) < s_min) {
    return FiveBarStatus::kSingular;
  }
  const Eigen::Matrix2d& j = pose.jacobian;
  const double det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
  if (!(std::abs(det) > 0.0)) return FiveBarStatus::kSingular;
  // Solve J^T f = T for f = (F, Tp).
  const double f = (j(1, 1) * joint_torque_nm[0] - j(1, 0) * joint_torque_nm[1]) / det;
  const double tp = (-j(0, 1) * joint_torque_nm[0] + j(0, 0) * joint_torque_nm[1]) / det;
  if (!Finite(f) || !Finite(tp)) return FiveBarStatus::kSingular;
  *force_n = f;
  *torque_nm = tp;
  return FiveBarStatus::kOk;
}

}  // namespace wheelleg::kinematics
