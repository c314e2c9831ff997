#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "wheel_leg_test_params.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::lqr {
namespace {

TEST(WheelLegLqr, DmBalancePresetReproducesSeedGetKLength) {
  // The seed's get_k_length(L): A, B of the model with R1 = 0.0603, L1 = LM1 = L/2, ... (typed in
  // wheel_leg_test_params.hpp from the seed), linearized by the independent Lagrangian, then
  // K = lqr(A, B, diag([1 0.07 10 5 300 0.6]), diag([20 1])) in continuous time.
  const robot::RobotConfig cfg = robot::LoadRobotConfig("config/dm_balance.yaml");
  const dynamics::WheelLegModel model(cfg.dynamics);
  const Eigen::MatrixXd q = Eigen::Matrix<double, 6, 1>(1, 0.07, 10, 5, 300, 0.6).asDiagonal();
  const Eigen::MatrixXd r = Eigen::Vector2d(20, 1).asDiagonal();
  for (int k = 0; k <= 10; ++k) {  // L0 = 0.065, 0.0765, ..., 0.18 m
    const double L0 = 0.065 + 0.0115 * k;
    dynamics::WheelLegStateMatrix a_seed, a;
    dynamics::WheelLegInputMatrix b_seed, b;
    testing::LagrangianLinearization(testing::SeedGetKLengthPhysical(L0), &a_seed, &b_seed);
    model.Linearize(L0, &a, &b);
    EXPECT_LE((a - a_seed).norm(), 1e-10 * a_seed.norm()) << "L0 = " << L0;
    EXPECT_LE((b - b_seed).norm(), 1e-10 * b_seed.norm()) << "L0 = " << L0;
    const RiccatiResult seed = SolveCare(a_seed, b_seed, q, r);
    const RiccatiResult mine = DesignWheelLegLqr(model, L0, cfg.lqr);
    ASSERT_TRUE(seed.ok() && mine.ok()) << seed.message << mine.message;
    EXPECT_LE((mine.K - seed.K).norm(), 1e-8 * seed.K.norm()) << "L0 = " << L0;
  }
}

TEST(WheelLegLqr, SeedGainSignsAndMagnitudeAreThoseOfABalancer) {
  // Physical sanity of u = -K x at L0 = 0.14 (signs from the model's conventions, not numbers
  // from the code): leaning forward (theta > 0, hip ahead) must drive the wheel forward (T > 0,
  // K(0,0) < 0) and a body pitched nose-up must be corrected by the hip (Tp < 0, K(1,4) > 0).
  const robot::RobotConfig cfg = robot::LoadRobotConfig("config/dm_balance.yaml");
  const RiccatiResult r = DesignWheelLegLqr(dynamics::WheelLegModel(cfg.dynamics), 0.14, cfg.lqr);
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r.K(0, 0), 0.0);
  EXPECT_GT(r.K(1, 4), 0.0);
}

TEST(WheelLegLqr, EveryLegLengthOfBothPresetsIsStableWithSmallResidual) {
  for (const char* file : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const robot::RobotConfig cfg = robot::LoadRobotConfig(file);
    const dynamics::WheelLegModel model(cfg.dynamics);
    for (double dt : {0.0, 0.001}) {
      const double lo = cfg.dynamics.leg_length_min_m, hi = cfg.dynamics.leg_length_max_m;
      const int steps = static_cast<int>(std::floor((hi - lo) / 0.0025 + 1e-9));  // 2.5 mm apart
      for (int k = 0; k <= steps; ++k) {
        const double L0 = lo + 0.0025 * k;
        const RiccatiResult r = DesignWheelLegLqr(model, L0, cfg.lqr, dt);
        ASSERT_TRUE(r.ok()) << file << " L0 = " << L0 << ": " << r.message;
        EXPECT_LT(r.relative_residual, 1e-9) << file << " L0 = " << L0;
        for (Eigen::Index i = 0; i < r.closed_loop_eigenvalues.size(); ++i) {
          if (dt > 0) {
            EXPECT_LT(std::abs(r.closed_loop_eigenvalues[i]), 1.0) << file << " L0 = " << L0;
          } else {
            EXPECT_LT(r.closed_loop_eigenvalues[i].real(), 0.0) << file << " L0 = " << L0;
          }
        }
      }
    }
  }
}

TEST(GainSchedule, SeedRobotClosedLoopPolesMatchIndependentRederivation) {
  // wheel-leg-practice.md section 3.2: an independent sympy + scipy-CARE re-derivation with the
  // seed parameters and weights over L0 = 0.10-0.36 m finds all closed-loop poles with Re < -1.6.
  robot::RobotConfig cfg = robot::LoadRobotConfig("config/dm_balance.yaml");
  cfg.dynamics.leg_length_min_m = 0.10;
  cfg.dynamics.leg_length_max_m = 0.36;
  const GainScheduleResult res =
      ComputeGainSchedule(dynamics::WheelLegModel(cfg.dynamics), cfg.lqr, {0.01, 3, 0.0});
  ASSERT_TRUE(res.ok) << res.message;
  for (std::size_t i = 0; i < res.schedule.leg_lengths_m.size(); ++i) {
    EXPECT_LT(res.schedule.worst_real_eig[i], -1.6) << "L0 = " << res.schedule.leg_lengths_m[i];
  }
}

TEST(GainSchedule, CubicFitOfSeedRobot) {
  // The same re-derivation reports a worst cubic-fit error of about 1.4 % over 0.065-0.18 m; our
  // measure also checks the mid-points between samples, so allow up to 2 %.
  const robot::RobotConfig cfg = robot::LoadRobotConfig("config/dm_balance.yaml");
  const dynamics::WheelLegModel model(cfg.dynamics);
  const GainScheduleResult res = ComputeGainSchedule(model, cfg.lqr, {0.005, 3, 0.0});
  ASSERT_TRUE(res.ok) << res.message;
  const GainSchedule& s = res.schedule;
  EXPECT_EQ(s.leg_lengths_m.size(), 24u);  // 0.065, 0.070, ..., 0.180
  EXPECT_LT(s.max_relative_fit_error, 0.02);
  EXPECT_GT(s.max_relative_fit_error, 0.0);
  // A quintic fits strictly better than a cubic, a linear fit strictly worse.
  const double e5 =
      ComputeGainSchedule(model, cfg.lqr, {0.005, 5, 0.0}).schedule.max_relative_fit_error;
  const double e1 =
      ComputeGainSchedule(model, cfg.lqr, {0.005, 1, 0.0}).schedule.max_relative_fit_error;
  EXPECT_LT(e5, s.max_relative_fit_error);
  EXPECT_GT(e1, s.max_relative_fit_error);
  // The fit evaluated at a sample is near the exact gain there.
  for (std::size_t i = 0; i < s.leg_lengths_m.size(); ++i) {
    const WheelLegGain k = s.Evaluate(s.leg_lengths_m[i]);
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 6; ++c) {
        EXPECT_NEAR(k(r, c), s.gains[i](r, c),
                    0.02 * s.gains[i].row(r).cwiseAbs().maxCoeff() + 1e-9);
      }
    }
  }
}

TEST(GainSchedule, BadOptionsAreReported) {
  const robot::RobotConfig cfg = robot::LoadRobotConfig("config/dm_balance.yaml");
  const dynamics::WheelLegModel model(cfg.dynamics);
  GainScheduleResult r = ComputeGainSchedule(model, cfg.lqr, {0.1, 3, 0.0});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("fewer than the 4 a degree-3 fit needs"), std::string::npos)
      << r.message;
  r = ComputeGainSchedule(model, cfg.lqr, {-1.0, 3, 0.0});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("step must be a positive"), std::string::npos);
}

TEST(GainSchedule, CHeaderCompilesAndAgreesWithTheSchedule) {
  const robot::RobotConfig cfg = robot::LoadRobotConfig("config/dm_balance.yaml");
  const GainScheduleResult res =
      ComputeGainSchedule(dynamics::WheelLegModel(cfg.dynamics), cfg.lqr, {0.005, 3, 0.0});
  ASSERT_TRUE(res.ok);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("wheelleg_header_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "gains.h") << GainScheduleToCHeader(res.schedule, cfg.lqr, cfg.name);
  std::ofstream(dir / "main.c")
      << "#include <stdio.h>\n#include \"gains.h\"\n"
         "int main(void) { float k[2][6]; wheelleg_gain_eval(0.1234f, k);\n"
         "  for (int i = 0; i < 2; ++i) for (int j = 0; j < 6; ++j) printf(\"%.9g\\n\", k[i][j]);\n"
         "  return 0; }\n";
  const std::string cmd = "cc -std=c99 -Wall -Werror -pedantic -o " + (dir / "prog").string() +
                          " " + (dir / "main.c").string() + " && " + (dir / "prog").string() +
                          " > " + (dir / "out.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(dir / "out.txt");
  const WheelLegGain k = res.schedule.Evaluate(0.1234);
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 6; ++j) {
      double v = 0.0;
      ASSERT_TRUE(in >> v);
      EXPECT_NEAR(v, k(i, j), 1e-5 * std::max(1.0, std::abs(k(i, j))));  // float precision
    }
  }
  const nlohmann::json j =
      nlohmann::json::parse(GainScheduleToJson(res.schedule, cfg.lqr, cfg.name));
  EXPECT_EQ(j["degree"], 3);
  EXPECT_EQ(j["samples"].size(), res.schedule.leg_lengths_m.size());
  EXPECT_DOUBLE_EQ(j["coefficients"][1][4][2].get<double>(),
                   res.schedule.coefficients[(1 * 6 + 4) * 4 + 2]);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wheelleg::lqr
