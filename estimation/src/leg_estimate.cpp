#include "wheelleg/estimation/leg_estimate.hpp"

#include <cmath>

namespace wheelleg::estimation {
namespace {

Eigen::Vector2d Normal(double angle_rad) { return {-std::sin(angle_rad), std::cos(angle_rad)}; }
Eigen::Vector2d Unit(double angle_rad) { return {std::cos(angle_rad), std::sin(angle_rad)}; }

}  // namespace

Eigen::Vector2d ShankRates(const kinematics::FiveBarGeometry& g,
                           const kinematics::FiveBarPose& pose,
                           const Eigen::Vector2d& joint_rate_radps,
                           double singular_sin_min) noexcept {
  // E3.3: dB + l2 dphi2 n(phi2) = dD + l3 dphi3 n(phi3), n(a) = (-sin a, cos a); dotted with
  // e(phi3) and e(phi2), using n(phi2).e(phi3) = sin(phi3 - phi2) = -n(phi3).e(phi2).
  const Eigen::Vector2d db = g.l1_m * joint_rate_radps[0] * Normal(pose.phi1_rad);
  const Eigen::Vector2d dd = g.l4_m * joint_rate_radps[1] * Normal(pose.phi4_rad);
  double s = std::sin(pose.phi3_rad - pose.phi2_rad);
  if (std::abs(s) < singular_sin_min) s = s < 0.0 ? -singular_sin_min : singular_sin_min;
  const Eigen::Vector2d rel = dd - db;
  return {rel.dot(Unit(pose.phi3_rad)) / (g.l2_m * s), rel.dot(Unit(pose.phi2_rad)) / (g.l3_m * s)};
}

EstimationStatus EstimateLeg(const kinematics::FiveBar& leg, WheelStatorLink stator,
                             double wheel_radius_m, const LegReading& reading,
                             const BodyAttitude& attitude, LegEstimate* out) noexcept {
  if (out == nullptr || !(wheel_radius_m > 0.0) || !std::isfinite(wheel_radius_m) ||
      !reading.joint_rate_radps.allFinite() || !std::isfinite(reading.wheel_rate_radps) ||
      !std::isfinite(attitude.phi_rad) || !std::isfinite(attitude.phi_rate_radps)) {
    return EstimationStatus::kInvalidInput;
  }
  kinematics::FiveBarPose pose;
  const kinematics::FiveBarStatus st = leg.Forward(reading.joint_angle_rad, &pose);
  if (st == kinematics::FiveBarStatus::kInvalidInput) return EstimationStatus::kInvalidInput;
  if (!kinematics::HasResult(st)) return EstimationStatus::kSingular;
  LegEstimate e;
  e.pose = pose;
  e.kinematics_status = st;
  e.state = kinematics::LegStateFromPose(pose, reading.joint_rate_radps, attitude.phi_rad,
                                         attitude.phi_rate_radps);
  switch (stator) {
    case WheelStatorLink::kVirtualLeg:
      e.stator_rate_radps = e.state.phi0_rate_radps;
      break;
    case WheelStatorLink::kLink2:
    case WheelStatorLink::kLink3: {
      const Eigen::Vector2d r = ShankRates(leg.params().geometry, pose, reading.joint_rate_radps,
                                           leg.params().singular_sin_min);
      e.stator_rate_radps = stator == WheelStatorLink::kLink2 ? r[0] : r[1];
      break;
    }
  }
  const auto& s = e.state;
  e.axle_speed_mps =
      wheel_radius_m * (reading.wheel_rate_radps + e.stator_rate_radps - attitude.phi_rate_radps);
  e.hip_speed_mps = e.axle_speed_mps + s.leg_length_rate_mps * std::sin(s.theta_rad) +
                    s.leg_length_m * s.theta_rate_radps * std::cos(s.theta_rad);
  *out = e;
  return EstimationStatus::kOk;
}

bool BodySpeedFromWheels(const LegEstimate& left, bool left_on_ground, const LegEstimate& right,
                         bool right_on_ground, double* speed_mps) noexcept {
  if (speed_mps == nullptr) return false;
  if (left_on_ground && right_on_ground) {
    *speed_mps = 0.5 * (left.hip_speed_mps + right.hip_speed_mps);
  } else if (left_on_ground) {
    *speed_mps = left.hip_speed_mps;
  } else if (right_on_ground) {
    *speed_mps = right.hip_speed_mps;
  } else {
    return false;
  }
  return true;
}

}  // namespace wheelleg::estimation
