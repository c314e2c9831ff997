// Closed loops of the nonlinear model (RK4, torque saturation) under the MPC and the LQR:
// recovery of small tilts on both presets, speed and leg-length references, delay, and the
// region of attraction with the torque limits active. MPC deadlines are off here so the runs
// are deterministic (the deadline path is tested in test_mpc_controller.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "mpc_test_support.hpp"
#include "wheelleg/mpc/closed_loop.hpp"

namespace wheelleg::mpc {
namespace {

ClosedLoopOptions Deterministic(ControllerKind kind, double duration_s) {
  ClosedLoopOptions o;
  o.controller = kind;
  o.duration_s = duration_s;
  o.mpc.deadline_s = std::numeric_limits<double>::infinity();
  return o;
}

State Tilt(double theta0_rad) {
  State x = State::Zero();
  x(0) = theta0_rad;
  return x;
}

TEST(ClosedLoop, BothControllersRecoverASmallTiltOnBothPresets) {
  for (const auto& robot : {testing::DmBalance(), testing::RmInfantry()}) {
    const dynamics::WheelLegModel model(robot.dynamics);
    for (auto kind : {ControllerKind::kLqr, ControllerKind::kMpc}) {
      const ClosedLoopResult r =
          RunClosedLoop(model, robot.limits, robot.lqr, Tilt(0.1), Deterministic(kind, 2.5));
      EXPECT_TRUE(r.recovered) << robot.name << " " << ToString(kind);
      EXPECT_FALSE(r.fell);
      EXPECT_NEAR(r.max_abs_theta_rad, 0.1, 0.02) << robot.name << " " << ToString(kind);
      EXPECT_LT(r.settle_time_s, 2.0);
      if (kind == ControllerKind::kMpc) {
        EXPECT_EQ(r.fallbacks, 0) << robot.name;
        EXPECT_EQ(r.solves, 250);  // 2.5 s at 100 Hz
      }
    }
  }
}

TEST(ClosedLoop, MpcTracksAForwardSpeedCommand) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  ClosedLoopOptions o = Deterministic(ControllerKind::kMpc, 3.0);
  o.reference.speed_mps = 0.3;
  const ClosedLoopResult r = RunClosedLoop(model, robot.limits, robot.lqr, State::Zero(), o);
  EXPECT_FALSE(r.fell);
  EXPECT_NEAR(r.mean_speed_last_second_mps, 0.3, 0.03);
  EXPECT_EQ(r.fallbacks, 0);
}

TEST(ClosedLoop, MpcBalancesWhileTheLegLengthChanges) {
  const robot::RobotConfig robot = testing::RmInfantry();
  const dynamics::WheelLegModel model(robot.dynamics);
  ClosedLoopOptions o = Deterministic(ControllerKind::kMpc, 2.0);
  o.leg_length_m = 0.15;
  o.leg_length_end_m = 0.30;  // stand up over 2 s
  const ClosedLoopResult r = RunClosedLoop(model, robot.limits, robot.lqr, Tilt(0.05), o);
  EXPECT_TRUE(r.recovered);
  EXPECT_EQ(r.fallbacks, 0);
}

// The seed-style LQR gains are fast (closed-loop poles beyond 300 rad/s): measured when written,
// rm_infantry recovers with 2 ms of delay and not with 3 ms, dm_balance with 3 ms and not 4 ms.
TEST(ClosedLoop, LqrToleratesTwoMillisecondsOfDelayButNotFour) {
  const robot::RobotConfig robot = testing::RmInfantry();
  const dynamics::WheelLegModel model(robot.dynamics);
  ClosedLoopOptions o = Deterministic(ControllerKind::kLqr, 3.0);
  o.delay_s = 0.002;
  o.keep_log = true;
  const ClosedLoopResult r = RunClosedLoop(model, robot.limits, robot.lqr, Tilt(0.1), o);
  EXPECT_TRUE(r.recovered);
  // The delay is visible in the log: the first 2 applied inputs are zero, the 3rd is not.
  ASSERT_GT(r.log.size(), 3u);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.log[i].u, Input::Zero());
  EXPECT_NE(r.log[2].u, Input::Zero());
  o.delay_s = 0.004;
  EXPECT_FALSE(RunClosedLoop(model, robot.limits, robot.lqr, Tilt(0.1), o).recovered);
}

TEST(ClosedLoop, AppliedTorquesNeverExceedTheLimits) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  ClosedLoopOptions o = Deterministic(ControllerKind::kLqr, 1.0);
  o.keep_log = true;
  const ClosedLoopResult r = RunClosedLoop(model, robot.limits, robot.lqr, Tilt(1.0), o);
  bool saturated = false;
  for (const ClosedLoopSample& s : r.log) {
    EXPECT_LE(std::abs(s.u(0)), robot.limits.wheel_torque_max_nm);
    EXPECT_LE(std::abs(s.u(1)), robot.limits.hip_torque_max_nm);
    saturated = saturated || std::abs(s.u(0)) == robot.limits.wheel_torque_max_nm ||
                std::abs(s.u(1)) == robot.limits.hip_torque_max_nm;
  }
  EXPECT_TRUE(saturated);
  const std::string csv = ClosedLoopLogCsv(r.log);
  EXPECT_EQ(csv.substr(0, 15), "t_s,theta_rad,d");
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), r.log.size() + 1);
}

TEST(ClosedLoop, BadOptionsAreRejected) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  ClosedLoopOptions o = Deterministic(ControllerKind::kLqr, 1.0);
  o.leg_length_m = 0.5;  // outside 0.065..0.18
  EXPECT_THROW(RunClosedLoop(model, robot.limits, robot.lqr, Tilt(0.1), o), std::invalid_argument);
  o = Deterministic(ControllerKind::kLqr, 1.0);
  o.plant_step_s = 0.0;
  EXPECT_THROW(RunClosedLoop(model, robot.limits, robot.lqr, Tilt(0.1), o), std::invalid_argument);
  o = Deterministic(ControllerKind::kLqr, 1.0);
  EXPECT_THROW(RunClosedLoop(model, robot.limits, robot.lqr, Tilt(std::nan("")), o),
               std::invalid_argument);
}

// Region of attraction where the torque limits decide: hip and wheel limits at 25 % of the
// preset's values. (With the presets' own limits the saturated LQR already recovers every
// leg angle up to the 1.2 rad fall threshold, beyond the MPC's 0.8 rad planning bound; see
// docs/mpc.md.) Measured when written by bisection to 0.01 rad: saturated LQR 0.62 rad
// (dm_balance) and 0.41 rad (rm_infantry); the MPC recovers 0.68 and 0.47. Here: at a tilt
// 0.04 rad beyond the LQR's limit, the LQR fails and the MPC recovers.
TEST(ClosedLoop, MpcRecoversLargerTiltsThanSaturatedLqr) {
  struct Case {
    robot::RobotConfig robot;
    double theta0_rad;
  };
  for (Case c : {Case{testing::DmBalance(), 0.66}, Case{testing::RmInfantry(), 0.45}}) {
    c.robot.limits.wheel_torque_max_nm *= 0.25;
    c.robot.limits.hip_torque_max_nm *= 0.25;
    const dynamics::WheelLegModel model(c.robot.dynamics);
    const ClosedLoopResult lqr =
        RunClosedLoop(model, c.robot.limits, c.robot.lqr, Tilt(c.theta0_rad),
                      Deterministic(ControllerKind::kLqr, 4.0));
    const ClosedLoopResult mpc =
        RunClosedLoop(model, c.robot.limits, c.robot.lqr, Tilt(c.theta0_rad),
                      Deterministic(ControllerKind::kMpc, 4.0));
    EXPECT_FALSE(lqr.recovered) << c.robot.name;
    EXPECT_TRUE(mpc.recovered) << c.robot.name;
  }
}

}  // namespace
}  // namespace wheelleg::mpc
