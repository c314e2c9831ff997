// The runtime's loop step (runtime::Runtime::Step: IMU poll, motor feedback decode of the
// previous cycle, estimation, mode machine, balance law, anti-split/yaw/roll, leg PD, VMC,
// clamping, SetTorque, the bus Cycle with its codecs, the cycle record) on the MuJoCo SIL, the
// robot balancing. Only Step is timed (manual time); the plant, the emulators and the virtual
// bus run outside it. Counters: median and p99 of Step [us] over the run. Target: < 20 us.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/runtime.hpp"
#include "wheelleg/sim/sil_rig.hpp"

namespace {

using namespace wheelleg;

void BM_RuntimeStep(benchmark::State& state, const char* preset) {
  const robot::RobotConfig robot =
      robot::LoadRobotConfig(std::string(WHEELLEG_SOURCE_DIR) + "/" + preset);
  std::unique_ptr<sim::SilLoopRig> rig;
  try {
    rig = std::make_unique<sim::SilLoopRig>(robot);  // the rig of `wheelleg bench` too
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  std::vector<double> samples_us;
  samples_us.reserve(1 << 20);
  for ([[maybe_unused]] auto _ : state) {
    double elapsed = 0.0;
    try {
      elapsed = rig->Cycle();  // plant steps up to the next CAN cycle (untimed), one Step (timed)
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      return;
    }
    state.SetIterationTime(elapsed);
    if (samples_us.size() < samples_us.capacity()) samples_us.push_back(1e6 * elapsed);
  }
  if (rig->runtime().modes().mode() != runtime::Mode::kBalance && state.iterations() > 1000) {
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
