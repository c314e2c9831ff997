// The onboard runtime closed around the MuJoCo plant over emulated CAN (issue 9 "Tests that must
// hold"): stand-up, balance, speed and leg-length commands, pushes, faults, MPC fallback.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "runtime_sil.hpp"
#include "sim_test_util.hpp"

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

}  // namespace
}  // namespace wheelleg::sim
