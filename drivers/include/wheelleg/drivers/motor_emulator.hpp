#pragma once
/// @file motor_emulator.hpp
/// Motor emulators on the virtual bus, speaking the real protocols so the unchanged driver
/// (and later the controller, through the simulator) can run against them:
///
/// - DmMotorEmulator: replies to every command after `reply_latency_ns` like a Damiao drive
///   (MIT law T = kp (p_des - p) + kd (v_des - v) + t_ff clamped to TMAX, enable/disable/zero/
///   clear-error, registers on 0x7FF incl. PMAX/VMAX/TMAX and the TIMEOUT watchdog, which
///   moves it to status 0xD when commands stop); the feedback position is the multi-turn shaft
///   angle wrapped into [-PMAX, PMAX), as the firmware reports it (MotorBus counts the wraps).
/// - C620Emulator: streams feedback at feedback_rate_hz (1 kHz), takes its current from the
///   group frame, saturates at +-16384 raw (20 A).
/// - LkMotorEmulator: replies to 0xA1 / 0x9C / run / off / clear error on 0x140 + id.
///
/// The simulator closes the loop: SetShaftState() with the joint's motion in the motor's own
/// frame (before the configured direction), applied_torque_nm() for the torque the motor
/// produces at its output. Faults: InjectStatus() (DM status nibble), SetSilent().

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/drivers/virtual_bus.hpp"

namespace wheelleg::drivers {

struct EmulatorOptions {
  std::int64_t reply_latency_ns = 50'000;  ///< processing time before a DM/LK reply
  double temperature_c = 35.0;
  /// DM only: register values the emulated motor holds (default: the configured limits).
  /// Set different values to emulate a motor flashed with other PMAX/VMAX/TMAX.
  bool override_limits = false;
  DmLimits register_limits;
};

class MotorEmulator : public VirtualBusNode {
 public:
  MotorEmulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options);
  ~MotorEmulator() override;
  MotorEmulator(const MotorEmulator&) = delete;
  MotorEmulator& operator=(const MotorEmulator&) = delete;

  /// Output-shaft motion in the motor's frame (rad, rad/s).
  void SetShaftState(double position_rad, double velocity_radps) noexcept {
    position_rad_ = position_rad;
    velocity_radps_ = velocity_radps;
  }
  /// Torque the motor currently produces at its output (N*m, motor frame).
  [[nodiscard]] virtual double applied_torque_nm() const noexcept = 0;
  /// Stop answering / streaming (a cut wire, an unpowered motor).
  void SetSilent(bool silent) noexcept { silent_ = silent; }
  [[nodiscard]] const MotorConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::uint64_t frames_received() const noexcept { return frames_received_; }
  /// Bus time [ns] at which the last frame on this motor's command identifier (DJI: its group
  /// frame) reached it from another node; INT64_MIN before the first. The motor's own replies
  /// never count (a node does not receive its own frames), also where they share the command
  /// identifier (LK 0x140 + ID). The SIL bridge times the command's effect from it.
  [[nodiscard]] std::int64_t command_arrival_ns() const noexcept { return command_arrival_ns_; }

  [[nodiscard]] std::int64_t NextWakeNs() const noexcept override;
  void OnWake(std::int64_t now_ns) noexcept override;

 protected:
  /// Queues a reply `options_.reply_latency_ns` from now.
  void Reply(const CanFrame& frame, std::int64_t now_ns) noexcept;
  virtual void OnTimer(std::int64_t /*now_ns*/) noexcept {}
  [[nodiscard]] virtual std::int64_t NextTimerNs() const noexcept { return INT64_MAX; }

  VirtualBus* bus_;
  MotorConfig config_;
  EmulatorOptions options_;
  double position_rad_ = 0.0;
  double velocity_radps_ = 0.0;
  bool silent_ = false;
  std::uint64_t frames_received_ = 0;
  std::int64_t command_arrival_ns_ = INT64_MIN;

 private:
  struct Queued {
    CanFrame frame;
    std::int64_t at_ns = 0;
  };
  std::array<Queued, 16> queue_{};
  std::size_t queue_count_ = 0;
};

class DmMotorEmulator final : public MotorEmulator {
 public:
  DmMotorEmulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options = {});
  void OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept override;
  [[nodiscard]] double applied_torque_nm() const noexcept override;
  /// Forces the status nibble (e.g. kOverCurrent); a fault disables the output.
  void InjectStatus(DmStatus status) noexcept;
  [[nodiscard]] DmStatus status() const noexcept { return status_; }
  [[nodiscard]] std::uint32_t timeout_raw() const noexcept { return timeout_raw_; }
  [[nodiscard]] const DmMitCommand& last_command() const noexcept { return last_command_; }

 private:
  void OnTimer(std::int64_t now_ns) noexcept override;
  [[nodiscard]] std::int64_t NextTimerNs() const noexcept override;
  void SendState(std::int64_t now_ns) noexcept;
  void HandleRegister(const CanFrame& frame, std::int64_t now_ns) noexcept;

  DmStatus status_ = DmStatus::kDisabled;
  DmLimits registers_;
  std::uint32_t timeout_raw_ = 0;
  std::uint32_t control_mode_ = 1;
  DmMitCommand last_command_;
  double zero_rad_ = 0.0;
  std::int64_t last_command_ns_ = 0;
};

class C620Emulator final : public MotorEmulator {
 public:
  C620Emulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options = {});
  void OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept override;
  [[nodiscard]] double applied_torque_nm() const noexcept override;
  [[nodiscard]] std::int16_t current_raw() const noexcept { return current_raw_; }

 private:
  void OnTimer(std::int64_t now_ns) noexcept override;
  [[nodiscard]] std::int64_t NextTimerNs() const noexcept override { return next_stream_ns_; }
  std::int16_t current_raw_ = 0;
  std::int64_t next_stream_ns_ = 0;
  std::int64_t period_ns_;
};

class LkMotorEmulator final : public MotorEmulator {
 public:
  LkMotorEmulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options = {});
  void OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept override;
  [[nodiscard]] double applied_torque_nm() const noexcept override;
  [[nodiscard]] bool running() const noexcept { return running_; }

 private:
  bool running_ = false;
  std::int16_t iq_raw_ = 0;
};

/// One emulator per configured motor, attached to the network's bus of the same name
/// (buses are created in `network` if missing, with the configured bitrate).
std::vector<std::unique_ptr<MotorEmulator>> MakeEmulators(const CanConfig& config,
                                                          VirtualCanNetwork* network,
                                                          const EmulatorOptions& options = {});

}  // namespace wheelleg::drivers
