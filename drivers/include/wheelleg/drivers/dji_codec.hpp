#pragma once
/// @file dji_codec.hpp
/// DJI C620 ESC (M3508 motor) protocol, pure bytes <-> raw integers and SI units.
/// Spec: shared/reference/motor-can-protocols.md sections 0.2 and 2 (C610 manual, taproot,
/// rm_control).
///
/// - Command: 0x200 carries ESC IDs 1-4, 0x1FF IDs 5-8; int16 big-endian per slot,
///   -16384..16384 <-> -20..20 A (round to nearest, saturating).
/// - Feedback on 0x200 + ESC ID at 1 kHz: rotor angle u16 BE 0..8191 (0..360 deg), rotor speed
///   int16 BE rpm, torque current int16 BE (command scale), temperature int8 degC
///   (signed: reference 2.2, taproot dji_motor.cpp reads D6 as int8; 0xFB = -5 degC).
/// - Rotor values are before the 3591/187 gearbox; output torque = 0.3 N*m/A * current.

#include <array>
#include <cstdint>

#include "wheelleg/drivers/can_transport.hpp"
#include "wheelleg/drivers/codec_status.hpp"

namespace wheelleg::drivers {

inline constexpr double kC620CurrentMaxA = 20.0;
inline constexpr std::int16_t kC620CurrentMaxRaw = 16384;
inline constexpr double kM3508GearRatio = 3591.0 / 187.0;  ///< rotor turns per output turn
inline constexpr double kM3508TorqueConstantNmPerA = 0.3;  ///< at the output shaft
inline constexpr int kDjiEncoderCounts = 8192;
inline constexpr std::uint32_t kDjiGroupLowId = 0x200;   ///< ESC IDs 1..4
inline constexpr std::uint32_t kDjiGroupHighId = 0x1FF;  ///< ESC IDs 5..8

/// Command frame ID for ESC id 1..8 (0 if out of range), and its slot 0..3.
[[nodiscard]] std::uint32_t DjiCommandId(int esc_id) noexcept;
[[nodiscard]] int DjiCommandSlot(int esc_id) noexcept;
/// Feedback ID 0x200 + esc_id.
[[nodiscard]] std::uint32_t DjiFeedbackId(int esc_id) noexcept;

/// Amps -> raw command, round to nearest, saturated to +-16384; NaN -> 0 (kNonFinite).
[[nodiscard]] EncodeStatus C620CurrentToRaw(double current_a, std::int16_t* raw) noexcept;
[[nodiscard]] double C620RawToCurrentA(std::int16_t raw) noexcept;

/// One group frame (0x200 or 0x1FF) from four raw currents, slot 0 in D0..D1.
[[nodiscard]] EncodeStatus EncodeC620Group(std::uint32_t group_id,
                                           const std::array<std::int16_t, 4>& current_raw,
                                           CanFrame* frame) noexcept;
/// Reads the raw current of `slot` (0..3) back out of a group frame (for emulators/decoders).
[[nodiscard]] std::int16_t C620GroupSlot(const CanFrame& frame, int slot) noexcept;

struct C620Feedback {
  int esc_id = 0;                 ///< 1..8 from the frame ID
  std::uint16_t angle_raw = 0;    ///< 0..8191 rotor
  std::int16_t speed_rpm = 0;     ///< rotor
  std::int16_t current_raw = 0;   ///< command scale
  std::int8_t temperature_c = 0;  ///< D6 as int8 (reference 2.2)
  double current_a = 0.0;
};

/// Feedback decode; checks ID 0x201..0x208, DLC 8, angle <= 8191.
DecodeStatus DecodeC620Feedback(const CanFrame& frame, C620Feedback* feedback) noexcept;

/// Multi-turn unwrapping of a rotor encoder with `counts` per turn: a jump by more than half a
/// turn between two samples is a wrap (8191 -> 0 is +1 count, not -8191).
class EncoderUnwrapper {
 public:
  explicit EncoderUnwrapper(int counts_per_turn) noexcept : counts_(counts_per_turn) {}
  /// Returns the accumulated count (first sample: the raw value itself).
  std::int64_t Update(std::uint32_t raw) noexcept;
  void Reset() noexcept { initialized_ = false; }
  [[nodiscard]] std::int64_t total_counts() const noexcept { return total_; }

 private:
  int counts_;
  bool initialized_ = false;
  std::uint32_t last_raw_ = 0;
  std::int64_t total_ = 0;
};

}  // namespace wheelleg::drivers
