// The SuiteSparse linear solver inside Ipopt on the jump planner (issue 12: same solutions as
// MUMPS on the planner problems, primal and dual, same or fewer iterations). The planner's KKT
// matrices have primal rows without a Hessian diagonal and without a bound (no 1x1 pivot order):
// the 2x2-block LDL' (docs/linsolve.md section 1) must do every factorization, none may go to
// the MUMPS fallback. Reference: the same plan solved with Ipopt's own MUMPS.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "wheelleg/linsolve/ipopt_linear_solver.hpp"
#include "wheelleg/planner/jump_planner.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg {
namespace {

double MaxAbsDifference(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0.0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    d = std::max(d, std::abs(a[i] - b[i]));
  }
  return d;
}

double MaxAbs(const std::vector<double>& a) {
  double m = 0.0;
  for (const double v : a) m = std::max(m, std::abs(v));
  return m;
}

struct PlannerCase {
  const char* robot;
  const char* task;
  double primal_tolerance = 1e-6;  ///< states, inputs, durations, apex
  bool compare_multipliers = true;
};

class PlannerLinearSolver : public ::testing::TestWithParam<PlannerCase> {};

TEST_P(PlannerLinearSolver, SuiteSparseGivesTheMumpsPlanWithoutMumps) {
  const std::string dir = std::string(WHEELLEG_SOURCE_DIR) + "/config/";
  const robot::RobotConfig robot = robot::LoadRobotConfig(dir + GetParam().robot);
  planner::JumpTask task = planner::JumpTask::FromFile(dir + "tasks/" + GetParam().task);
  task.time_limit_s = 3600.0;  // the result must not depend on the machine's load
  planner::JumpPlanner mumps(robot.dynamics, robot.limits, task, &robot.five_bar.params,
                             optim::LinearSolver::kMumps);
  planner::JumpPlanner ldl(robot.dynamics, robot.limits, task, &robot.five_bar.params,
                           optim::LinearSolver::kSuiteSparse);
  const planner::JumpPlan a = mumps.Solve();
  const linsolve::Ma27Statistics before = linsolve::GetMa27Statistics();
  const planner::JumpPlan b = ldl.Solve();
  const linsolve::Ma27Statistics after = linsolve::GetMa27Statistics();
  ASSERT_TRUE(a.accepted);
  ASSERT_TRUE(b.accepted);
  EXPECT_EQ(a.status, b.status);
  EXPECT_LE(b.iterations, a.iterations);
  ASSERT_EQ(a.states.cols(), b.states.cols());
  const double tol = GetParam().primal_tolerance;
  EXPECT_LE((a.states - b.states).cwiseAbs().maxCoeff(), tol);
  EXPECT_LE((a.inputs - b.inputs).cwiseAbs().maxCoeff(), tol);
  EXPECT_NEAR(a.apex_rise_m, b.apex_rise_m, tol);
  for (int p = 0; p < 3; ++p) EXPECT_NEAR(a.durations_s[p], b.durations_s[p], tol);
  if (GetParam().compare_multipliers) {
    // Relative to the multipliers' scale (they reach 1e2..1e4 on these tasks).
    const double scale = 1.0 + std::max({MaxAbs(mumps.constraint_multipliers()),
                                         MaxAbs(mumps.lower_bound_multipliers()),
                                         MaxAbs(mumps.upper_bound_multipliers())});
    RecordProperty("multiplier_scale", std::to_string(scale));
    EXPECT_LE(MaxAbsDifference(mumps.constraint_multipliers(), ldl.constraint_multipliers()),
              1e-6 * scale);
    EXPECT_LE(MaxAbsDifference(mumps.lower_bound_multipliers(), ldl.lower_bound_multipliers()),
              1e-6 * scale);
    EXPECT_LE(MaxAbsDifference(mumps.upper_bound_multipliers(), ldl.upper_bound_multipliers()),
              1e-6 * scale)
        << "scale " << scale;
  }
  // Every factorization by the LDL': the 2x2 blocks, or a zero row reported singular (Ipopt's
  // first KKT matrices, before it regularizes); none by MUMPS.
  const auto factorizations = after.factorizations - before.factorizations;
  const auto blocks = after.block_factor_successes - before.block_factor_successes;
  const auto zero_rows = after.zero_rows - before.zero_rows;
  std::printf(
      "[ stats    ] %s: %llu factorizations, %llu 2x2-block, %llu zero-row singular, "
      "%llu MUMPS, %llu analyses; iterations %d (MUMPS %d)\n",
      GetParam().task, static_cast<unsigned long long>(factorizations),
      static_cast<unsigned long long>(blocks), static_cast<unsigned long long>(zero_rows),
      static_cast<unsigned long long>(after.mumps_fallbacks - before.mumps_fallbacks),
      static_cast<unsigned long long>(after.block_analyses - before.block_analyses), b.iterations,
      a.iterations);
  EXPECT_GT(factorizations, 10u);
  EXPECT_EQ(blocks + zero_rows, factorizations);
  EXPECT_GT(blocks, zero_rows);
  EXPECT_EQ(after.mumps_fallbacks - before.mumps_fallbacks, 0u);
  EXPECT_EQ(after.quality_requests - before.quality_requests, 0u);
  EXPECT_EQ(after.failures - before.failures, 0u);
  // The pairing changes rarely: few re-analyses.
  EXPECT_LE(after.block_analyses - before.block_analyses, 10u);
}

INSTANTIATE_TEST_SUITE_P(
    Tasks, PlannerLinearSolver,
    ::testing::Values(PlannerCase{"dm_balance.yaml", "vertical_jump_dm_balance.yaml"},
                      PlannerCase{"rm_infantry.yaml", "step_up_rm_infantry.yaml"},
                      PlannerCase{"dm_balance.yaml", "step_up_dm_balance.yaml"},
                      PlannerCase{"rm_infantry.yaml", "ledge_rm_infantry.yaml"},
                      PlannerCase{"dm_balance.yaml", "ledge_dm_balance.yaml", 1e-3, false}),
    [](const ::testing::TestParamInfo<PlannerCase>& param_info) {
      std::string name = param_info.param.task;  // e.g. "ledge_dm_balance"
      name = name.substr(0, name.find('.'));
      return name;
    });

}  // namespace
}  // namespace wheelleg
