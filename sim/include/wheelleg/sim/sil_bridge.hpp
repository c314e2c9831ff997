#pragma once
/// @file sil_bridge.hpp
/// The software-in-the-loop bridge (issue 10): the MuJoCo plant behind the same interfaces as the
/// robot. The controller talks CAN through drivers::MotorBus (the real host-side driver) over a
/// drivers::VirtualCanPort per configured bus, and reads a drivers::Imu (SimImu); the motors are
/// the drivers' emulators (DM MIT, DJI C620, LK) on an in-process drivers::VirtualCanNetwork, and
/// the bridge moves their shafts with the plant and applies their output torques to it.
///
///     SilBridge bridge(&plant, can_config, MotorJointMapOf(robot), options);
///     drivers::MotorBus bus(name, can_config.MotorsOnBus(name), &bridge.port(name));  // per bus
///     for (;;) {
///       bridge.BeginStep();                       // bus events, plant Step1, shafts, IMU, torques
///       if (bridge.IsCycleStep()) { imu.Poll(..); read bus.state(i); bus.SetTorque(..);
///                                   bus.Cycle(bridge.CycleDeadlineNs()); }
///       bridge.EndStep();                         // plant Step2
///     }
///
/// Conventions (one owner each). Joint sense is the plant's (mujoco_plant.hpp): five-bar phi1
/// (rear hip A), phi4 (front hip E) seen from the robot's LEFT on both legs, wheel > 0 rolling
/// forward. Motor sense -> joint sense is owned by the drivers' MotorConfig (can_config.hpp):
/// joint = direction * motor + zero_offset_rad (torque and velocity: direction * motor), applied
/// by drivers' joint_units.hpp; the bridge calls its inverse (drivers::JointToOutput) to give the
/// emulator the OUTPUT-shaft motion (the C620 emulator multiplies by its gear ratio itself) and
/// drivers::OutputToJoint for the torque the emulator applies. Which motor drives which joint is a
/// MotorJointMap (motor names per side and joint) read from the robot file's `legs:`
/// (MotorJointMapOf).
///
/// Timing model (bus time = the bridge's clock, now_ns() = steps * plant dt, from 0). Everything
/// on the bus is rounded to the nearest plant step: an event in [t_k - dt/2, t_k + dt/2) acts as
/// if at t_k.
/// - BeginStep() of plant step k (time t_k): (1) the CAN network runs every event before t_k
///   (emulators see the shaft state of step k-1), (2) plant Step1, (3) every emulator's shaft is
///   set to the plant's state at t_k and the IMU gets the t_k truth, (4) each emulator's output
///   torque (DM: its own MIT law kp (p_des - p) + kd (v_des - v) + t_ff on the t_k shaft state;
///   C620: current * torque constant; LK: iq * scale) becomes the plant's joint torque for the
///   step [t_k, t_k+1], clamped at the actuator limits.
/// - The controller's Cycle() (if any) runs; EndStep() runs the network to t_k + dt/2 and, for
///   each motor whose command frame arrived in [t_k, t_k + dt/2) (the emulator's
///   command_arrival_ns(): an LK reply on the same identifier does not count), takes the
///   emulator's new output for this same step; then plant Step2. A command
///   arriving later in the step acts from step k+1 on. Torques are held between commands
///   (zero-order hold): at can.loop_rate_hz = 500 and the 1 ms plant step they change every
///   2nd step only; with <= 4 frames per bus at 1 Mbit/s the commands arrive within 0.45 ms, so
///   a cycle's torques act from the step in which it was sent (real motors: after 0.1-0.3 ms).
/// - Feedback: a DM/LK reply carries the shaft state set at the last BeginStep before the
///   command's arrival, i.e. the state at t_k; a C620 streams at its own 1 kHz clock (instants
///   t_k), also with the t_k state. After a Cycle() started in step k with deadline
///   CycleDeadlineNs() = t_k + dt, MotorBus::state() holds the plant state of step k, received
///   at last_feedback_ns in (t_k, t_k + dt]; a controller computing in the next cycle step uses
///   a 2 ms old state, as on the robot. A deadline beyond t_k + dt lets events after t_k + dt see
///   the step-k state (the plant has not stepped yet): stay at or below it.
///
/// Real time: BeginStep, EndStep, the fault hooks and the accessors allocate nothing and never
/// throw (tests: StepFunctionsAllocateNothing). Construction may allocate and throws
/// common::ConfigError on a bad map or rate. Not thread-safe: one thread runs plant, buses and
/// controller.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/motor_emulator.hpp"
#include "wheelleg/drivers/virtual_bus.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"
#include "wheelleg/sim/sim_imu.hpp"

namespace wheelleg::sim {

/// The joints a motor can drive, per side.
enum class JointSlot { kRearHip = 0, kFrontHip = 1, kWheel = 2 };

/// Motor names (CanConfig motor names) of one side's joints.
struct SideMotorNames {
  std::string rear_hip;   ///< joint 1, phi1 at A
  std::string front_hip;  ///< joint 4, phi4 at E
  std::string wheel;
};
/// Indexed by side (kLeft, kRight of mjcf_model.hpp).
using MotorJointMap = std::array<SideMotorNames, 2>;

/// The robot file's mapping (`legs:`, robot_config.hpp: the one place that names which motor
/// drives which joint).
MotorJointMap MotorJointMapOf(const robot::RobotConfig& robot);

struct SilBridgeOptions {
  drivers::EmulatorOptions emulator;  ///< DM/LK reply latency, temperature
  SimImuOptions imu;
  std::uint64_t bus_seed = 1;  ///< fault generator seed of every virtual bus
};

class SilBridge {
 public:
  /// Builds one virtual bus per can.buses entry (its bitrate), one emulator per motor, and a host
  /// port per bus filtered on its motors' feedback IDs. Throws common::ConfigError naming the
  /// motor if the map names a motor that is not in `can` or twice, or leaves a configured motor
  /// unmapped; if can.loop_rate_hz is not an integer divisor of the plant rate. `plant` must
  /// outlive the bridge.
  SilBridge(MujocoPlant* plant, drivers::CanConfig can, const MotorJointMap& map,
            const SilBridgeOptions& options = {});
  ~SilBridge();
  SilBridge(const SilBridge&) = delete;
  SilBridge& operator=(const SilBridge&) = delete;

  /// First half of a plant step (see the timing model). Returns the plant's status.
  SimStatus BeginStep() noexcept;
  /// Second half: commands that arrived in the first half of the step, plant Step2; the clock
  /// moves one step on.
  SimStatus EndStep() noexcept;

  /// True in the steps that start a CAN cycle (every steps_per_cycle(), from step 0).
  [[nodiscard]] bool IsCycleStep() const noexcept { return step_ % steps_per_cycle_ == 0; }
  /// Latest MotorBus::Cycle deadline that keeps the timing model: now + one plant step.
  [[nodiscard]] std::int64_t CycleDeadlineNs() const noexcept { return now_ns() + step_ns_; }
  /// Bridge clock = bus time [ns] of the current step.
  [[nodiscard]] std::int64_t now_ns() const noexcept {
    return static_cast<std::int64_t>(step_) * step_ns_;
  }
  [[nodiscard]] std::uint64_t step() const noexcept { return step_; }
  [[nodiscard]] int steps_per_cycle() const noexcept { return static_cast<int>(steps_per_cycle_); }
  [[nodiscard]] std::int64_t step_ns() const noexcept { return step_ns_; }

  /// The host port of a bus (the controller's CanTransport); throws std::out_of_range if unknown.
  drivers::VirtualCanPort& port(std::string_view bus_name);
  [[nodiscard]] drivers::VirtualCanNetwork& network() noexcept { return network_; }
  [[nodiscard]] const drivers::CanConfig& can_config() const noexcept { return can_; }
  /// The IMU the controller reads.
  [[nodiscard]] drivers::Imu& imu() noexcept { return imu_; }
  [[nodiscard]] SimImu& sim_imu() noexcept { return imu_; }
  /// Plant sensors read in the last BeginStep (joint sense, truth of the IMU).
  [[nodiscard]] const SensorReadings& sensors() const noexcept { return sensors_; }
  /// Emulator outputs in joint sense before the plant's clamp, and what the plant got.
  [[nodiscard]] const JointTorques& emulator_torques() const noexcept { return emulator_torques_; }
  [[nodiscard]] const JointTorques& applied_torques() const noexcept { return applied_torques_; }
  /// The emulator of a motor (nullptr if unknown).
  [[nodiscard]] drivers::MotorEmulator* emulator(std::string_view motor_name) noexcept;

  // ---- fault injection (soak suite); real-time safe ----
  /// The motor stops answering/streaming (cut wire); false if the motor is unknown.
  bool SilenceMotor(std::string_view motor_name, bool silent) noexcept;
  /// DM only: forces the status nibble (a fault disables its output, MotorBus sees it in the next
  /// reply). False if the motor is unknown or not DM (C620/LK emulators have no status).
  bool InjectMotorStatus(std::string_view motor_name, drivers::DmStatus status) noexcept;
  /// The bus itself (drop/corrupt frames, bus-off, extra latency); nullptr if unknown.
  [[nodiscard]] drivers::VirtualBus* bus(std::string_view bus_name) noexcept;
  /// IMU faults: SimImu::SetFault(kNaN / kFreeze), SimImu::SetExtraDelaySteps, via sim_imu().

 private:
  struct Link {
    drivers::MotorEmulator* emulator = nullptr;
    int side = 0;
    JointSlot slot = JointSlot::kRearHip;
  };

  MujocoPlant* plant_;
  drivers::CanConfig can_;
  drivers::VirtualCanNetwork network_;
  std::vector<std::unique_ptr<drivers::MotorEmulator>> emulators_;
  std::vector<Link> links_;
  std::vector<drivers::VirtualCanPort*> ports_;  // parallel to can_.buses
  SimImu imu_;
  SensorReadings sensors_;
  JointTorques emulator_torques_{};
  JointTorques applied_torques_{};
  std::uint64_t step_ = 0;
  std::uint64_t steps_per_cycle_ = 1;
  std::int64_t step_ns_ = 1'000'000;
};

}  // namespace wheelleg::sim
