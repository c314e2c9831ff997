#include "wheelleg/kinematics/five_bar.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/common/range.hpp"
#include "wheelleg/kinematics/five_bar_generic.hpp"

namespace wheelleg::kinematics {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kLimitSlack = generic::kJointLimitSlackRad;

bool Finite(double v) { return std::isfinite(v); }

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
  Require(params.joint_no_load_speed_radps > 0.0, "joint_no_load_speed_radps",
          params.joint_no_load_speed_radps, "must be positive (+infinity: not given)");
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
  // The one closed form (five_bar_generic.hpp), evaluated in double.
  generic::Pose<double> p;
  if (!generic::Forward(params_.geometry, params_.singular_sin_min, q_rad[0], q_rad[1], &p)) {
    return FiveBarStatus::kUnreachable;
  }
  double phi2 = 0.0;
  double phi3 = 0.0;
  double phi0 = 0.0;
  generic::ForwardAngles(p, &phi2, &phi3, &phi0);
  pose->phi1_rad = q_rad[0];
  pose->phi2_rad = phi2;
  pose->phi3_rad = phi3;
  pose->phi4_rad = q_rad[1];
  pose->b_m = Eigen::Vector2d(p.bx, p.by);
  pose->c_m = Eigen::Vector2d(p.cx, p.cy);
  pose->d_m = Eigen::Vector2d(p.dx, p.dy);
  pose->leg_length_m = p.leg_length;
  pose->phi0_rad = phi0;
  pose->jacobian(0, 0) = p.j00;
  pose->jacobian(1, 0) = p.j10;
  pose->jacobian(0, 1) = p.j01;
  pose->jacobian(1, 1) = p.j11;
  pose->knee_sin = p.knee_sin;
  pose->near_singular = p.near_singular;
  if (!WithinLimits(q_rad)) return FiveBarStatus::kJointLimit;
  return p.near_singular ? FiveBarStatus::kNearSingular : FiveBarStatus::kOk;
}

FiveBarStatus FiveBar::Inverse(double leg_length_m, double phi0_rad,
                               JointVector* q_rad) const noexcept {
  if (q_rad == nullptr || !Finite(leg_length_m) || !Finite(phi0_rad) || !(leg_length_m > 0.0) ||
      std::abs(phi0_rad) > 1e6) {
    return FiveBarStatus::kInvalidInput;
  }
  const auto& g = params_.geometry;
  double phi1 = 0.0;
  double phi4 = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  if (!generic::Inverse(g, params_.assembly_mode, leg_length_m, phi0_rad, &phi1, &phi4, &cx, &cy)) {
    return FiveBarStatus::kUnreachable;
  }
  const auto& l = params_.limits;
  const JointVector q(phi1 + generic::JointWindowShiftRad(phi1, l.phi1_min_rad, l.phi1_max_rad),
                      phi4 + generic::JointWindowShiftRad(phi4, l.phi4_min_rad, l.phi4_max_rad));
  // The wheel must hang below B->D (the FK branch); otherwise this target needs the other
  // assembly and is unreachable in ours.
  FiveBarPose pose;
  const FiveBarStatus fk = Forward(q, &pose);
  if (!HasResult(fk)) return FiveBarStatus::kUnreachable;
  const double scale = g.l1_m + g.l2_m + g.l3_m + g.l4_m + g.l5_m;
  if ((pose.c_m - Eigen::Vector2d(cx, cy)).norm() > 1e-6 * scale) {
    return FiveBarStatus::kUnreachable;
  }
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
