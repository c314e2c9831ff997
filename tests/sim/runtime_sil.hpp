#pragma once
/// @file runtime_sil.hpp
/// The onboard runtime (runtime/runtime.hpp) closed around the MuJoCo plant over emulated CAN:
/// MujocoPlant -> SilBridge (motor emulators on the virtual CAN bus, SimImu) -> one
/// drivers::MotorBus per bus -> runtime::Runtime -> CAN commands back. The runtime's Step runs in
/// each CAN-cycle step between BeginStep and EndStep (docs/sim.md: the controller between mj_step1
/// and mj_step2). A live operator source stands for the remote.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <string>

#include "alloc_counter.hpp"
#include "sil_rig.hpp"
#include "wheelleg/runtime/runtime.hpp"

namespace wheelleg::sim::testing {

/// An operator source whose command the test sets; every Poll stamps it with now (a live
/// remote) and delivers a request edge once.
class LiveOperator final : public runtime::OperatorSource {
 public:
  LiveOperator() { command.deadman = true; }
  bool Poll(double now_s, runtime::OperatorCommand* out) noexcept override {
    if (frozen) return false;
    command.stamp_s = now_s;
    ++command.sequence;
    *out = command;
    command.request = runtime::ModeRequest::kNone;
    command.estop = false;
    return true;
  }
  runtime::OperatorCommand command;
  bool frozen = false;  ///< true: no more commands (a lost link)
};

/// SIL options of the closed-loop tests: a realistic IMU (noise, bias, one plant step of delay).
inline SilBridgeOptions RealisticSil() {
  SilBridgeOptions o;
  o.imu.gyro_noise_std_radps = 0.005;
  o.imu.attitude_noise_std_rad = 0.001;
  o.imu.accel_noise_std_mps2 = 0.05;
  o.imu.gyro_bias_radps = {0.002, -0.002, 0.001};
  o.imu.delay_steps = 1;
  return o;
}

struct RuntimeSil {
  explicit RuntimeSil(const robot::RobotConfig& robot,
                      const SilBridgeOptions& options = RealisticSil())
      : rig(robot, robot.can, options) {}

  /// Plant pose, motors configured and enabled (as `wheelleg run`'s preflight leaves them), then
  /// the runtime on the rig's buses. Returns false (with a failure) if anything does not start.
  bool Start(const InitialPose& pose, runtime::LogWriter* log = nullptr) {
    if (rig.plant.Reset(pose) != SimStatus::kOk) {
      ADD_FAILURE() << "plant reset";
      return false;
    }
    if (!rig.BringUp()) return false;
    runtime::RuntimeIo io;
    for (auto& b : rig.buses) io.buses.push_back(b.get());
    io.imu = &rig.bridge.imu();
    io.operator_source = &op;
    io.log = log;
    rt = std::make_unique<runtime::Runtime>(rig.robot, io);
    return true;
  }

  /// One plant step (1 ms); the runtime steps in CAN-cycle steps. `before_cycle` runs before
  /// the runtime's Step (e.g. the synchronous MPC). False if the plant failed.
  bool Step() {
    if (rig.bridge.BeginStep() != SimStatus::kOk) return false;
    if (rig.bridge.IsCycleStep()) {
      if (before_cycle) before_cycle();
      {
        wheelleg::testing::AllocationScope scope;
        record = rt->Step(rig.bridge.now_ns(), rig.bridge.CycleDeadlineNs());
        step_allocations += scope.count();
      }
      ++cycles;
      if (after_cycle) after_cycle();
    }
    if (rig.bridge.EndStep() != SimStatus::kOk) return false;
    rig.plant.GetGroundTruth(&truth);
    if (each_step) each_step();
    return true;
  }
  /// Steps for `seconds` of simulated time; stops early (false) if the plant fails or
  /// `until()` becomes true (then returns true).
  bool Run(double seconds, const std::function<bool()>& until = {}) {
    const int n = static_cast<int>(std::lround(seconds / rig.plant.timestep_s()));
    for (int i = 0; i < n; ++i) {
      if (!Step()) return false;
      if (until && until()) return true;
    }
    return true;
  }
  [[nodiscard]] runtime::Mode mode() const { return rt->modes().mode(); }
  [[nodiscard]] double now_s() const { return static_cast<double>(rig.bridge.now_ns()) * 1e-9; }

  /// Stand up from the current pose: deadman held, stand-up requested; true once in balance.
  bool StandUp(double timeout_s = 6.0) {
    op.command.deadman = true;
    op.command.request = runtime::ModeRequest::kStandUp;
    return Run(timeout_s, [&] { return mode() == runtime::Mode::kBalance; }) &&
           mode() == runtime::Mode::kBalance;
  }

  SilRig rig;
  LiveOperator op;
  std::unique_ptr<runtime::Runtime> rt;
  runtime::CycleRecord record;
  GroundTruth truth;
  std::uint64_t cycles = 0;
  std::size_t step_allocations = 0;  ///< heap allocations inside Runtime::Step, all cycles
  std::function<void()> before_cycle, after_cycle, each_step;
};

}  // namespace wheelleg::sim::testing
