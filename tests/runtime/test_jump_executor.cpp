// The runtime's jump executor (runtime/jump_executor.hpp) on synthetic support-force sequences:
// phases switch on the detected lift-off / touch-down (not on the clock), early and late
// lift-off, a glitch shorter than the hold, the timeouts, the plan time re-anchored at the
// events, the feedback's sense, config errors, and no allocation in Step.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "alloc_counter.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/planner/vertical_jump.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/jump_executor.hpp"

namespace wheelleg::runtime {
namespace {

using planner::PlanarIndex;

constexpr double kDt = 0.002;  // the presets' 500 Hz loop

/// The dm_balance vertical jump, planned once and tracked (planner/tracking.hpp).
const planner::JumpTracking& Tracking() {
  static const planner::JumpTracking t = [] {
    const robot::RobotConfig robot = robot::LoadRobotConfig("config/dm_balance.yaml");
    const planner::VerticalJumpTask task =
        planner::VerticalJumpTask::FromFile("config/tasks/vertical_jump_dm_balance.yaml");
    planner::VerticalJumpPlanner planner(robot.dynamics, robot.limits, task);
    const planner::JumpPlan plan = planner.Solve();
    EXPECT_TRUE(plan.accepted);
    return planner::DesignJumpTracking(planner.model(), plan,
                                       planner::TrackingWeights::ForRobot(robot.limits, 80.0));
  }();
  return t;
}

JumpExecutorConfig Config() {
  JumpExecutorConfig c;
  c.lift_off_below_n = 10.0;
  c.touch_down_above_n = 20.0;
  return c;
}

/// The measurement that matches the plan's reference at (phase p, time t): zero tracking error.
JumpMeasurement OnPlan(int p, double t, double force_n) {
  const planner::TrackingSample ref = Tracking().Sample(p, t);
  JumpMeasurement m;
  m.x_m = ref.state_ref(PlanarIndex::kX);
  m.dx_mps = ref.state_ref(PlanarIndex::kXDot);
  m.theta_rad = ref.state_ref(PlanarIndex::kTheta);
  m.dtheta_radps = ref.state_ref(PlanarIndex::kThetaDot);
  m.leg_length_m = ref.state_ref(PlanarIndex::kLegLength);
  m.leg_length_rate_mps = ref.state_ref(PlanarIndex::kLegLengthDot);
  m.phi_rad = ref.state_ref(PlanarIndex::kPhi);
  m.dphi_radps = ref.state_ref(PlanarIndex::kPhiDot);
  m.normal_force_n[0] = m.normal_force_n[1] = 0.5 * force_n;
  return m;
}

struct Trace {
  double lift_off_s = -1.0, touch_down_s = -1.0, done_s = -1.0;  ///< when the phase changed
  JumpOutcome outcome = JumpOutcome::kNone;
  double flight_first_t = -1.0;  ///< phase_time_s() of the first flight cycle
};

/// Runs the executor from t = 0 with force(t) [N, summed] for up to 3 s of 2 ms cycles; the
/// other measured entries those of `m` (default: the plan's start).
Trace RunJump(JumpExecutor* ex, const std::function<double(double)>& force,
              const JumpMeasurement& m = OnPlan(0, 0.0, 40.0)) {
  Trace tr;
  ex->Start(0.0, OnPlan(0, 0.0, 40.0));
  JumpPhase last = JumpPhase::kPush;
  for (int i = 1; i < 1500; ++i) {
    const double now = i * kDt;
    JumpMeasurement mi = m;
    mi.normal_force_n[0] = mi.normal_force_n[1] = 0.5 * force(now);
    const JumpCommand c = ex->Step(now, mi);
    if (c.phase != last) {
      if (c.phase == JumpPhase::kFlight) {
        tr.lift_off_s = now;
        tr.flight_first_t = ex->phase_time_s();
      }
      if (c.phase == JumpPhase::kLanding) tr.touch_down_s = now;
      if (c.phase == JumpPhase::kDone) {
        tr.done_s = now;
        break;
      }
      last = c.phase;
    }
  }
  tr.outcome = ex->outcome();
  return tr;
}

TEST(JumpExecutor, PhasesSwitchOnTheDetectedEventsAndTheClockIsReAnchored) {
  ASSERT_TRUE(Tracking().ok) << Tracking().message;
  const double push = Tracking().phase_duration_s(0);
  const double flight = Tracking().phase_duration_s(1);
  const double landing = Tracking().phase_duration_s(2);
  // The robot leaves the ground 30 ms after the planned lift-off (late) and lands 40 ms before
  // the planned touch-down (early, measured from the real lift-off).
  const double off = push + 0.03, on = off + flight - 0.04;
  JumpExecutor ex;
  ex.Load(Tracking(), Config());
  const Trace tr = RunJump(&ex, [&](double t) { return t >= off && t < on ? 0.0 : 40.0; });
  // Late (after the planned push): the first cycle below the touch-down threshold is the
  // lift-off (the first 2 ms cycle at or after the drop).
  constexpr double kEps = 1e-9;
  EXPECT_NEAR(ex.events().lift_off_s, off + 0.5 * kDt, 0.5 * kDt + kEps);
  EXPECT_NEAR(tr.lift_off_s, ex.events().lift_off_s, kEps);
  EXPECT_NEAR(tr.flight_first_t, 0.0, kEps);
  EXPECT_NEAR(ex.events().touch_down_s, on + 0.5 * kDt, 0.5 * kDt + kEps);
  EXPECT_NEAR(tr.touch_down_s, ex.events().touch_down_s + kDt, kEps);
  // Landing runs its planned duration from the detected touch-down.
  EXPECT_NEAR(tr.done_s, ex.events().touch_down_s + landing + 0.5 * kDt, 0.5 * kDt + kEps);
  EXPECT_EQ(tr.outcome, JumpOutcome::kLanded);
  EXPECT_TRUE(ex.done());
}

TEST(JumpExecutor, EarlyLiftOffStartsTheFlightEarlyAndAGlitchIsNotALiftOff) {
  const double push = Tracking().phase_duration_s(0);
  // The legs at the plan's lift-off length (not extending: the kinematic lift-off after the
  // planned push does not apply), so an early drop of the force is a lift-off.
  JumpMeasurement at_length = OnPlan(0, push, 40.0);
  at_length.leg_length_rate_mps = 0.0;
  JumpExecutor ex;
  ex.Load(Tracking(), Config());
  // One cycle below the threshold at 0.7 push (shorter than the 2-cycle hold), then a real lift-off
  // at 0.8 push.
  const double glitch = 0.7 * push, off = 0.8 * push;
  const Trace tr = RunJump(
      &ex,
      [&](double t) {
        if (std::abs(t - glitch) < 0.5 * kDt) return 0.0;
        return t >= off && t < off + 0.15 ? 0.0 : 40.0;
      },
      at_length);
  // Before the planned push end: detected after the 2-cycle hold, the flight clock from the
  // first cycle below the threshold.
  EXPECT_NEAR(ex.events().lift_off_s, off + 0.5 * kDt, 0.5 * kDt + 1e-9);
  EXPECT_NEAR(tr.lift_off_s, ex.events().lift_off_s + kDt, 1e-9);
  EXPECT_NEAR(tr.flight_first_t, kDt, 1e-9);
  EXPECT_LT(tr.lift_off_s, push);  // before the plan's lift-off: the event, not the clock
  // A drop before min_push_fraction (0.5) of the push is not accepted.
  JumpExecutor ex2;
  ex2.Load(Tracking(), Config());
  const double early = 0.2 * push;
  const Trace tr2 = RunJump(
      &ex2, [&](double t) { return t >= early && t < early + 0.01 ? 0.0 : 40.0; }, at_length);
  EXPECT_LT(tr2.lift_off_s, 0.0);  // never in flight: the 40 N after it end in the timeout
  EXPECT_EQ(tr2.outcome, JumpOutcome::kLiftOffTimeout);
}

TEST(JumpExecutor, AForceDropWithTheLegsShortOfTheLiftOffLengthIsABounceNotALiftOff) {
  // Before the planned push end, with the legs shorter than the plan's lift-off length, the push
  // still presses the wheel on the ground: a drop of the support force is the wheel bouncing (in
  // MuJoCo dm_balance's wheel left the floor for 2 cycles at L0 = 0.148 m of the plan's
  // 0.1725 m), not the lift-off. Legs at the length of 0.8 of the push, extending; the force 0 N
  // for 5 cycles (longer than the 2-cycle hold) from 0.7 push, then 40 N until 10 ms after the
  // planned push, then 0 N: the lift-off is the first cycle of the late drop (below the 20 N
  // touch-down threshold after the planned push), not the early one.
  const double push = Tracking().phase_duration_s(0);
  const JumpMeasurement short_legs = OnPlan(0, 0.8 * push, 40.0);
  ASSERT_LT(short_legs.leg_length_m, OnPlan(0, push, 40.0).leg_length_m);
  ASSERT_GT(short_legs.leg_length_rate_mps, 0.0);
  const double bounce = 0.7 * push, off = push + 0.01;
  JumpExecutor ex;
  ex.Load(Tracking(), Config());
  const Trace tr = RunJump(
      &ex,
      [&](double t) {
        if (t >= bounce && t < bounce + 5 * kDt) return 0.0;
        return t >= off && t < off + 0.15 ? 0.0 : 40.0;
      },
      short_legs);
  constexpr double kEps = 1e-9;
  // The first 2 ms cycle at or after `off`, in flight the same cycle (late: no hold).
  EXPECT_NEAR(ex.events().lift_off_s, off + 0.5 * kDt, 0.5 * kDt + kEps);
  EXPECT_NEAR(tr.lift_off_s, ex.events().lift_off_s, kEps);
  EXPECT_GT(tr.lift_off_s, push);
}

TEST(JumpExecutor, LegsAtThePlansLiftOffLengthAfterThePlannedPushAreALiftOff) {
  // The support-force estimate lags the unloading (its derivative filter): still 40 N (above the
  // 20 N touch-down threshold) after the planned push. The legs at the plan's last push length
  // and extending: lift-off in the first cycle at or after the planned push end; shorter (the
  // length of 0.9 of the push, extending) or at the length but not extending: still pushing.
  const double push = Tracking().phase_duration_s(0);
  const JumpMeasurement stretched = OnPlan(0, push, 40.0);
  ASSERT_GT(stretched.leg_length_rate_mps, 0.0);  // the vertical jump extends into the lift-off
  auto first_flight = [&](const JumpMeasurement& m) {
    JumpExecutor ex;
    ex.Load(Tracking(), Config());
    ex.Start(0.0, OnPlan(0, 0.0, 40.0));
    for (int i = 1; i < 300; ++i) {
      if (ex.Step(i * kDt, m).phase == JumpPhase::kFlight) return i * kDt;
    }
    return -1.0;
  };
  const double t = first_flight(stretched);
  EXPECT_GE(t, push - 1e-9);
  EXPECT_LT(t, push + kDt + 1e-9);
  EXPECT_LT(first_flight(OnPlan(0, 0.9 * push, 40.0)), 0.0);
  JumpMeasurement still = stretched;
  still.leg_length_rate_mps = 0.0;
  EXPECT_LT(first_flight(still), 0.0);
}

TEST(JumpExecutor, FlightEstimateIsBallisticFromTheLiftOffAndGatesTheTouchDown) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/dm_balance.yaml");
  const auto& d = robot.dynamics;
  const planner::PlanarModel model(d);
  const double push = Tracking().phase_duration_s(0);
  const double flight = Tracking().phase_duration_s(1);
  const double ground_z = Tracking().states(PlanarIndex::kZ, 0);  // R on the push ground
  // At the lift-off the legs are vertical and extending at 1.3 m/s, body level, no other rate: the
  // CoM rises at v0 = (mp c + M) dL / m (hand: the leg's CoM at c L, the body's at L + l above the
  // axle, which is on the ground). In flight the legs are held (L constant, all rates 0), so the
  // axle follows the CoM: z(t) = R + v0 t - g t^2 / 2, back on the ground at t = 2 v0 / g.
  JumpMeasurement m;
  m.leg_length_m = 0.12;
  m.leg_length_rate_mps = 1.3;
  const double mass = d.body_mass_kg + d.leg_mass_kg + d.wheel_mass_kg;
  const double v0 = (d.leg_mass_kg * d.leg_com_ratio + d.body_mass_kg) * 1.3 / mass;
  const double g = d.gravity_mps2;
  const double t_down = 2.0 * v0 / g;
  ASSERT_GT(t_down, 0.5 * flight);  // after min_flight_fraction: the estimate decides
  ASSERT_LT(t_down, flight);
  // force(t): on the ground until the planned push end, then 0; a 40 N spike (above the 20 N
  // touch-down threshold) for 3 cycles at 0.65 t_down (0.91 of the apex height, after
  // min_flight_fraction of the planned flight).
  auto run = [&](bool with_model, double* lift_off, double* max_err) {
    JumpExecutor ex;
    if (with_model) {
      ex.Load(Tracking(), Config(), model);
    } else {
      ex.Load(Tracking(), Config());
    }
    ex.Start(0.0, m);
    *lift_off = -1.0;
    *max_err = 0.0;
    for (int i = 1; i < 600; ++i) {
      const double now = i * kDt;
      const bool spike = *lift_off > 0.0 && std::abs(now - *lift_off - 0.65 * t_down) < 2.5 * kDt;
      m.normal_force_n[0] = m.normal_force_n[1] = now < push || spike ? 20.0 : 0.0;
      m.leg_length_rate_mps = ex.phase() == JumpPhase::kPush ? 1.3 : 0.0;
      const JumpCommand c = ex.Step(now, m);
      if (c.phase == JumpPhase::kFlight && *lift_off < 0.0) *lift_off = now;
      if (c.phase == JumpPhase::kFlight && ex.flight_estimate().valid) {
        const double t = now - *lift_off;
        const double want = ground_z + v0 * t - 0.5 * g * t * t;
        *max_err = std::max(*max_err, std::abs(ex.flight_estimate().axle_z_m - want));
        EXPECT_NEAR(ex.flight_estimate().axle_dz_mps, v0 - g * t, 1e-9);
      }
      if (c.phase == JumpPhase::kLanding) return ex.events().touch_down_s - *lift_off;
    }
    return -1.0;
  };
  double lift_off = 0.0, err = 0.0;
  const double down = run(true, &lift_off, &err);
  EXPECT_LT(err, 1e-9);
  // The spike high above the ground (0.91 v0^2 / 2g > touch_down_far_m) is not a touch-down;
  // the predicted return to the ground is, in the first cycle at or after it.
  ASSERT_GT(0.91 * v0 * v0 / (2.0 * g), Config().touch_down_far_m);
  // The predicted axle touch_down_near_m (-1 cm) below the landing ground: R + v0 t - g t^2 / 2
  // = R + near, t = (v0 + sqrt(v0^2 - 2 g near)) / g.
  const double near = Config().touch_down_near_m;
  const double t_near = (v0 + std::sqrt(v0 * v0 - 2.0 * g * near)) / g;
  EXPECT_GE(down, t_near - 1e-9);
  EXPECT_LT(down, t_near + kDt + 1e-9);
  // Without the model the spike is the touch-down (the support force alone).
  const double down_force_only = run(false, &lift_off, &err);
  EXPECT_NEAR(down_force_only, 0.65 * t_down, 3.0 * kDt);
}

TEST(JumpExecutor, NoLiftOffEndsAtTheTimeoutAndNoTouchDownLandsAtItsTimeout) {
  const double push = Tracking().phase_duration_s(0);
  const double flight = Tracking().phase_duration_s(1);
  JumpExecutor ex;
  ex.Load(Tracking(), Config());
  const Trace tr = RunJump(&ex, [](double) { return 40.0; });  // stays on the ground
  EXPECT_LT(tr.lift_off_s, 0.0);
  EXPECT_EQ(tr.outcome, JumpOutcome::kLiftOffTimeout);
  EXPECT_NEAR(tr.done_s, push + Config().lift_off_timeout_s, kDt + 1e-9);
  // Lifts off on time and never comes back: the landing starts at the flight timeout.
  JumpExecutor ex2;
  ex2.Load(Tracking(), Config());
  const Trace tr2 = RunJump(&ex2, [&](double t) { return t >= push ? 0.0 : 40.0; });
  EXPECT_NEAR(tr2.touch_down_s, ex2.events().lift_off_s + flight + Config().flight_timeout_s,
              2 * kDt + 1e-9);
  EXPECT_EQ(tr2.outcome, JumpOutcome::kTouchDownTimeout);
  // The off-ground detectors alone (support force not finite) also give the events.
  JumpExecutor ex3;
  ex3.Load(Tracking(), Config());
  ex3.Start(0.0, OnPlan(0, 0.0, 40.0));
  JumpMeasurement m = OnPlan(0, 0.0, std::nan(""));
  m.on_ground[0] = m.on_ground[1] = false;
  (void)ex3.Step(0.6 * push, m);
  EXPECT_EQ(ex3.phase(), JumpPhase::kFlight);
}

TEST(JumpExecutor, OnThePlanTheCommandIsTheFeedForwardAndFeedbackPullsBack) {
  JumpExecutor ex;
  ex.Load(Tracking(), Config());
  ex.Start(0.0, OnPlan(0, 0.0, 40.0));
  const double t = 0.05;
  const JumpCommand on = ex.Step(t, OnPlan(0, t, 40.0));
  const planner::TrackingSample ref = Tracking().Sample(0, t);
  EXPECT_NEAR(on.leg_force_n, ref.input_ref(PlanarIndex::kLegForce), 1e-9);
  EXPECT_NEAR(on.hip_torque_nm, ref.input_ref(PlanarIndex::kHipTorque), 1e-9);
  EXPECT_NEAR(on.wheel_torque_nm, ref.input_ref(PlanarIndex::kWheelTorque), 1e-9);
  // The leg 1 cm longer than planned: less leg force (pulls the length back).
  JumpMeasurement longer = OnPlan(0, t + kDt, 40.0);
  longer.leg_length_m += 0.01;
  const JumpCommand c = ex.Step(t + kDt, longer);
  EXPECT_LT(c.leg_force_n, Tracking().Sample(0, t + kDt).input_ref(PlanarIndex::kLegForce) - 1.0);
  // The position anchor: starting 2 m down the road changes nothing.
  JumpExecutor ex2;
  ex2.Load(Tracking(), Config());
  JumpMeasurement far = OnPlan(0, 0.0, 40.0);
  far.x_m += 2.0;
  ex2.Start(0.0, far);
  JumpMeasurement far_t = OnPlan(0, t, 40.0);
  far_t.x_m += 2.0;
  EXPECT_NEAR(ex2.Step(t, far_t).wheel_torque_nm, on.wheel_torque_nm, 1e-9);
}

TEST(JumpExecutor, StepAllocatesNothing) {
  JumpExecutor ex;
  ex.Load(Tracking(), Config());
  const double push = Tracking().phase_duration_s(0);
  ex.Start(0.0, OnPlan(0, 0.0, 40.0));
  wheelleg::testing::AllocationScope scope;
  int phases_seen = 0;
  JumpPhase last = JumpPhase::kIdle;
  for (int i = 1; i < 1000 && !ex.done(); ++i) {
    const double now = i * kDt;
    const double f = now >= push && now < push + 0.2 ? 0.0 : 40.0;
    const JumpCommand c = ex.Step(now, OnPlan(0, 0.0, f));
    if (c.phase != last) ++phases_seen;
    last = c.phase;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GE(phases_seen, 4);  // push, flight, landing, done
}

TEST(JumpExecutor, BadConfigAndBadTrackingAreNamed) {
  JumpExecutorConfig c = Config();
  c.touch_down_above_n = 5.0;
  try {
    c.Validate();
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("touch_down_above_n"), std::string::npos) << e.what();
  }
  c = Config();
  c.lift_off_cycles = 0;
  EXPECT_THROW(c.Validate(), common::ConfigError);
  c = Config();
  c.touch_down_near_m = 0.05;  // above touch_down_far_m (0.03)
  try {
    c.Validate();
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("touch_down_far_m"), std::string::npos) << e.what();
  }
  planner::JumpTracking bad;
  bad.message = "phase 1 has fewer than 2 nodes";
  JumpExecutor ex;
  try {
    ex.Load(bad, Config());
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fewer than 2 nodes"), std::string::npos);
  }
  EXPECT_FALSE(ex.loaded());
  // Not loaded: Start/Step do nothing.
  ex.Start(0.0, JumpMeasurement{});
  EXPECT_EQ(ex.Step(0.01, JumpMeasurement{}).phase, JumpPhase::kIdle);
}

}  // namespace
}  // namespace wheelleg::runtime
