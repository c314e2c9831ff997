// The runtime's jump mode (runtime.hpp LoadJumpPlan, jump_executor.hpp): loading a plan and the
// per-cycle command of kJump. The per-side mapping (T/2, Tp/2, F/2, VMC, clamps) is
// Runtime::ComputeControl's (runtime.cpp).
#include <algorithm>
#include <cmath>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/mpc/feedback_law.hpp"
#include "wheelleg/runtime/runtime.hpp"

namespace wheelleg::runtime {

using dynamics::WheelLegIndex;

JumpExecutorConfig Runtime::DefaultJumpConfig() const {
  const auto& d = robot_.dynamics;
  const double load = (d.body_mass_kg + d.leg_mass_kg) * d.gravity_mps2;  // both wheels
  JumpExecutorConfig c;
  c.lift_off_below_n = 0.25 * load;
  c.touch_down_above_n = 0.5 * load;
  return c;
}

void Runtime::LoadJumpPlan(const planner::JumpPlan& plan) {
  double f_max = 0.0;
  if (plan.inputs.rows() == planner::kNi && plan.inputs.cols() > 0) {
    f_max = plan.inputs.row(planner::PlanarIndex::kLegForce).cwiseAbs().maxCoeff();
  }
  if (!(f_max > 0.0) || !std::isfinite(f_max)) {
    throw common::ConfigError(robot_.file + ": jump plan: no leg force in its inputs (3 x P)");
  }
  LoadJumpPlan(plan, planner::TrackingWeights::ForRobot(robot_.limits, f_max), DefaultJumpConfig());
}

void Runtime::LoadJumpPlan(const planner::JumpPlan& plan, const planner::TrackingWeights& weights,
                           const JumpExecutorConfig& config) {
  if (modes_.mode() == Mode::kJump) {
    throw common::ConfigError(robot_.file + ": jump plan: cannot load a plan while jumping");
  }
  const planner::PlanarModel model(robot_.dynamics);
  planner::JumpTracking tracking = planner::DesignJumpTracking(model, plan, weights);
  if (!tracking.ok) {
    throw common::ConfigError(robot_.file + ": jump plan: " + tracking.message);
  }
  JumpExecutor next;
  next.Load(std::move(tracking), config,
            model);  // validates config; throws before anything changes
  jump_ = std::move(next);
}

JumpMeasurement Runtime::JumpMeasurementNow() const noexcept {
  const RuntimeEstimate& e = estimate_;
  JumpMeasurement m;
  m.x_m = e.x_predicted[WheelLegIndex::kX];
  m.dx_mps = e.x_predicted[WheelLegIndex::kXDot];
  m.theta_rad = e.x_predicted[WheelLegIndex::kTheta];
  m.dtheta_radps = e.x_predicted[WheelLegIndex::kThetaDot];
  m.phi_rad = e.x_predicted[WheelLegIndex::kPhi];
  m.dphi_radps = e.x_predicted[WheelLegIndex::kPhiDot];
  // The leg length predicted over the feedback age like the lumped state (x_predicted): at the
  // push's 2 m/s a 2 ms old length is 4 mm behind, which the gains would answer with more force.
  const double age_s = robot_.control.latency_compensation_periods * robot_.loop_period_s();
  m.leg_length_m = e.leg_length_m + e.leg_length_rate_mps * age_s;
  m.leg_length_rate_mps = e.leg_length_rate_mps;
  for (int s = 0; s < 2; ++s) {
    m.normal_force_n[s] = e.support[s].normal_force_n;
    m.on_ground[s] = e.on_ground[s];
  }
  return m;
}

bool Runtime::ComputeJump(double now_s) noexcept {
  jump_cmd_ = jump_.Step(now_s, JumpMeasurementNow());
  if (jump_cmd_.phase == JumpPhase::kDone || jump_cmd_.phase == JumpPhase::kIdle) {
    // Balance takes over from where the robot landed at the plan's final speed (at rest after a
    // vertical jump, rolling on after a step-up): the position reference from there, the speed
    // reference slewing from the plan's end speed to the operator's command, the leg reference
    // from the measured length (it slews to the target).
    const planner::JumpTracking& plan = jump_.tracking();
    ResetReferencesToEstimate(jump_.loaded() && plan.states.cols() > 0
                                  ? plan.states(planner::PlanarIndex::kXDot, plan.states.cols() - 1)
                                  : 0.0);
    return false;
  }
  mpc::Input u(jump_cmd_.wheel_torque_nm, jump_cmd_.hip_torque_nm);
  u = mpc::SaturateInput(u, robot_.limits);
  u_ = u;
  u_lqr_ = u;
  source_ = BalanceSource::kNone;
  prev_source_ = BalanceSource::kNone;
  return true;
}

}  // namespace wheelleg::runtime
