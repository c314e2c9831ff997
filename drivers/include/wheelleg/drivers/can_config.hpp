#pragma once
/// @file can_config.hpp
/// The `can:` section of a robot file: buses, loop rate and motors, validated at load time,
/// plus the bus-load budget (reference section 5.9). Configuration time only (throws
/// common::ConfigError naming file, key, value and allowed range).
///
///   can:
///     loop_rate_hz: 500
///     max_bus_load: 0.8                # optional, default 0.8 (worst-case bit stuffing)
///     command_timeout_s: 0.008         # optional, default 4 loop periods; >= 2 loop periods
///     buses:
///       left: {interface: can0, bitrate_bps: 1000000}
///     motors:
///       left_hip_front: {protocol: dm_mit, model: DM-J4310-2EC, bus: left, can_id: 0x01,
///                        master_id: 0x11, direction: 1, torque_limit_nm: 3.0,
///                        watchdog_s: 0.01, comm_timeout_s: 0.1,
///                        position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}
///       left_wheel: {protocol: dji_c620, model: M3508, bus: left, esc_id: 1, ...}
///       right_wheel: {protocol: lk_tech, model: MF9025, bus: right, motor_id: 1, ...}

#include <cstdint>
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace wheelleg::drivers {

enum class Protocol { kDmMit, kDjiC620, kLkTech };

[[nodiscard]] std::string_view ToString(Protocol protocol) noexcept;

/// One motor. All quantities at the output shaft after `direction` is applied:
/// joint_position_rad = direction * motor_position_rad + zero_offset_rad, and the same sign for
/// velocity and torque.
struct MotorConfig {
  std::string name;
  Protocol protocol = Protocol::kDmMit;
  std::string model;
  std::string bus;                ///< name of a BusConfig
  std::uint32_t command_id = 0;   ///< DM CAN_ID; DJI group frame 0x200/0x1FF; LK 0x140+id
  std::uint32_t feedback_id = 0;  ///< DM MST_ID; DJI 0x200+esc_id; LK 0x140+id
  int device_id = 0;              ///< DM CAN_ID, DJI ESC id 1..8, LK id 1..32
  double direction = 1.0;         ///< +1 or -1
  double zero_offset_rad = 0.0;
  double gear_ratio = 1.0;         ///< rotor turns per output turn (DJI M3508: 3591/187)
  double torque_limit_nm = 0.0;    ///< host-side clamp at the output shaft
  double watchdog_s = 0.0;         ///< feedback older than this is stale
  double command_timeout_s = 0.0;  ///< torque command older than this -> zero torque (can-level)
  DmLimits dm_limits;              ///< DM only: P/V/T maxima (registers 21/22/23)
  double comm_timeout_s = 0.0;     ///< DM only: motor TIMEOUT register (0 = off)
  double torque_constant_nm_per_a = 0.0;  ///< DJI/LK: output N*m per phase A
  double amps_per_lsb = 0.0;              ///< LK only: iq scale (MF 33/4096)
  std::int16_t iq_limit_raw = 0;  ///< LK only: protocol clamp (2000 for V2.3, 2048 for V2.35)
  double feedback_rate_hz = 0.0;  ///< DJI only: streaming rate (1000); DM/LK reply per command
};

struct BusConfig {
  std::string name;
  std::string interface;  ///< SocketCAN interface, e.g. can0
  double bitrate_bps = 1'000'000.0;
};

/// Per-bus traffic at the configured rate.
struct BusLoad {
  std::string bus;
  double frames_per_s = 0.0;
  double tx_frames_per_s = 0.0;
  double rx_frames_per_s = 0.0;
  double load_nominal = 0.0;     ///< fraction, 111-bit frames
  double load_worst_case = 0.0;  ///< fraction, 135-bit frames (worst-case stuffing)
};

class CanConfig {
 public:
  /// Parses and validates the `can` section; throws common::ConfigError. Also rejects a bus
  /// whose worst-case load exceeds max_bus_load.
  static CanConfig FromConfig(const common::ConfigSection& section);

  /// Builds without the load check (for `can budget`, which reports overload instead).
  static CanConfig FromConfigUnchecked(const common::ConfigSection& section);

  [[nodiscard]] std::vector<BusLoad> ComputeBusLoads() const;

  [[nodiscard]] const MotorConfig* FindMotor(std::string_view name) const;
  [[nodiscard]] const BusConfig* FindBus(std::string_view name) const;
  [[nodiscard]] const BusConfig* FindBusByInterface(std::string_view interface) const;
  /// Motors on one bus, in file order.
  [[nodiscard]] std::vector<MotorConfig> MotorsOnBus(std::string_view bus) const;

  double loop_rate_hz = 0.0;
  double max_bus_load = 0.8;
  double command_timeout_s = 0.0;  ///< copied into every MotorConfig
  std::vector<BusConfig> buses;
  std::vector<MotorConfig> motors;
};

/// Computes the load of one bus carrying `motors` at `loop_rate_hz`.
[[nodiscard]] BusLoad ComputeBusLoad(const BusConfig& bus, const std::vector<MotorConfig>& motors,
                                     double loop_rate_hz);

}  // namespace wheelleg::drivers
