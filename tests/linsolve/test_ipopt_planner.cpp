// The SuiteSparse linear solver inside Ipopt on the jump planner (issue 12: same solutions as
// MUMPS on the planner problems, same or fewer iterations). The planner's KKT matrices have no
// 1x1 pivot order (primal variables without a Hessian diagonal), so after two failed LDL'
// attempts its factorizations go straight to the MUMPS fallback (mumps_direct), which uses
// Ipopt's pivot tolerance; the plan must equal the one of Ipopt's own MUMPS.
#include <gtest/gtest.h>

#include <string>

#include "wheelleg/linsolve/ipopt_linear_solver.hpp"
#include "wheelleg/planner/jump_planner.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg {
namespace {

TEST(PlannerLinearSolver, SuiteSparseGivesTheMumpsPlanOfTheVerticalJump) {
  const robot::RobotConfig robot =
      robot::LoadRobotConfig(std::string(WHEELLEG_SOURCE_DIR) + "/config/dm_balance.yaml");
  const planner::JumpTask task = planner::JumpTask::FromFile(
      std::string(WHEELLEG_SOURCE_DIR) + "/config/tasks/vertical_jump_dm_balance.yaml");
  planner::JumpTask untimed = task;
  untimed.time_limit_s = 3600.0;  // the result must not depend on the machine's load
  planner::JumpPlanner mumps(robot.dynamics, robot.limits, untimed, &robot.five_bar.params,
                             optim::LinearSolver::kMumps);
  planner::JumpPlanner ldl(robot.dynamics, robot.limits, untimed, &robot.five_bar.params,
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
  EXPECT_LE((a.states - b.states).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LE((a.inputs - b.inputs).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(a.apex_rise_m, b.apex_rise_m, 1e-6);
  // Most factorizations skipped the two LDL' attempts that cannot succeed on this pattern.
  const auto factorizations = after.factorizations - before.factorizations;
  const auto direct = after.mumps_direct - before.mumps_direct;
  EXPECT_GT(factorizations, 10u);
  EXPECT_GE(direct + 4, factorizations);
}

}  // namespace
}  // namespace wheelleg
