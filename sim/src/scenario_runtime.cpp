#include "wheelleg/sim/scenario_runtime.hpp"

#include <algorithm>

namespace wheelleg::sim {
namespace {

runtime::RuntimeIo ToRuntimeIo(const SilIo& io) {
  runtime::RuntimeIo r;
  r.buses = io.buses;
  r.imu = io.imu;
  r.operator_source = io.operator_source;
  r.log = io.log;
  return r;
}

}  // namespace

RuntimeController::RuntimeController(const robot::RobotConfig& robot, const SilIo& io)
    : runtime_(robot, ToRuntimeIo(io)) {}

void RuntimeController::Report(ScenarioResult* r) const {
  const runtime::RuntimeCounters& c = runtime_.counters();
  r->fallbacks = c.mpc_plans_unusable;
  r->mpc_stale_cycles = c.mpc_stale_cycles;
  r->mpc_cycles = c.mpc_cycles;
  r->clamped_cycles = c.clamped_commands;
  r->max_switch_jump_nm = runtime_.max_switch_jump().cwiseAbs().maxCoeff();
}

ControllerFactory RuntimeControllerFactory(std::optional<robot::BalanceLaw> law) {
  return [law](const robot::RobotConfig& robot, const SilIo& io) {
    robot::RobotConfig r = robot;
    if (law) r.control.balance = *law;
    return std::unique_ptr<SilController>(std::make_unique<RuntimeController>(r, io));
  };
}

}  // namespace wheelleg::sim
