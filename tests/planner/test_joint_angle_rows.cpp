// The joint-angle rows (rows 4-5 of planner/joint_constraints.hpp) in a solved plan: no task of
// config/tasks reaches the presets' joint limits (test_jump_tasks.cpp prints 0 nodes outside the
// five-bar's kOk poses), so the range is narrowed here until it binds: the plan for the preset's
// limits violates the narrowed range, the plan for the narrowed range respects it at every node
// (checked by kinematics::FiveBar's own IK, not by the rows), with the row active at some node,
// and is still a solved jump (defect, apex).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/kinematics/leg_state.hpp"
#include "wheelleg/planner/jump_planner.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::planner {
namespace {

using I = PlanarIndex;

/// phi1 of every node by kinematics::FiveBar::Inverse (the runtime's IK, not the planner's rows)
/// on a leg with wide limits (so the status is never joint_limit); NaN if unreachable.
std::vector<double> Phi1OfNodes(const kinematics::FiveBarParams& leg_params, const JumpPlan& plan) {
  kinematics::FiveBarParams wide = leg_params;
  wide.limits = {0.0, 6.0, -3.0, 3.0};
  const kinematics::FiveBar leg(wide);
  std::vector<double> out;
  for (int j = 0; j < plan.states.cols(); ++j) {
    kinematics::JointVector q;
    const auto st = leg.Inverse(
        plan.states(I::kLegLength, j),
        kinematics::Phi0FromTheta(plan.states(I::kTheta, j), plan.states(I::kPhi, j)), &q);
    out.push_back(kinematics::HasResult(st) ? q[0] : std::nan(""));
  }
  return out;
}

TEST(JointAngleRows, ANarrowedPhi1RangeBindsAndHoldsInTheVerticalJump) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/dm_balance.yaml");
  const JumpTask task = JumpTask::FromFile("config/tasks/vertical_jump_dm_balance.yaml");
  const kinematics::FiveBarParams& preset = robot.five_bar.params;

  JumpPlanner wide_planner(robot.dynamics, robot.limits, task, &preset);
  const JumpPlan wide = wide_planner.Solve();
  ASSERT_TRUE(wide.accepted);
  const std::vector<double> phi1_wide = Phi1OfNodes(preset, wide);
  const double wide_max = *std::max_element(phi1_wide.begin(), phi1_wide.end());
  const double wide_min = *std::min_element(phi1_wide.begin(), phi1_wide.end());
  EXPECT_LE(wide_max, preset.limits.phi1_max_rad + 1e-6);  // the preset's rows hold
  EXPECT_GE(wide_min, preset.limits.phi1_min_rad - 1e-6);

  // The plan starts and ends crouched (its largest phi1, 3.14 rad, is the task's start pose);
  // its smallest phi1 is the extended leg at lift-off (L0 = 0.18 m, the longest). Narrowed: phi1
  // may not come within 0.15 rad of that extension (the leg stops about 1 cm shorter), the other
  // limits unchanged.
  kinematics::FiveBarParams narrow = preset;
  narrow.limits.phi1_min_rad = wide_min + 0.15;
  ASSERT_LT(wide_min, narrow.limits.phi1_min_rad - 0.1);  // the wide plan violates it

  JumpPlanner narrow_planner(robot.dynamics, robot.limits, task, &narrow);
  const JumpPlan plan = narrow_planner.Solve();
  ASSERT_TRUE(plan.accepted) << optim::ToString(plan.status);
  EXPECT_LE(plan.max_defect, 1e-6);
  const std::vector<double> phi1 = Phi1OfNodes(narrow, plan);
  double min_phi1 = 1e9;
  for (double a : phi1) {
    ASSERT_TRUE(std::isfinite(a));
    min_phi1 = std::min(min_phi1, a);
  }
  std::printf(
      "vertical jump dm_balance: phi1 over the plan [%.4f, %.4f] rad with the preset's limits; "
      "phi1_min narrowed to %.4f: plan min %.4f rad, %d iterations, %.2f s, apex rise %.4f m\n",
      wide_min, wide_max, narrow.limits.phi1_min_rad, min_phi1, plan.iterations, plan.solve_time_s,
      plan.apex_rise_m);
  EXPECT_GE(min_phi1, narrow.limits.phi1_min_rad - 1e-6);
  EXPECT_LE(min_phi1, narrow.limits.phi1_min_rad + 1e-4);  // active: the row binds
  EXPECT_NEAR(plan.apex_rise_m, task.apex_rise_m, 0.01);
}

}  // namespace
}  // namespace wheelleg::planner
