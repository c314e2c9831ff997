// Regression of MpcController against a fixture recorded from the code BEFORE the port of the
// Ipopt adapter into optim/ (tests/mpc/data/mpc_regression_before_optim_port.txt, recorded from
// commit 3c30606 on main). It is NOT an independent golden value: it pins that commit's
// behaviour (status, iterations, KKT status, u0, K_mpc) so the port can show it changed nothing.
// A set of solves: dm_balance and rm_infantry, both schemes, nonlinear model, default options
// with the deadline off (deterministic) and that commit's tol 1e-6 and warm-start mu_init 1e-4,
// each sequence one cold solve and three warm ones.
//
// Re-recording (only when a behaviour change is intended, and then say so in the commit):
//   WHEELLEG_RECORD_MPC_FIXTURE=tests/mpc/data/<new file>
//   build/release/tests/mpc/test_mpc_regression
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "mpc_test_support.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"

namespace wheelleg::mpc {
namespace {

constexpr const char* kFixture = "tests/mpc/data/mpc_regression_before_optim_port.txt";

struct Record {
  std::string label;
  int status = 0, iterations = 0, kkt = 0;
  Input u0 = Input::Zero();
  Gain k = Gain::Zero();
};

std::vector<Record> RunSolves() {
  std::vector<Record> out;
  for (const auto& robot : {testing::DmBalance(), testing::RmInfantry()}) {
    const dynamics::WheelLegModel model(robot.dynamics);
    const double l0 = 0.5 * (robot.dynamics.leg_length_min_m + robot.dynamics.leg_length_max_m);
    for (auto scheme : {CollocationScheme::kTrapezoidal, CollocationScheme::kHermiteSimpson}) {
      MpcOptions o;
      o.transcription.scheme = scheme;
      o.deadline_s = std::numeric_limits<double>::infinity();
      // The fixture's tolerance and warm start (tol 1e-6, mu_init 1e-4; the defaults are 1e-8
      // and 1e-9 since stop 17 of issue 12, which changes the solves on purpose:
      // MpcAccuracy.WarmStartedSuiteSparseFirstInputMatchesTheExactQp).
      o.tolerance = 1e-6;
      o.warm_mu_init = 1e-4;
      MpcController mpc(model, robot.limits, robot.lqr, o);
      // Start states: small tilt, large tilt with saturated torques, moving with a speed command.
      const std::vector<std::pair<State, MpcReference>> starts = {
          {(State() << 0.1, 0.0, 0.0, 0.0, 0.05, 0.0).finished(), MpcReference{}},
          {(State() << 0.4, 0.5, 0.0, 0.2, -0.1, 0.3).finished(), MpcReference{}},
          {(State() << -0.05, 0.2, 0.1, 0.4, 0.02, -0.1).finished(), MpcReference{0.0, 1.0}},
      };
      for (std::size_t si = 0; si < starts.size(); ++si) {
        mpc.ResetWarmStart();
        State x = starts[si].first;
        for (int step = 0; step < 4; ++step) {  // step 0 cold, 1..3 warm
          const MpcSolution& s = mpc.Solve(x, starts[si].second, l0);
          Record r;
          r.label = robot.name + "/" + ToString(scheme) + "/s" + std::to_string(si) + "/" +
                    (step == 0 ? "cold" : "warm" + std::to_string(step));
          r.status = static_cast<int>(s.status);
          r.iterations = s.iterations;
          r.kkt = static_cast<int>(s.kkt);
          r.u0 = s.u0;
          r.k = s.k_mpc;
          out.push_back(r);
          // Next measured state: the predicted state at the second node, slightly perturbed.
          State next = s.fallback ? State(0.9 * x) : State(s.x_pred.col(1));
          next(1) += 0.01 * (step + 1);
          x = next;
        }
      }
    }
  }
  return out;
}

void Write(const std::string& path, const std::vector<Record>& records) {
  std::ofstream f(path);
  f << "# Regression fixture recorded from commit 3c30606 (main) BEFORE the port of the Ipopt\n"
       "# adapter into optim/; produced by tests/mpc/test_mpc_regression.cpp in record mode.\n"
       "# Not an independent golden value: it pins that commit's behaviour.\n"
       "# label status iterations kkt u0[2] K_mpc[2x6 row-major]\n";
  char buf[64];
  for (const Record& r : records) {
    f << r.label << ' ' << r.status << ' ' << r.iterations << ' ' << r.kkt;
    for (int i = 0; i < 2; ++i) {
      std::snprintf(buf, sizeof buf, " %.17g", r.u0(i));
      f << buf;
    }
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 6; ++j) {
        std::snprintf(buf, sizeof buf, " %.17g", r.k(i, j));
        f << buf;
      }
    }
    f << '\n';
  }
}

std::vector<Record> Read(const std::string& path) {
  std::ifstream f(path);
  std::vector<Record> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    Record r;
    in >> r.label >> r.status >> r.iterations >> r.kkt >> r.u0(0) >> r.u0(1);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 6; ++j) in >> r.k(i, j);
    if (in.fail()) ADD_FAILURE() << "bad fixture line: " << line;
    out.push_back(r);
  }
  return out;
}

// Tolerance: 1e-12 * max(1, |value|) on u0 (N*m) and K_mpc (N*m per state unit); status,
// iterations and KKT status exactly.
TEST(MpcRegression, SolvesMatchTheFixtureRecordedBeforeTheOptimPort) {
  const std::vector<Record> now = RunSolves();
  if (const char* path = std::getenv("WHEELLEG_RECORD_MPC_FIXTURE")) {
    Write(path, now);
    GTEST_SKIP() << "recorded " << now.size() << " solves into " << path;
  }
  const std::vector<Record> then = Read(kFixture);
  ASSERT_EQ(then.size(), now.size()) << kFixture;
  double max_u0 = 0.0, max_k = 0.0;
  int solved = 0, verified = 0;
  for (std::size_t i = 0; i < now.size(); ++i) {
    const Record &a = now[i], &b = then[i];
    ASSERT_EQ(a.label, b.label);
    EXPECT_EQ(a.status, b.status) << a.label;
    EXPECT_EQ(a.iterations, b.iterations) << a.label;
    EXPECT_EQ(a.kkt, b.kkt) << a.label;
    for (int j = 0; j < 2; ++j) {
      const double d = std::abs(a.u0(j) - b.u0(j));
      max_u0 = std::max(max_u0, d);
      EXPECT_LE(d, 1e-12 * std::max(1.0, std::abs(b.u0(j)))) << a.label << " u0 " << j;
    }
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 6; ++c) {
        const double d = std::abs(a.k(r, c) - b.k(r, c));
        max_k = std::max(max_k, d);
        EXPECT_LE(d, 1e-12 * std::max(1.0, std::abs(b.k(r, c)))) << a.label << " K " << r << c;
      }
    }
    solved += MpcSucceeded(static_cast<MpcStatus>(b.status)) ? 1 : 0;
    verified += b.kkt == static_cast<int>(KktStatus::kVerified) ? 1 : 0;
  }
  // The fixture must exercise the solver, not only fallbacks.
  EXPECT_GE(solved, static_cast<int>(now.size()) - 4);
  EXPECT_GE(verified, static_cast<int>(now.size()) / 2);
  RecordProperty("max_u0_difference", std::to_string(max_u0));
  RecordProperty("max_k_difference", std::to_string(max_k));
  std::printf("%zu solves (%d solved, %d verified): max |du0| = %.3g, max |dK| = %.3g\n",
              now.size(), solved, verified, max_u0, max_k);
}

}  // namespace
}  // namespace wheelleg::mpc

namespace wheelleg::mpc {
namespace {

// The linear-solver choice reaches the MPC through optim/: with suitesparse the controller's
// outputs are those of mumps (the default) on the same state (tests/linsolve compares whole
// trajectories and multipliers), with the same K_mpc method (the active-set refinement: with
// suitesparse the default is the barrier sensitivity, compared in test_mpc_barrier_sensitivity).
TEST(MpcLinearSolver, SuiteSparseGivesTheMumpsOutputs) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  const double l0 = 0.5 * (robot.dynamics.leg_length_min_m + robot.dynamics.leg_length_max_m);
  MpcOptions o;
  o.deadline_s = std::numeric_limits<double>::infinity();
  MpcController mumps(model, robot.limits, robot.lqr, o);
  o.linear_solver = optim::LinearSolver::kSuiteSparse;
  o.sensitivity = SensitivityMethod::kActiveSet;
  MpcController ldl(model, robot.limits, robot.lqr, o);
  const State x = (State() << 0.1, 0.0, 0.0, 0.0, 0.05, 0.0).finished();
  const MpcSolution a = mumps.Solve(x, {}, l0);
  const MpcSolution& b = ldl.Solve(x, {}, l0);
  ASSERT_TRUE(MpcSucceeded(a.status));
  ASSERT_TRUE(MpcSucceeded(b.status)) << ToString(b.status);
  EXPECT_LE((b.u0_mpc - a.u0_mpc).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LE((b.k_mpc - a.k_mpc).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LE(b.iterations, a.iterations);
}

}  // namespace
}  // namespace wheelleg::mpc
