// The delay margin of the balance loop as the runtime builds it (issue 9, "Rate and latency"):
// DARE gains at the loop period, feedback one CAN cycle old, predicted forward one period with
// the model. Target: stable with at least twice the loop's own sensing-to-command latency, at
// every leg length of both presets.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "wheelleg/lqr/sampled_loop.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/latency.hpp"
#include "wheelleg/runtime/runtime.hpp"

namespace wheelleg::runtime {
namespace {

const char* const kPresets[] = {"config/dm_balance.yaml", "config/rm_infantry.yaml"};

struct Plant {
  Eigen::MatrixXd a, b;
};
Plant LinearAt(const robot::RobotConfig& robot, double l0) {
  dynamics::WheelLegStateMatrix a;
  dynamics::WheelLegInputMatrix b;
  dynamics::WheelLegModel(robot.dynamics).Linearize(l0, &a, &b);
  return {a, b};
}

// The lifted loop without measurement age and predictor is the loop of lqr/sampled_loop.hpp (an
// independent implementation of the same sampled system), at any transport delay; with feedback
// one period old and no predictor it is that loop at one period of delay; with the one-period
// predictor and no extra delay the prediction is exact, so the loop has the undelayed loop's
// spectral radius (the extra eigenvalues are the predictor's, at 0).
TEST(CompensatedLoop, AgreesWithTheSampledLoopOfLqrInItsSpecialCases) {
  const robot::RobotConfig robot = robot::LoadRobotConfig(kPresets[1]);
  const double t = robot.loop_period_s();
  const lqr::GainScheduleResult s = DesignBalanceSchedule(robot);
  ASSERT_TRUE(s.ok) << s.message;
  for (double l0 : {0.11, 0.2, 0.35}) {
    const Plant p = LinearAt(robot, l0);
    const Eigen::MatrixXd k = s.schedule.Evaluate(l0);
    for (double delay : {0.0, 0.3 * t, t, 1.7 * t, 2.5 * t}) {
      EXPECT_NEAR(CompensatedLoopSpectralRadius(p.a, p.b, k, t, 0, 0, delay),
                  lqr::SampledLoopSpectralRadius(p.a, p.b, k, t, delay), 1e-9);
    }
    EXPECT_NEAR(CompensatedLoopSpectralRadius(p.a, p.b, k, t, 1, 0, 0.0),
                lqr::SampledLoopSpectralRadius(p.a, p.b, k, t, t), 1e-9);
    EXPECT_NEAR(CompensatedLoopSpectralRadius(p.a, p.b, k, t, 1, 1, 0.0),
                lqr::SampledLoopSpectralRadius(p.a, p.b, k, t, 0.0), 1e-7);
  }
  const Plant p = LinearAt(robot, 0.2);
  const Eigen::MatrixXd k = s.schedule.Evaluate(0.2);
  EXPECT_TRUE(std::isinf(CompensatedLoopSpectralRadius(p.a, p.b, k, t, -1, 0, 0.0)));
  EXPECT_TRUE(std::isinf(CompensatedLoopSpectralRadius(p.a, p.b, k, t, 1, 1, -1e-3)));
  EXPECT_TRUE(std::isinf(CompensatedLoopSpectralRadius(p.a, p.b, k.transpose(), t, 1, 1, 0.0)));
}

TEST(CompensatedLoop, DelayMarginIsAtLeastTwiceTheLatencyAtEveryLegLengthOfBothPresets) {
  for (const char* preset : kPresets) {
    SCOPED_TRACE(preset);
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    const double t = robot.loop_period_s();
    EXPECT_EQ(t, 0.002);  // 500 Hz CAN in both presets
    const int age = 1;    // feedback of the previous bus cycle
    const int predict = robot.control.latency_compensation_periods;
    EXPECT_EQ(predict, 1);
    const double latency = age * t;
    const lqr::GainScheduleResult s = DesignBalanceSchedule(robot);
    ASSERT_TRUE(s.ok) << s.message;
    const double lo = robot.dynamics.leg_length_min_m, hi = robot.dynamics.leg_length_max_m;
    double worst_total = 1e9, worst_l0 = lo, worst_plain = 1e9;
    std::printf(
        "%s (T = %.1f ms, latency %.1f ms):\n  L0 [m]  rho   total latency margin [ms] "
        "(with predictor / without)\n",
        preset, 1e3 * t, 1e3 * latency);
    const int n = static_cast<int>(std::ceil((hi - lo) / 0.005));
    for (int i = 0; i <= n; ++i) {
      const double l0 = lo + (hi - lo) * i / n;
      const Plant p = LinearAt(robot, l0);
      const Eigen::MatrixXd k = s.schedule.Evaluate(l0);
      const CompensatedLoopMargin m = CompensatedLoopMarginOf(p.a, p.b, k, t, age, predict, 8 * t);
      const CompensatedLoopMargin plain = CompensatedLoopMarginOf(p.a, p.b, k, t, age, 0, 8 * t);
      if (i % 4 == 0 || i == n) {
        std::printf("  %.3f  %.5f  %.2f / %.2f\n", l0, m.spectral_radius,
                    1e3 * m.total_latency_margin_s, 1e3 * plain.total_latency_margin_s);
      }
      EXPECT_LT(m.spectral_radius, 1.0) << l0;
      EXPECT_GE(m.total_latency_margin_s, 2.0 * latency) << "L0 = " << l0;
      if (m.total_latency_margin_s < worst_total) {
        worst_total = m.total_latency_margin_s;
        worst_l0 = l0;
      }
      worst_plain = std::min(worst_plain, plain.total_latency_margin_s);
    }
    std::printf(
        "  smallest: %.2f ms at L0 = %.3f m with the predictor (%.2f ms without); "
        "target %.1f ms\n",
        1e3 * worst_total, worst_l0, 1e3 * worst_plain, 2e3 * latency);
  }
}

// Why rm_infantry's control: section carries its own balance weights: with the lqr: weights
// (Reborn's r = [1, 0.25]) the DARE loop at 500 Hz tolerates less than twice its latency at the
// shortest leg even with the predictor.
TEST(CompensatedLoop, RmInfantrysLqrWeightsMissTheTargetAtTheShortestLeg) {
  robot::RobotConfig robot = robot::LoadRobotConfig(kPresets[1]);
  ASSERT_TRUE(robot.control.has_balance_weights);
  EXPECT_EQ(robot.control.balance_r[0], 10.0);
  EXPECT_EQ(robot.control.balance_r[1], 4.0);
  robot.control.has_balance_weights = false;  // back to lqr.q, lqr.r
  EXPECT_EQ(robot.lqr.r_diag[1], 0.25);
  const double t = robot.loop_period_s();
  const lqr::GainScheduleResult s = DesignBalanceSchedule(robot);
  ASSERT_TRUE(s.ok) << s.message;
  const double l0 = robot.dynamics.leg_length_min_m;
  const Plant p = LinearAt(robot, l0);
  const CompensatedLoopMargin m =
      CompensatedLoopMarginOf(p.a, p.b, s.schedule.Evaluate(l0), t, 1, 1, 8 * t);
  std::printf("rm_infantry with lqr: weights at L0 = %.2f m: total latency margin %.2f ms\n", l0,
              1e3 * m.total_latency_margin_s);
  EXPECT_LT(m.total_latency_margin_s, 2.0 * t);
  EXPECT_GT(m.total_latency_margin_s, t);  // stable at its own latency, though
}

}  // namespace
}  // namespace wheelleg::runtime
