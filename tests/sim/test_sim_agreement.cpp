// Plant agreement: the MuJoCo robot against the lumped linear model of dynamics/ (issue 10,
// item 3). The differences that remain (two five-bar legs vs one lumped rod, soft contact) are
// explained with these numbers in docs/sim.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "balance_controller.hpp"
#include "sim_test_util.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim {
namespace {

using dynamics::WheelLegIndex;
using dynamics::WheelLegState;
using dynamics::WheelLegStateMatrix;

/// x(t) of dx/dt = F x sampled every dt_s for n samples (RK4 at dt_s / 10; independent of
/// MuJoCo).
std::vector<WheelLegState> LinearResponse(const WheelLegStateMatrix& f, const WheelLegState& x0,
                                          double dt_s, int n) {
  std::vector<WheelLegState> out;
  WheelLegState x = x0;
  const double h = dt_s / 10.0;
  for (int k = 0; k < n; ++k) {
    out.push_back(x);
    for (int i = 0; i < 10; ++i) {
      const WheelLegState k1 = f * x;
      const WheelLegState k2 = f * (x + 0.5 * h * k1);
      const WheelLegState k3 = f * (x + 0.5 * h * k2);
      const WheelLegState k4 = f * (x + h * k3);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return out;
}

/// max_t |a_i(t) - b_i(t)| for state entry i.
double AbsoluteError(const std::vector<WheelLegState>& a, const std::vector<WheelLegState>& b,
                     int i) {
  double err = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) err = std::max(err, std::abs(a[k][i] - b[k][i]));
  return err;
}

/// max_t |b_i(t)|.
double Peak(const std::vector<WheelLegState>& b, int i) {
  double peak = 0.0;
  for (const WheelLegState& x : b) peak = std::max(peak, std::abs(x[i]));
  return peak;
}

/// max_t |a_i(t) - b_i(t)| / max_t |b_i(t)| for state entry i.
double RelativeError(const std::vector<WheelLegState>& a, const std::vector<WheelLegState>& b,
                     int i) {
  double err = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    err = std::max(err, std::abs(a[k][i] - b[k][i]));
    scale = std::max(scale, std::abs(b[k][i]));
  }
  return err / scale;
}

struct Response {
  std::vector<WheelLegState> mujoco;
  std::vector<WheelLegState> linear;
  bool ok = true;
};

/// MuJoCo from theta0 (leg lengths held by the PD, wheel and leg torques u = -K X or 0) against
/// the linear model at the same L0 (dX/dt = (A - B K) X), n samples of 1 ms.
Response Compare(const robot::RobotConfig& robot, double theta0, bool lqr_on, int n) {
  const double l0 = testing::StandingLegLength(robot);
  const dynamics::WheelLegModel model(robot.dynamics);
  WheelLegStateMatrix a;
  dynamics::WheelLegInputMatrix b;
  model.Linearize(l0, &a, &b);
  const lqr::WheelLegGain k = lqr_on ? testing::LqrGain(robot, l0) : lqr::WheelLegGain::Zero();
  MujocoPlant plant = MujocoPlant::Generated(robot);
  Response run;
  if (plant.Reset(InitialPose{l0, theta0, 0.0}) != SimStatus::kOk) run.ok = false;
  testing::BalanceController c(plant, k, l0, lqr_on);
  for (int i = 0; i < n && run.ok; ++i) {
    run.ok = plant.Step1() == SimStatus::kOk && c.Update(&plant) && plant.Step2() == SimStatus::kOk;
    run.mujoco.push_back(c.truth().state);
  }
  WheelLegState x0 = WheelLegState::Zero();
  x0[WheelLegIndex::kTheta] = theta0;
  run.linear = LinearResponse(a - b * k, x0, plant.timestep_s(), n);
  return run;
}

// Motors off for balance (u = 0; the leg lengths held by the PD, as the model's fixed L0): the
// first 0.2 s of the fall from a 0.01 rad leg tilt. theta grows about 9 times; the nonlinear
// terms are below 1 % at these angles, so what remains is the model difference. Tolerances
// (relative to each entry's peak): dm_balance 5 % (theta), 10 % (x, phi); rm_infantry, whose
// legs are 9 % of its mass and whose five-bar mass sits higher than the lumped rod's (docs/sim.md,
// measured 18 %, 20 %, 24 %), 25 % / 30 %; the leg-mass test below shows where it comes from.
TEST(PlantAgreement, OpenLoopFallMatchesTheLinearizedModel) {
  struct Tolerance {
    double theta, x, phi;
  };
  const Tolerance tolerances[] = {{0.05, 0.10, 0.10}, {0.25, 0.30, 0.30}};
  for (int p = 0; p < 2; ++p) {
    const char* preset = testing::kPresets[p];
    const Tolerance& tol = tolerances[p];
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    const Response run = Compare(robot, 0.01, /*lqr_on=*/false, 200);
    ASSERT_TRUE(run.ok) << preset;
    const double e_theta = RelativeError(run.mujoco, run.linear, WheelLegIndex::kTheta);
    const double e_x = RelativeError(run.mujoco, run.linear, WheelLegIndex::kX);
    const double e_phi = RelativeError(run.mujoco, run.linear, WheelLegIndex::kPhi);
    std::printf(
        "[ sim ] %s open loop 0.2 s: theta %.4f (%.4f vs %.4f rad at the end), x %.4f, "
        "phi %.4f relative error\n",
        preset, e_theta, run.mujoco.back()[0], run.linear.back()[0], e_x, e_phi);
    RecordProperty(std::string(preset) + "_open_theta", std::to_string(e_theta));
    EXPECT_LT(e_theta, tol.theta) << preset;
    EXPECT_LT(e_x, tol.x) << preset;
    EXPECT_LT(e_phi, tol.phi) << preset;
  }
}

// The lumped LQR of lqr/ on the two-legged MuJoCo robot: it balances for 5 s, and its first
// second from a 0.05 rad leg tilt follows the linear closed loop (A - B K): theta within 2 % and
// x within 5 % of their peaks (measured 0.7 % / 1.6 % dm, 0.4 % / 0.4 % rm); phi moves less
// than 3 mrad in this response, so it is held to 1 mrad absolute (2 % of the initial tilt).
TEST(PlantAgreement, LumpedLqrBalancesAndFollowsTheLinearClosedLoop) {
  for (const char* preset : testing::kPresets) {
    const robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    const Response run = Compare(robot, 0.05, /*lqr_on=*/true, 5000);
    ASSERT_TRUE(run.ok) << preset;
    const std::vector<WheelLegState> first(run.mujoco.begin(), run.mujoco.begin() + 1000);
    const std::vector<WheelLegState> first_lin(run.linear.begin(), run.linear.begin() + 1000);
    const double e_theta = RelativeError(first, first_lin, WheelLegIndex::kTheta);
    const double e_x = RelativeError(first, first_lin, WheelLegIndex::kX);
    const double e_phi = RelativeError(first, first_lin, WheelLegIndex::kPhi);
    std::printf(
        "[ sim ] %s closed loop 1 s: theta %.4f, x %.4f, phi %.4f relative error; peaks "
        "theta %.4f x %.4f phi %.5f, abs errors %.5f %.5f %.5f\n",
        preset, e_theta, e_x, e_phi, Peak(first_lin, 0), Peak(first_lin, 2), Peak(first_lin, 4),
        AbsoluteError(first, first_lin, 0), AbsoluteError(first, first_lin, 2),
        AbsoluteError(first, first_lin, 4));
    RecordProperty(std::string(preset) + "_closed_theta", std::to_string(e_theta));
    EXPECT_LT(e_theta, 0.02) << preset;
    EXPECT_LT(e_x, 0.05) << preset;
    EXPECT_LT(AbsoluteError(first, first_lin, WheelLegIndex::kPhi), 1e-3) << preset;
    // Balanced at the end: back near the upright equilibrium.
    const WheelLegState& end = run.mujoco.back();
    EXPECT_LT(std::abs(end[WheelLegIndex::kTheta]), 0.01) << preset;
    EXPECT_LT(std::abs(end[WheelLegIndex::kPhi]), 0.01) << preset;
    EXPECT_LT(std::abs(end[WheelLegIndex::kXDot]), 0.05) << preset;
  }
}

// rm_infantry with 2 % of its leg mass in both the robot file and the plant (MuJoCo needs positive
// masses): the 18 % open-loop difference above drops to a few percent, so it is the five-bar's
// mass distribution against the lumped rod (docs/sim.md). Tolerance 4 % open loop (measured
// 1.6 %, 2.1 %, 1.2 %); closed loop theta 4 %, x 6 % (measured 2.0 %, 3.9 %).
TEST(PlantAgreement, WithoutLegMassTheRmDifferenceVanishes) {
  {
    const char* preset = testing::kPresets[1];
    robot::RobotConfig robot = robot::LoadRobotConfig(preset);
    robot.dynamics.leg_mass_kg *= 0.02;
    const Response open = Compare(robot, 0.01, false, 200);
    const Response closed = Compare(robot, 0.05, true, 1000);
    ASSERT_TRUE(open.ok && closed.ok) << preset;
    std::printf(
        "[ sim ] %s massless legs: open loop theta %.4f x %.4f phi %.4f; closed loop "
        "theta %.4f x %.4f phi %.4f\n",
        preset, RelativeError(open.mujoco, open.linear, 0),
        RelativeError(open.mujoco, open.linear, 2), RelativeError(open.mujoco, open.linear, 4),
        RelativeError(closed.mujoco, closed.linear, 0),
        RelativeError(closed.mujoco, closed.linear, 2),
        RelativeError(closed.mujoco, closed.linear, 4));
    EXPECT_LT(RelativeError(open.mujoco, open.linear, 0), 0.04);
    EXPECT_LT(RelativeError(open.mujoco, open.linear, 2), 0.04);
    EXPECT_LT(RelativeError(open.mujoco, open.linear, 4), 0.04);
    EXPECT_LT(RelativeError(closed.mujoco, closed.linear, 0), 0.04);
    EXPECT_LT(RelativeError(closed.mujoco, closed.linear, 2), 0.06);
  }
}

}  // namespace
}  // namespace wheelleg::sim
