#pragma once
/// @file scenario_runtime.hpp
/// The onboard runtime (runtime::Runtime, issue 9) as the controller of a scenario run, and the
/// MPC served in simulated time (scenario_runner.hpp).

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
  [[nodiscard]] const runtime::Runtime& runtime() const { return runtime_; }

 private:
  runtime::Runtime runtime_;
};

/// A factory of RuntimeControllers; `law` (if given) replaces the robot file's control.balance.
ControllerFactory RuntimeControllerFactory(std::optional<robot::BalanceLaw> law = std::nullopt);

}  // namespace wheelleg::sim
