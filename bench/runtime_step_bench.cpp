// The runtime's loop step (runtime::Runtime::Step: IMU poll, motor feedback decode of the
// previous cycle, estimation, mode machine, balance law, anti-split/yaw/roll, leg PD, VMC,
// clamping, SetTorque, the bus Cycle with its codecs, the cycle record) on the MuJoCo SIL, the
// robot balancing. Only Step is timed (manual time); the plant, the emulators and the virtual
// bus run outside it. Counters: median and p99 of Step [us] over the run. Target: < 20 us.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/runtime.hpp"
#include "wheelleg/sim/sil_bridge.hpp"

namespace {

using namespace wheelleg;

class Live final : public runtime::OperatorSource {
 public:
  bool Poll(double now_s, runtime::OperatorCommand* c) noexcept override {
    command.stamp_s = now_s;
    *c = command;
    command.request = runtime::ModeRequest::kNone;
    return true;
  }
  runtime::OperatorCommand command;
};

void BM_RuntimeStep(benchmark::State& state, const char* preset) {
  const robot::RobotConfig robot =
      robot::LoadRobotConfig(std::string(WHEELLEG_SOURCE_DIR) + "/" + preset);
  sim::MujocoPlant plant = sim::MujocoPlant::Generated(robot);
  sim::SilBridge bridge(&plant, robot.can, sim::MotorJointMapOf(robot));
  std::vector<std::unique_ptr<drivers::MotorBus>> buses;
  for (const auto& b : robot.can.buses) {
    buses.push_back(std::make_unique<drivers::MotorBus>(b.name, robot.can.MotorsOnBus(b.name),
                                                        &bridge.port(b.name)));
  }
  if (plant.Reset(sim::InitialPose{robot.control.stand_leg_length_m, 0.0, 0.0}) !=
      sim::SimStatus::kOk) {
    state.SkipWithError("plant reset");
    return;
  }
  auto plain_step = [&](int n) {
    for (int i = 0; i < n; ++i) {
      (void)bridge.BeginStep();
      if (bridge.IsCycleStep()) {
        for (auto& b : buses) (void)b->Cycle(bridge.CycleDeadlineNs());
      }
      (void)bridge.EndStep();
    }
  };
  for (auto& b : buses) b->ConfigureAll();
  plain_step(40);
  for (auto& b : buses) (void)b->ActivateAll();
  plain_step(10);
  Live op;
  op.command.deadman = true;
  op.command.request = runtime::ModeRequest::kStandUp;
  runtime::RuntimeIo io;
  for (auto& b : buses) io.buses.push_back(b.get());
  io.imu = &bridge.imu();
  io.operator_source = &op;
  runtime::Runtime rt(robot, io);
  std::vector<double> samples_us;
  samples_us.reserve(1 << 20);
  for (auto _ : state) {
    // Plant steps up to the next CAN cycle (not timed), then one Step (timed).
    double elapsed = 0.0;
    for (;;) {
      if (bridge.BeginStep() != sim::SimStatus::kOk) {
        state.SkipWithError("plant failed");
        return;
      }
      if (bridge.IsCycleStep()) {
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(rt.Step(bridge.now_ns(), bridge.CycleDeadlineNs()));
        const auto t1 = std::chrono::steady_clock::now();
        elapsed = std::chrono::duration<double>(t1 - t0).count();
        (void)bridge.EndStep();
        break;
      }
      (void)bridge.EndStep();
    }
    state.SetIterationTime(elapsed);
    if (samples_us.size() < samples_us.capacity()) samples_us.push_back(1e6 * elapsed);
  }
  if (rt.modes().mode() != runtime::Mode::kBalance && state.iterations() > 1000) {
    state.SkipWithError("the robot did not balance");
  }
  if (!samples_us.empty()) {
    std::sort(samples_us.begin(), samples_us.end());
    state.counters["median_us"] = samples_us[samples_us.size() / 2];
    state.counters["p99_us"] = samples_us[samples_us.size() * 99 / 100];
    state.counters["max_us"] = samples_us.back();
  }
}

BENCHMARK_CAPTURE(BM_RuntimeStep, dm_balance, "config/dm_balance.yaml")
    ->UseManualTime()
    ->Iterations(5000);
BENCHMARK_CAPTURE(BM_RuntimeStep, rm_infantry, "config/rm_infantry.yaml")
    ->UseManualTime()
    ->Iterations(5000);

}  // namespace
