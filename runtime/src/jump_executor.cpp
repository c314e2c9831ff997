#include "wheelleg/runtime/jump_executor.hpp"

#include <cmath>
#include <string>
#include <utility>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::runtime {

namespace {

using planner::PlanarIndex;

void Require(bool ok, const char* field, double value, const char* range) {
  if (!ok) {
    throw common::ConfigError(std::string("jump executor: ") + field + " = " +
                              std::to_string(value) + ": must be " + range);
  }
}

}  // namespace

void JumpExecutorConfig::Validate() const {
  Require(std::isfinite(lift_off_below_n) && lift_off_below_n > 0.0, "lift_off_below_n",
          lift_off_below_n, "> 0");
  Require(std::isfinite(touch_down_above_n) && touch_down_above_n > lift_off_below_n,
          "touch_down_above_n", touch_down_above_n, "> lift_off_below_n");
  Require(lift_off_cycles >= 1 && lift_off_cycles <= 100, "lift_off_cycles", lift_off_cycles,
          "in [1, 100]");
  Require(touch_down_cycles >= 1 && touch_down_cycles <= 100, "touch_down_cycles",
          touch_down_cycles, "in [1, 100]");
  Require(min_push_fraction >= 0.0 && min_push_fraction <= 1.0, "min_push_fraction",
          min_push_fraction, "in [0, 1]");
  Require(min_flight_fraction >= 0.0 && min_flight_fraction <= 1.0, "min_flight_fraction",
          min_flight_fraction, "in [0, 1]");
  Require(lift_off_timeout_s >= 0.0 && lift_off_timeout_s <= 5.0, "lift_off_timeout_s",
          lift_off_timeout_s, "in [0, 5] s");
  Require(flight_timeout_s >= 0.0 && flight_timeout_s <= 5.0, "flight_timeout_s", flight_timeout_s,
          "in [0, 5] s");
  Require(touch_down_near_m >= -0.5 && touch_down_near_m <= 0.5, "touch_down_near_m",
          touch_down_near_m, "in [-0.5, 0.5] m");
  Require(touch_down_far_m >= touch_down_near_m && touch_down_far_m <= 1.0, "touch_down_far_m",
          touch_down_far_m, "in [touch_down_near_m, 1] m");
}

std::string_view ToString(JumpPhase phase) noexcept {
  switch (phase) {
    case JumpPhase::kIdle:
      return "idle";
    case JumpPhase::kPush:
      return "push";
    case JumpPhase::kFlight:
      return "flight";
    case JumpPhase::kLanding:
      return "landing";
    case JumpPhase::kDone:
      return "done";
  }
  return "?";
}

std::string_view ToString(JumpOutcome outcome) noexcept {
  switch (outcome) {
    case JumpOutcome::kNone:
      return "none";
    case JumpOutcome::kLanded:
      return "landed";
    case JumpOutcome::kLiftOffTimeout:
      return "no lift-off (timeout)";
    case JumpOutcome::kTouchDownTimeout:
      return "no touch-down (timeout)";
  }
  return "?";
}

void JumpExecutor::Load(planner::JumpTracking tracking, const JumpExecutorConfig& config) {
  if (!tracking.ok) {
    throw common::ConfigError("jump executor: the plan's tracking design failed: " +
                              tracking.message);
  }
  config.Validate();
  tracking_ = std::move(tracking);
  config_ = config;
  loaded_ = true;
  phase_ = JumpPhase::kIdle;
  outcome_ = JumpOutcome::kNone;
}

void JumpExecutor::Load(planner::JumpTracking tracking, const JumpExecutorConfig& config,
                        const planner::PlanarModel& model) {
  Load(std::move(tracking), config);
  model_ = model;
}

void JumpExecutor::SetMeasured(const JumpMeasurement& m, planner::PlanarState* s) const noexcept {
  (*s)(PlanarIndex::kX) = m.x_m + x_offset_m_;
  (*s)(PlanarIndex::kXDot) = m.dx_mps;
  (*s)(PlanarIndex::kTheta) = m.theta_rad;
  (*s)(PlanarIndex::kThetaDot) = m.dtheta_radps;
  (*s)(PlanarIndex::kLegLength) = m.leg_length_m;
  (*s)(PlanarIndex::kLegLengthDot) = m.leg_length_rate_mps;
  (*s)(PlanarIndex::kPhi) = m.phi_rad;
  (*s)(PlanarIndex::kPhiDot) = m.dphi_radps;
}

planner::PlanarState JumpExecutor::Measured(const JumpMeasurement& m) const noexcept {
  planner::PlanarState s = planner::PlanarState::Zero();
  SetMeasured(m, &s);
  return s;
}

void JumpExecutor::StartFlightEstimate(double now_s, const JumpMeasurement& m) noexcept {
  flight_ = FlightEstimate{};
  if (!model_) return;
  // At the lift-off the axle is on the push ground with dz = 0 (the last push node's z).
  planner::PlanarState s = Measured(m);
  const auto last_push = static_cast<Eigen::Index>(tracking_.last_node[0]);
  s(PlanarIndex::kZ) = tracking_.states(PlanarIndex::kZ, last_push);
  const Eigen::Vector4d com = model_->CenterOfMass(s);
  flight_t0_s_ = now_s;
  com_z0_m_ = com(1);
  com_dz0_mps_ = com(3);
}

void JumpExecutor::UpdateFlightEstimate(double now_s, const JumpMeasurement& m) noexcept {
  if (!model_) return;
  const double t = now_s - flight_t0_s_;
  const double g = model_->params().g;
  // The axle below the CoM by the measured leg geometry (CoM of the state at z = 0, dz = 0).
  const Eigen::Vector4d rel = model_->CenterOfMass(Measured(m));
  flight_.axle_z_m = com_z0_m_ + com_dz0_mps_ * t - 0.5 * g * t * t - rel(1);
  flight_.axle_dz_mps = com_dz0_mps_ - g * t - rel(3);
  const auto first_landing = static_cast<Eigen::Index>(tracking_.first_node[2]);
  flight_.above_landing_m = flight_.axle_z_m - tracking_.states(PlanarIndex::kZ, first_landing);
  flight_.valid = true;
}

void JumpExecutor::Enter(JumpPhase phase, double anchor_s) noexcept {
  phase_ = phase;
  anchor_s_ = anchor_s;
  below_cycles_ = above_cycles_ = 0;
}

void JumpExecutor::Start(double now_s, const JumpMeasurement& m) noexcept {
  if (!loaded_) return;
  events_ = JumpEvents{};
  events_.start_s = now_s;
  outcome_ = JumpOutcome::kNone;
  x_offset_m_ = tracking_.states(PlanarIndex::kX, 0) - m.x_m;
  Enter(JumpPhase::kPush, now_s);
}

void JumpExecutor::Cancel() noexcept {
  phase_ = JumpPhase::kIdle;
  below_cycles_ = above_cycles_ = 0;
}

JumpCommand JumpExecutor::Step(double now_s, const JumpMeasurement& m) noexcept {
  JumpCommand cmd;
  if (!loaded_ || phase_ == JumpPhase::kIdle || phase_ == JumpPhase::kDone) {
    cmd.phase = phase_;
    return cmd;
  }
  // Events from the support-force estimate (summed over the wheels) and the detectors.
  const double force = m.normal_force_n[0] + m.normal_force_n[1];
  const bool finite = std::isfinite(force);
  if (finite && force < config_.lift_off_below_n) {
    if (below_cycles_ == 0) below_since_s_ = now_s;
    ++below_cycles_;
  } else {
    below_cycles_ = 0;
  }
  if (finite && force > config_.touch_down_above_n) {
    if (above_cycles_ == 0) above_since_s_ = now_s;
    ++above_cycles_;
  } else {
    above_cycles_ = 0;
  }
  const double t = now_s - anchor_s_;
  if (phase_ == JumpPhase::kPush) {
    const double planned = tracking_.phase_duration_s(0);
    // After the planned push the wheel is expected off: the force below the touch-down
    // threshold for one cycle is enough (the estimate lags the real unloading by its
    // derivative filter; meanwhile the held last push node would keep extending the legs).
    const bool late = t >= planned;
    // Or the legs have reached the plan's lift-off length while extending: the wheel leaves the
    // ground there in the plan; held longer, the last node's push force over-extends them.
    const planner::TrackingSample end = tracking_.Sample(0, planned);
    const bool at_length = m.leg_length_m >= end.state_ref(PlanarIndex::kLegLength);
    const bool stretched = late && m.leg_length_rate_mps > 0.0 && at_length;
    const bool late_off = late && (force < config_.touch_down_above_n || stretched);
    // Before the planned push end a force drop is a lift-off only with the legs at the plan's
    // lift-off length: shorter, the push still presses the wheel down and the drop is the wheel
    // bouncing (MuJoCo, dm_balance: 2 cycles off the floor at 0.148 of 0.1725 m) or noise.
    const bool early_off = below_cycles_ >= config_.lift_off_cycles && (late || at_length);
    const bool off = finite ? (early_off || late_off) : (!m.on_ground[0] && !m.on_ground[1]);
    if (off && t >= config_.min_push_fraction * planned) {
      events_.lift_off_s = below_cycles_ > 0 ? below_since_s_ : now_s;
      events_.lifted_off = true;
      Enter(JumpPhase::kFlight, events_.lift_off_s);
      StartFlightEstimate(now_s, m);
    } else if (t > planned + config_.lift_off_timeout_s) {
      outcome_ = JumpOutcome::kLiftOffTimeout;
      events_.done_s = now_s;
      phase_ = JumpPhase::kDone;
      cmd.phase = phase_;
      return cmd;
    }
  } else if (phase_ == JumpPhase::kFlight) {
    const double planned = tracking_.phase_duration_s(1);
    UpdateFlightEstimate(now_s, m);
    bool on =
        finite ? above_cycles_ >= config_.touch_down_cycles : (m.on_ground[0] || m.on_ground[1]);
    if (finite && flight_.valid) {
      // Hysteresis on the predicted height: near the landing ground the lower threshold is
      // contact; far above it the higher one is not yet (until the planned flight has passed).
      const double h = flight_.above_landing_m;
      const bool near = h <= config_.touch_down_near_m;
      const bool far = h > config_.touch_down_far_m && t < planned;
      on = near || (on && !far);
    }
    if (on && t >= config_.min_flight_fraction * planned) {
      events_.touch_down_s = above_cycles_ > 0 ? above_since_s_ : now_s;
      events_.touched_down = true;
      flight_.valid = false;
      Enter(JumpPhase::kLanding, events_.touch_down_s);
    } else if (t > planned + config_.flight_timeout_s) {
      outcome_ = JumpOutcome::kTouchDownTimeout;
      events_.touch_down_s = now_s;
      Enter(JumpPhase::kLanding, now_s);
    }
  } else if (phase_ == JumpPhase::kLanding) {
    if (t >= tracking_.phase_duration_s(2)) {
      if (outcome_ == JumpOutcome::kNone) outcome_ = JumpOutcome::kLanded;
      events_.done_s = now_s;
      phase_ = JumpPhase::kDone;
      cmd.phase = phase_;
      return cmd;
    }
  }
  const int p = phase_ == JumpPhase::kPush ? 0 : (phase_ == JumpPhase::kFlight ? 1 : 2);
  phase_time_s_ = now_s - anchor_s_;
  sample_ = tracking_.Sample(p, phase_time_s_);
  planner::PlanarState& s = state_;
  s = sample_.state_ref;  // z, dz: not measured (see the file comment)
  SetMeasured(m, &s);
  const bool late_flight = p == 1 && phase_time_s_ > tracking_.phase_duration_s(1);
  planner::PlanarInput u = late_flight ? planner::PlanarInput::Zero() : sample_.input_ref;
  u += sample_.gain * (s - sample_.state_ref);
  if (p == 1) u(PlanarIndex::kWheelTorque) = 0.0;
  cmd.wheel_torque_nm = u(PlanarIndex::kWheelTorque);
  cmd.hip_torque_nm = u(PlanarIndex::kHipTorque);
  cmd.leg_force_n = u(PlanarIndex::kLegForce);
  cmd.phase = phase_;
  return cmd;
}

}  // namespace wheelleg::runtime
