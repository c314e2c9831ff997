// Planner solve times (issue 11: cold and warm per task and problem size; the anchor is towr's
// legged plans, under 100 ms warm and about 1 s cold). Vertical jump of rm_infantry from its task
// file at 10, 20 and 40 intervals per phase: cold = from the built-in initial guess, warm = from
// the solution of the neighbouring task (apex rise 0.15 m -> 0.16 m and back, alternating).
// Counters: iterations per solve, variables, constraints, accepted solves.
#include <benchmark/benchmark.h>

#include <string>

#include "wheelleg/planner/vertical_jump.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace {

using namespace wheelleg;

void BM_VerticalJump(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const bool warm = st.range(1) != 0;
  const robot::RobotConfig robot =
      robot::LoadRobotConfig(std::string(WHEELLEG_SOURCE_DIR) + "/config/rm_infantry.yaml");
  planner::VerticalJumpTask task = planner::VerticalJumpTask::FromFile(
      std::string(WHEELLEG_SOURCE_DIR) + "/config/tasks/vertical_jump_rm_infantry.yaml");
  task.intervals = {n, n, n};
  planner::VerticalJumpPlanner p(robot.dynamics, robot.limits, task);
  if (warm) (void)p.Solve();
  double iterations = 0.0, accepted = 0.0, count = 0.0;
  int k = 0;
  for ([[maybe_unused]] auto _ : st) {
    p.SetApexRise(warm && (k++ % 2 == 0) ? 0.16 : 0.15);
    const planner::JumpPlan plan = warm ? p.SolveWarm() : p.Solve();
    iterations += plan.iterations;
    accepted += plan.accepted ? 1.0 : 0.0;
    count += 1.0;
    st.counters["variables"] = plan.variables;
    st.counters["constraints"] = plan.constraints;
  }
  st.counters["iters"] = iterations / count;
  st.counters["accepted"] = accepted / count;
}
BENCHMARK(BM_VerticalJump)
    ->ArgNames({"N", "warm"})
    ->ArgsProduct({{10, 20, 40}, {0, 1}})
    ->Iterations(6)
    ->Unit(benchmark::kMillisecond);

}  // namespace
