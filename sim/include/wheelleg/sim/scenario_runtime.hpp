#pragma once
/// @file scenario_runtime.hpp
/// The onboard runtime (runtime::Runtime, issue 9) as the controller of a scenario run, and the
/// MPC served in simulated time (scenario_runner.hpp).

#include <limits>
#include <optional>

#include "wheelleg/robot/control_config.hpp"
#include "wheelleg/runtime/runtime.hpp"
#include "wheelleg/sim/scenario_runner.hpp"

namespace wheelleg::sim {

/// runtime::Runtime behind SilController. Report() adds the runtime's counters: fallbacks = MPC
/// plans it took that were not usable, stale-plan cycles, MPC cycles, clamped cycles and the
/// largest input jump at a law switch.
class RuntimeController final : public SilController {
 public:
  RuntimeController(const robot::RobotConfig& robot, const SilIo& io);
  const runtime::CycleRecord& Step(std::int64_t now_ns,
                                   std::int64_t cycle_deadline_ns) noexcept override {
    return runtime_.Step(now_ns, cycle_deadline_ns);
  }
  runtime::Mailbox<runtime::MpcRequest>* mpc_requests() noexcept override {
    return &runtime_.mpc_requests();
  }
  runtime::Mailbox<runtime::MpcPlan>* mpc_plans() noexcept override {
    return &runtime_.mpc_plans();
  }
  void Report(ScenarioResult* result) const override;
  /// `planner:`: the task file (with the scenario's overrides) planned by planner::JumpPlanner,
  /// or the plan read from the scenario's plan file, loaded with Runtime::LoadJumpPlan. Throws
  /// common::ConfigError naming the task / plan file when it cannot be read, its plan is not
  /// accepted or not loadable, or its start or end speed is above control.speed.max_mps (the
  /// runtime could not approach at the plan's speed).
  void Prepare(const Scenario& scenario) override;
  [[nodiscard]] PlannedJump Planned() const override { return planned_; }
  [[nodiscard]] const runtime::Runtime& runtime() const { return runtime_; }

 private:
  runtime::Runtime runtime_;
  PlannedJump planned_;
};

/// The MPC of the runtime served in simulated time: one runtime::MpcWorker (built and warmed up
/// here, outside the timed loop) whose SolveOnce answers the loop's latest request every
/// `period_s`, the plan reaching the loop `latency_s` after the request's sampling instant. The
/// solver's wall-clock deadline is switched off (MpcOptions::deadline_s = inf) so that a run does
/// not depend on the machine's load: the latency is the modelled one, and the wall time of every
/// solve is measured and reported instead (ScenarioResult::mpc_solve_wall_*). Defaults: the
/// solve period of `wheelleg run` (20 ms) and the MPC's own wall deadline (8 ms) as latency.
MpcSchedule SimulatedMpc(const robot::RobotConfig& robot, double period_s = 0.02,
                         double latency_s = 0.008);

/// A factory of RuntimeControllers; `law` (if given) replaces the robot file's control.balance.
ControllerFactory RuntimeControllerFactory(std::optional<robot::BalanceLaw> law = std::nullopt);

}  // namespace wheelleg::sim
