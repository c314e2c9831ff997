#include "wheelleg/estimation/support_force.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include "config_check.hpp"

namespace wheelleg::estimation {

using common::Range;
using internal::CheckField;

void SupportForceConfig::Validate() const {
  const std::string s = "support_force";
  CheckField(s, "wheel_mass_kg", wheel_mass_kg, Range::Positive(100.0));
  CheckField(s, "gravity_mps2", gravity_mps2, Range::Positive(100.0));
  CheckField(s, "derivative_cutoff_hz", derivative_cutoff_hz, Range::Positive(10000.0));
  CheckField(s, "max_dt_s", max_dt_s, Range::Positive(10.0));
}

SupportForceEstimator::SupportForceEstimator(const SupportForceConfig& config) : config_(config) {
  config_.Validate();
}

void SupportForceEstimator::Reset() noexcept {
  primed_ = false;
  ddl0_ = ddtheta_ = 0.0;
}

EstimationStatus SupportForceEstimator::Step(double dt_s, const kinematics::FiveBar& leg,
                                             const LegEstimate& estimate, const LegReading& reading,
                                             double hip_vertical_accel_mps2,
                                             SupportForce* out) noexcept {
  if (!std::isfinite(dt_s) || !(dt_s > 0.0) || dt_s > config_.max_dt_s) {
    return EstimationStatus::kInvalidDt;
  }
  const auto& s = estimate.state;
  if (out == nullptr || !std::isfinite(hip_vertical_accel_mps2) ||
      !std::isfinite(reading.wheel_torque_nm) || !reading.joint_torque_nm.allFinite() ||
      !std::isfinite(s.leg_length_rate_mps) || !std::isfinite(s.theta_rate_radps) ||
      !std::isfinite(s.theta_rad) || !(s.leg_length_m > 0.0)) {
    return EstimationStatus::kInvalidInput;
  }
  // E6.3: filtered derivatives of dL0 and dtheta.
  if (primed_) {
    const double tau = 1.0 / (2.0 * std::numbers::pi * config_.derivative_cutoff_hz);
    const double alpha = dt_s / (tau + dt_s);
    ddl0_ += alpha * ((s.leg_length_rate_mps - prev_dl0_) / dt_s - ddl0_);
    ddtheta_ += alpha * ((s.theta_rate_radps - prev_dtheta_) / dt_s - ddtheta_);
  }
  primed_ = true;
  prev_dl0_ = s.leg_length_rate_mps;
  prev_dtheta_ = s.theta_rate_radps;

  double force_n = 0.0, torque_nm = 0.0;
  const kinematics::FiveBarStatus st =
      leg.JointToVirtual(estimate.pose, reading.joint_torque_nm, &force_n, &torque_nm);
  if (!kinematics::HasResult(st)) return EstimationStatus::kSingular;
  const double sn = std::sin(s.theta_rad), cs = std::cos(s.theta_rad);
  const double l0 = s.leg_length_m, dl0 = s.leg_length_rate_mps, dth = s.theta_rate_radps;
  SupportForce f;
  f.leg_force_n = force_n;
  f.leg_torque_nm = torque_nm;
  f.leg_push_n = force_n * cs + (reading.wheel_torque_nm - torque_nm) * sn / l0;  // E6.1
  f.leg_length_accel_mps2 = ddl0_;
  f.theta_accel_radps2 = ddtheta_;
  f.wheel_vertical_accel_mps2 = hip_vertical_accel_mps2 - ddl0_ * cs + 2.0 * dl0 * dth * sn +
                                l0 * ddtheta_ * sn + l0 * dth * dth * cs;
  f.normal_force_n =
      f.leg_push_n + config_.wheel_mass_kg * (config_.gravity_mps2 + f.wheel_vertical_accel_mps2);
  *out = f;
  return EstimationStatus::kOk;
}

void ContactConfig::Validate() const {
  const std::string s = "contact";
  CheckField(s, "lift_off_below_n", lift_off_below_n, Range::Finite());
  CheckField(s, "touch_down_above_n", touch_down_above_n,
             Range{lift_off_below_n, std::numeric_limits<double>::infinity(), true, false});
  CheckField(s, "lift_off_hold_s", lift_off_hold_s, Range::NonNegative(10.0));
  CheckField(s, "touch_down_hold_s", touch_down_hold_s, Range::NonNegative(10.0));
}

ContactDetector::ContactDetector(const ContactConfig& config)
    : config_(config), state_(ContactState::kOnGround) {
  config_.Validate();
  Reset();
}

void ContactDetector::Reset() noexcept {
  state_ = config_.start_on_ground ? ContactState::kOnGround : ContactState::kOffGround;
  timer_s_ = 0.0;
}

EstimationStatus ContactDetector::Step(double dt_s, double normal_force_n) noexcept {
  if (!std::isfinite(dt_s) || !(dt_s > 0.0)) {
    timer_s_ = 0.0;
    return EstimationStatus::kInvalidDt;
  }
  if (!std::isfinite(normal_force_n)) {
    timer_s_ = 0.0;
    return EstimationStatus::kInvalidInput;
  }
  const bool on = state_ == ContactState::kOnGround;
  const bool crossing =
      on ? normal_force_n < config_.lift_off_below_n : normal_force_n > config_.touch_down_above_n;
  if (!crossing) {
    timer_s_ = 0.0;
    return EstimationStatus::kOk;
  }
  timer_s_ += dt_s;
  // The sample that starts the crossing counts as having held for its own dt.
  const double hold = on ? config_.lift_off_hold_s : config_.touch_down_hold_s;
  if (timer_s_ >= hold - 1e-12) {
    state_ = on ? ContactState::kOffGround : ContactState::kOnGround;
    timer_s_ = 0.0;
    ++transitions_;
  }
  return EstimationStatus::kOk;
}

}  // namespace wheelleg::estimation
