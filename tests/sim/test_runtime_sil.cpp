// The onboard runtime closed around the MuJoCo plant over emulated CAN (issue 9 "Tests that must
// hold"): stand-up, balance, speed and leg-length commands, pushes, faults, MPC fallback.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>

#include "alloc_counter.hpp"
#include "runtime_sil.hpp"
#include "sim_test_util.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"
#include "wheelleg/runtime/mpc_link.hpp"

namespace wheelleg::sim {
namespace {

using dynamics::WheelLegIndex;
using runtime::Mode;
using runtime::ModeRequest;
using testing::kPresets;
using testing::RuntimeSil;

/// Largest |value| over a run.
struct Peak {
  double v = 0.0;
  void Add(double x) { v = std::max(v, std::abs(x)); }
};

TEST(RuntimeSil, StandsUpFromSittingAndBalancesTenSeconds) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    RuntimeSil sil(robot);
    const double l_sit = robot.dynamics.leg_length_min_m;
    ASSERT_TRUE(sil.Start(InitialPose{l_sit, 0.0, 0.0}));
    EXPECT_EQ(sil.mode(), Mode::kIdle);
    ASSERT_TRUE(sil.Run(0.1));
    EXPECT_EQ(sil.mode(), Mode::kIdle);
    const double t0 = sil.now_s();
    ASSERT_TRUE(sil.StandUp());
    const double stand_time = sil.now_s() - t0;
    Peak phi, theta, dx, split, l_err;
    const double l_stand = robot.control.stand_leg_length_m;
    sil.each_step = [&] {
      phi.Add(sil.truth.state[WheelLegIndex::kPhi]);
      theta.Add(sil.truth.state[WheelLegIndex::kTheta]);
      dx.Add(sil.truth.state[WheelLegIndex::kXDot]);
      split.Add(sil.truth.legs[0].theta_rad - sil.truth.legs[1].theta_rad);
      l_err.Add(sil.truth.legs[0].leg_length_m - l_stand);
      l_err.Add(sil.truth.legs[1].leg_length_m - l_stand);
    };
    ASSERT_TRUE(sil.Run(10.0));
    std::printf(
        "%s: stand-up %.2f s; 10 s balance: max |phi| %.4f rad, |theta| %.4f rad, |dx| %.3f m/s, "
        "|theta_l - theta_r| %.4f rad, |L0 - %.3f| %.4f m, clamped cycles %llu\n",
        preset, stand_time, phi.v, theta.v, dx.v, split.v, l_stand, l_err.v,
        static_cast<unsigned long long>(sil.rt->counters().clamped_commands));
    EXPECT_EQ(sil.mode(), Mode::kBalance);
    EXPECT_LT(phi.v, 0.02);
    EXPECT_LT(theta.v, 0.02);
    EXPECT_LT(dx.v, 0.05);
    EXPECT_LT(split.v, 0.01);
    EXPECT_LT(l_err.v, 0.005);
  }
}

/// Both presets, standing and balanced (mode balance) at the stand leg length.
std::unique_ptr<RuntimeSil> Balanced(const robot::RobotConfig& robot) {
  auto sil = std::make_unique<RuntimeSil>(robot);
  if (!sil->Start(InitialPose{robot.control.stand_leg_length_m, 0.0, 0.0})) return nullptr;
  if (!sil->StandUp()) {
    ADD_FAILURE() << "no stand-up";
    return nullptr;
  }
  return sil;
}

double TotalMass(const robot::RobotConfig& r) {
  return r.dynamics.body_mass_kg + r.dynamics.leg_mass_kg + r.dynamics.wheel_mass_kg;
}

TEST(RuntimeSil, FollowsHalfAMetrePerSecondAndStops) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    sil->op.command.forward_speed_mps = 0.5;
    Peak phi;
    double dx_sum = 0.0;
    int n = 0;
    sil->each_step = [&] { phi.Add(sil->truth.state[WheelLegIndex::kPhi]); };
    ASSERT_TRUE(sil->Run(3.0));
    ASSERT_TRUE(sil->Run(1.0, [&] {
      dx_sum += sil->truth.state[WheelLegIndex::kXDot];
      ++n;
      return false;
    }));
    const double mean_dx = dx_sum / n;
    const double x_moved = sil->truth.state[WheelLegIndex::kX];
    sil->op.command.forward_speed_mps = 0.0;
    ASSERT_TRUE(sil->Run(3.0));
    Peak dx_after;
    ASSERT_TRUE(sil->Run(1.0, [&] {
      dx_after.Add(sil->truth.state[WheelLegIndex::kXDot]);
      return false;
    }));
    std::printf(
        "%s: 0.5 m/s command: mean dx over the 4th s %.3f m/s, %.2f m in 4 s, max |phi| "
        "%.3f rad; 3 s after the stop command: max |dx| %.4f m/s\n",
        preset, mean_dx, x_moved, phi.v, dx_after.v);
    EXPECT_NEAR(mean_dx, 0.5, 0.03);
    EXPECT_LT(dx_after.v, 0.05);
    EXPECT_LT(phi.v, 0.25);
    EXPECT_EQ(sil->mode(), Mode::kBalance);
  }
}

TEST(RuntimeSil, FollowsALegLengthChange) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    const auto& range = robot.control.leg_length_range_m;
    for (double target : {range[1], range[0]}) {
      sil->op.command.leg_length_m = target;
      Peak phi;
      sil->each_step = [&] { phi.Add(sil->truth.state[WheelLegIndex::kPhi]); };
      ASSERT_TRUE(sil->Run(2.5));
      const double l_left = sil->truth.legs[0].leg_length_m;
      const double l_right = sil->truth.legs[1].leg_length_m;
      std::printf("%s: leg length command %.3f m: after 2.5 s L0 %.4f / %.4f m, max |phi| %.4f\n",
                  preset, target, l_left, l_right, phi.v);
      EXPECT_NEAR(l_left, target, 0.003);
      EXPECT_NEAR(l_right, target, 0.003);
      EXPECT_LT(phi.v, 0.05);
      EXPECT_EQ(sil->mode(), Mode::kBalance);
    }
  }
}

TEST(RuntimeSil, RecoversFromAPushAndALargerPushEndsFallenWithTorquesZeroed) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    const double mass = TotalMass(robot);
    const double l0 = robot.control.stand_leg_length_m;
    {
      // 0.4 m/s of the whole robot's momentum, at the body's CoM height.
      auto sil = Balanced(robot);
      ASSERT_NE(sil, nullptr);
      ASSERT_EQ(sil->rig.plant.ApplyImpulse(Eigen::Vector3d(0.4 * mass, 0.0, 0.0), l0 + 0.05),
                SimStatus::kOk);
      Peak phi;
      sil->each_step = [&] { phi.Add(sil->truth.state[WheelLegIndex::kPhi]); };
      ASSERT_TRUE(sil->Run(4.0));
      std::printf("%s: push 0.4 m/s x %.2f kg: max |phi| %.3f rad, after 4 s phi %.4f dx %.4f\n",
                  preset, mass, phi.v, sil->truth.state[WheelLegIndex::kPhi],
                  sil->truth.state[WheelLegIndex::kXDot]);
      EXPECT_EQ(sil->mode(), Mode::kBalance);
      EXPECT_LT(std::abs(sil->truth.state[WheelLegIndex::kPhi]), 0.01);
      EXPECT_LT(std::abs(sil->truth.state[WheelLegIndex::kXDot]), 0.03);
    }
    {
      auto sil = Balanced(robot);
      ASSERT_NE(sil, nullptr);
      ASSERT_EQ(sil->rig.plant.ApplyImpulse(Eigen::Vector3d(4.0 * mass, 0.0, 0.0), l0 + 0.05),
                SimStatus::kOk);
      ASSERT_TRUE(sil->Run(2.0, [&] { return sil->mode() == Mode::kFallen; }));
      ASSERT_EQ(sil->mode(), Mode::kFallen);
      EXPECT_EQ(sil->rt->modes().last_transition().to, Mode::kFallen);
      const runtime::ModeReason why = sil->rt->modes().last_transition().reason;
      EXPECT_TRUE(why == runtime::ModeReason::kFallPitch ||
                  why == runtime::ModeReason::kFallLegAngle ||
                  why == runtime::ModeReason::kFallRoll);
      // The cycle that entered fallen commanded zero on every motor, and the plant sees zero from
      // the next CAN cycle on, for zero_torque_s.
      for (const auto& side : sil->rt->commands()) {
        for (double t : side) EXPECT_EQ(t, 0.0);
      }
      EXPECT_EQ(sil->record.mode, static_cast<std::uint64_t>(Mode::kFallen));
      ASSERT_TRUE(sil->Run(0.004));
      double max_applied = 0.0;
      ASSERT_TRUE(sil->Run(0.15, [&] {
        for (const auto& side : sil->rig.bridge.applied_torques()) {
          max_applied = std::max({max_applied, std::abs(side.hip_rear_nm),
                                  std::abs(side.hip_front_nm), std::abs(side.wheel_nm)});
        }
        return false;
      }));
      std::printf("%s: push 4 m/s: fallen (%s), applied torques in the zero phase max %.3g N*m\n",
                  preset, std::string(runtime::ToString(why)).c_str(), max_applied);
      // Zero torque, up to the half LSB of the protocols' torque fields (a zero command is sent
      // as the nearest code: DM 12 bits over +-TMAX, LK one iq LSB).
      double half_lsb = 0.0;
      for (const auto& m : robot.can.motors) {
        const double lsb = m.protocol == drivers::Protocol::kDmMit
                               ? 2.0 * m.dm_limits.torque_max_nm / 4095.0
                               : m.amps_per_lsb * m.torque_constant_nm_per_a;
        half_lsb = std::max(half_lsb, 0.5 * lsb);
      }
      EXPECT_LE(max_applied, half_lsb * 1.0001);
      EXPECT_EQ(sil->mode(), Mode::kFallen);
    }
  }
}

TEST(RuntimeSil, SilencedMotorIsASafeStopWithinTheWatchdogTime) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    const drivers::MotorConfig& m =
        robot.motor(kinematics::LegSide::kRight, robot::LegJoint::kJoint4);
    ASSERT_TRUE(sil->rig.bridge.SilenceMotor(m.name, true));
    const double t0 = sil->now_s();
    ASSERT_TRUE(sil->Run(0.1, [&] { return sil->mode() == Mode::kSafeStop; }));
    const double dt = sil->now_s() - t0;
    std::printf("%s: %s silent: safe stop after %.1f ms (%s), watchdog %.0f ms\n", preset,
                m.name.c_str(), 1e3 * dt,
                std::string(runtime::ToString(sil->rt->modes().safe_stop_reason())).c_str(),
                1e3 * m.watchdog_s);
    ASSERT_EQ(sil->mode(), Mode::kSafeStop);
    EXPECT_EQ(sil->rt->modes().safe_stop_reason(), runtime::ModeReason::kStaleMotorData);
    EXPECT_EQ(sil->record.mode_fault,
              static_cast<std::uint64_t>(runtime::ModeReason::kStaleMotorData));
    // Within the watchdog time (the last feedback is up to one cycle older than the silence).
    EXPECT_LE(dt, m.watchdog_s + robot.loop_period_s() + 1e-9);
    // Stale motor data: every motor disabled.
    ASSERT_TRUE(sil->Run(0.01));
    for (auto& b : sil->rig.buses) {
      for (std::size_t i = 0; i < b->size(); ++i) {
        EXPECT_NE(b->state(i).lifecycle, drivers::Lifecycle::kActive) << b->config(i).name;
      }
    }
  }
}

TEST(RuntimeSil, ImuNanIsASafeStop) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    sil->rig.bridge.sim_imu().SetFault(SimImuFault::kNaN);
    const std::uint64_t c0 = sil->cycles;
    ASSERT_TRUE(sil->Run(0.05, [&] { return sil->mode() == Mode::kSafeStop; }));
    ASSERT_EQ(sil->mode(), Mode::kSafeStop);
    EXPECT_EQ(sil->rt->modes().safe_stop_reason(), runtime::ModeReason::kNonFinite);
    EXPECT_LE(sil->cycles - c0, 2u);
    for (const auto& side : sil->rt->commands()) {
      for (double t : side) EXPECT_EQ(t, 0.0);
    }
  }
}

/// A clock that runs away while `g_mpc_fail` is set: every deadline check of the MPC then finds
/// its deadline passed, so every solve fails (kDeadline) from that moment on.
std::atomic<bool> g_mpc_fail{false};
std::chrono::steady_clock::time_point FailingClock() {
  static std::chrono::steady_clock::duration offset{};
  if (g_mpc_fail.load()) offset += std::chrono::seconds(1);
  return std::chrono::steady_clock::now() + offset;
}

TEST(RuntimeSil, MpcBalancesAndWhenEverySolveFailsTheLqrContinuesWithTheReference) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    robot.control.balance = robot::BalanceLaw::kMpc;
    auto sil = std::make_unique<RuntimeSil>(robot);
    ASSERT_TRUE(sil->Start(InitialPose{robot.control.stand_leg_length_m, 0.0, 0.0}));
    const dynamics::WheelLegModel model(robot.dynamics);
    mpc::MpcOptions o;
    o.clock_for_testing = &FailingClock;
    // Not a timing test: a generous deadline (the shared build machine is slow under load); the
    // failing clock passes it at once.
    o.deadline_s = 1.0;
    g_mpc_fail = false;
    mpc::MpcController mpc(model, robot.limits, robot.lqr, o);
    mpc.WarmUp(robot.control.stand_leg_length_m);
    // The MPC "thread", synchronous: every solve_period_s take the request, solve, publish.
    const int every = static_cast<int>(std::lround(o.solve_period_s / robot.loop_period_s()));
    int since = every;
    sil->after_cycle = [&] {
      if (++since < every) return;
      runtime::MpcRequest req;
      if (!sil->rt->mpc_requests().TakeLatest(&req)) return;
      since = 0;
      const mpc::MpcSolution& s =
          mpc.Solve(runtime::AsState(req.x), req.reference, req.leg_length_m);
      const runtime::MpcPlan plan = runtime::PlanFromSolution(req, s, sil->rig.bridge.now_ns());
      sil->rt->mpc_plans().Publish(plan);
    };
    ASSERT_TRUE(sil->StandUp());
    sil->op.command.forward_speed_mps = 0.3;
    ASSERT_TRUE(sil->Run(2.0));
    const auto c_mpc = sil->rt->counters();
    EXPECT_GT(c_mpc.mpc_cycles, 500u);
    EXPECT_EQ(sil->rt->balance_source(), runtime::BalanceSource::kMpc);
    const double dx_mpc = sil->truth.state[WheelLegIndex::kXDot];
    // Steady MPC (the law's own cycle-to-cycle change), then the switch to the LQR.
    Peak du_steady_t, du_steady_tp, du_t, du_tp, gap_t, gap_tp;
    int switching = 0;
    mpc::Input u_prev = sil->rt->lumped_input();
    std::uint64_t seen = sil->cycles;
    sil->each_step = [&] {
      if (sil->cycles == seen) return;
      seen = sil->cycles;
      const mpc::Input u = sil->rt->lumped_input();
      const runtime::BalanceSource src = sil->rt->balance_source();
      if (src == runtime::BalanceSource::kBlend) {
        ++switching;
        du_t.Add(u[0] - u_prev[0]);
        du_tp.Add(u[1] - u_prev[1]);
        gap_t.Add(sil->rt->mpc_input()[0] - sil->rt->lqr_input()[0]);
        gap_tp.Add(sil->rt->mpc_input()[1] - sil->rt->lqr_input()[1]);
      } else if (src == runtime::BalanceSource::kMpc) {
        du_steady_t.Add(u[0] - u_prev[0]);
        du_steady_tp.Add(u[1] - u_prev[1]);
      }
      u_prev = u;
    };
    ASSERT_TRUE(sil->Run(0.5));
    // Every solve fails from now on.
    g_mpc_fail = true;
    ASSERT_TRUE(sil->Run(3.0));
    g_mpc_fail = false;
    const auto c = sil->rt->counters();
    std::printf(
        "%s: MPC balance at 0.3 m/s: dx %.3f m/s; every solve failing: %llu unusable plans, "
        "LQR since; dx after 3 s %.3f m/s; %d blend cycles, max |dT| %.4f |dTp| %.4f N*m "
        "(steady MPC |dT| %.4f |dTp| %.4f, MPC-LQR gap |T| %.4f |Tp| %.4f)\n",
        preset, dx_mpc, static_cast<unsigned long long>(c.mpc_plans_unusable),
        sil->truth.state[WheelLegIndex::kXDot], switching, du_t.v, du_tp.v, du_steady_t.v,
        du_steady_tp.v, gap_t.v, gap_tp.v);
    EXPECT_GT(c.mpc_plans_unusable, 100u);
    EXPECT_EQ(sil->step_allocations, 0u);  // Step with MPC plans, blends and the LQR
    EXPECT_EQ(sil->rt->balance_source(), runtime::BalanceSource::kLqr);
    EXPECT_EQ(sil->mode(), Mode::kBalance);
    EXPECT_NEAR(sil->truth.state[WheelLegIndex::kXDot], 0.3, 0.03);  // the reference kept
    // The switch is blended over mpc_blend_s: per cycle at most the blend step (T / blend_s) of
    // the gap between the two laws on top of the laws' own change.
    const double step = robot.loop_period_s() / robot.control.mpc_blend_s;
    EXPECT_GE(switching, static_cast<int>(std::floor(1.0 / step)) - 1);
    EXPECT_LE(du_t.v, step * gap_t.v + 2.0 * du_steady_t.v + 1e-3);
    EXPECT_LE(du_tp.v, step * gap_tp.v + 2.0 * du_steady_tp.v + 1e-3);
  }
}

TEST(RuntimeSil, StepAllocatesNothing) {
  const robot::RobotConfig robot = robot::LoadRobotConfig(kPresets[1]);
  auto sil = Balanced(robot);
  ASSERT_NE(sil, nullptr);
  ASSERT_TRUE(wheelleg::testing::MallocIsCounted());
  sil->op.command.forward_speed_mps = 0.2;
  std::size_t allocations = 0;
  int steps = 0;
  for (int k = 0; k < 400; ++k) {
    ASSERT_EQ(sil->rig.bridge.BeginStep(), SimStatus::kOk);
    if (sil->rig.bridge.IsCycleStep()) {
      wheelleg::testing::AllocationScope scope;
      (void)sil->rt->Step(sil->rig.bridge.now_ns(), sil->rig.bridge.CycleDeadlineNs());
      allocations += scope.count();
      ++steps;
    }
    ASSERT_EQ(sil->rig.bridge.EndStep(), SimStatus::kOk);
  }
  EXPECT_EQ(steps, 200);
  EXPECT_EQ(allocations, 0u);
}

// The Kalman filter's speed (wheel odometry + IMU acceleration, estimation/) against wheel
// odometry alone, on the SIL's data (quantized encoders of the real protocols, IMU noise and
// bias), the robot driving 0 -> 0.5 m/s -> 0. Both compared with the plant's truth at the
// estimate's sampling instant (the previous CAN cycle step).
TEST(RuntimeSil, KalmanSpeedErrorIsBelowWheelOdometryAlone) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    GroundTruth at_sample, now;
    bool have = false;
    double e_filter = 0.0, e_odo = 0.0, e_axle_filter = 0.0, e_axle_odo = 0.0;
    int n = 0;
    sil->after_cycle = [&] {
      sil->rig.plant.GetGroundTruth(&now);  // the state the feedback of this cycle carries
      const runtime::RuntimeEstimate& e = sil->rt->estimate();
      if (have && e.valid) {
        double hip = at_sample.state[WheelLegIndex::kXDot];
        for (const LegTruth& l : at_sample.legs) {
          hip += 0.5 * (l.leg_length_rate_mps * std::sin(l.theta_rad) +
                        l.leg_length_m * l.theta_rate_radps * std::cos(l.theta_rad));
        }
        const double axle_odo = 0.5 * (e.legs[0].axle_speed_mps + e.legs[1].axle_speed_mps);
        const double dx = at_sample.state[WheelLegIndex::kXDot];
        e_filter += std::pow(e.hip_speed_mps - hip, 2);
        e_odo += std::pow(e.wheel_speed_mps - hip, 2);
        e_axle_filter += std::pow(e.x[WheelLegIndex::kXDot] - dx, 2);
        e_axle_odo += std::pow(axle_odo - dx, 2);
        ++n;
      }
      at_sample = now;
      have = true;
    };
    sil->op.command.forward_speed_mps = 0.5;
    ASSERT_TRUE(sil->Run(3.0));
    sil->op.command.forward_speed_mps = 0.0;
    ASSERT_TRUE(sil->Run(3.0));
    ASSERT_GT(n, 2000);
    const double rms_filter = std::sqrt(e_filter / n), rms_odo = std::sqrt(e_odo / n);
    const double rms_axle_filter = std::sqrt(e_axle_filter / n);
    const double rms_axle_odo = std::sqrt(e_axle_odo / n);
    std::printf(
        "%s: hip speed RMS error: Kalman %.5f m/s, wheel odometry %.5f m/s; axle dx: "
        "Kalman + AxleFromHip %.5f m/s, odometry (E3.1) %.5f m/s\n",
        preset, rms_filter, rms_odo, rms_axle_filter, rms_axle_odo);
    EXPECT_LT(rms_filter, rms_odo);
    EXPECT_EQ(sil->mode(), Mode::kBalance);
  }
}

// Operator-side faults and refusals, through the whole chain: a jump request is refused
// ("planner not available") and recorded; E-stop, a released deadman and a lost operator link
// each end in safe stop with their reason; safe stop is left only by an idle request.
TEST(RuntimeSil, OperatorFaultsAndRefusalsAreRecordedWithTheirReason) {
  const robot::RobotConfig robot = robot::LoadRobotConfig(kPresets[0]);
  {
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    const std::uint64_t refusals = sil->rt->modes().refusal_count();
    sil->op.command.request = ModeRequest::kJump;
    ASSERT_TRUE(sil->Run(0.01));
    EXPECT_EQ(sil->mode(), Mode::kBalance);
    EXPECT_EQ(sil->rt->modes().refusal_count(), refusals + 1);
    EXPECT_EQ(sil->rt->modes().last_refusal().reason, runtime::ModeReason::kPlannerNotAvailable);
    EXPECT_EQ(sil->rt->modes().last_refusal().request, ModeRequest::kJump);
  }
  struct Fault {
    const char* name;
    std::function<void(RuntimeSil*)> inject;
    runtime::ModeReason reason;
  };
  const Fault faults[] = {
      {"E-stop", [](RuntimeSil* s) { s->op.command.estop = true; }, runtime::ModeReason::kEstop},
      {"deadman released", [](RuntimeSil* s) { s->op.command.deadman = false; },
       runtime::ModeReason::kDeadmanReleased},
      {"operator link lost", [](RuntimeSil* s) { s->op.frozen = true; },
       runtime::ModeReason::kStaleOperator},
  };
  for (const Fault& f : faults) {
    SCOPED_TRACE(f.name);
    auto sil = Balanced(robot);
    ASSERT_NE(sil, nullptr);
    f.inject(sil.get());
    ASSERT_TRUE(sil->Run(0.5, [&] { return sil->mode() == Mode::kSafeStop; }));
    ASSERT_EQ(sil->mode(), Mode::kSafeStop);
    EXPECT_EQ(sil->rt->modes().safe_stop_reason(), f.reason);
    EXPECT_EQ(sil->record.mode_reason, static_cast<std::uint64_t>(f.reason));
    // Zero torque first (the operator's faults leave the motors' data trustworthy).
    EXPECT_EQ(sil->rt->modes().policy(sil->now_s()), runtime::OutputPolicy::kZeroTorque);
    // A stand-up request is refused; idle (once the fault is gone) is accepted.
    sil->op.frozen = false;
    sil->op.command.deadman = true;
    sil->op.command.request = ModeRequest::kStandUp;
    ASSERT_TRUE(sil->Run(0.01));
    EXPECT_EQ(sil->mode(), Mode::kSafeStop);
    sil->op.command.request = ModeRequest::kIdle;
    ASSERT_TRUE(sil->Run(0.01));
    EXPECT_EQ(sil->mode(), Mode::kIdle);
  }
}

// Why the anti-split PD is in the law: without it (stiffness and damping ratio 0) the difference
// mode theta_left - theta_right of the two-legged plant, which the lumped model does not have,
// grows and folds the legs; with it the split stays at the noise level.
TEST(RuntimeSil, WithoutTheAntiSplitTermTheLegsSplitApart) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    robot.control.split_stiffness_ratio = 0.0;
    robot.control.split_damping_ratio = 0.0;
    RuntimeSil sil(robot);
    ASSERT_TRUE(sil.Start(InitialPose{robot.control.stand_leg_length_m, 0.0, 0.0}));
    sil.op.command.request = ModeRequest::kStandUp;
    Peak split;
    sil.each_step = [&] { split.Add(sil.truth.legs[0].theta_rad - sil.truth.legs[1].theta_rad); };
    ASSERT_TRUE(sil.Run(6.0, [&] { return split.v > 0.2 || sil.mode() == Mode::kFallen; }));
    std::printf("%s without anti-split: |theta_l - theta_r| reached %.3f rad after %.2f s (%s)\n",
                preset, split.v, sil.now_s(), std::string(runtime::ToString(sil.mode())).c_str());
    EXPECT_GT(split.v, 0.2);  // with the term: < 0.01 (StandsUpFromSittingAndBalancesTenSeconds)
  }
}

}  // namespace
}  // namespace wheelleg::sim
