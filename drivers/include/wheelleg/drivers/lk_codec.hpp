#pragma once
/// @file lk_codec.hpp
/// LK-TECH MF/MG (e.g. MF9025) single-motor protocol, pure bytes <-> raw integers.
/// Spec: shared/reference/motor-can-protocols.md sections 0.3 and 3 (pyLKMotor, basic_framework).
///
/// - Commands go to 0x140 + ID (ID 1..32); the reply comes back on the same ID.
/// - 0xA1 torque loop: A1 00 00 00 iq_lo iq_hi 00 00, iq int16 LE. V2.35: +-2048 <-> MF +-16.5 A
///   (33/4096 A/LSB); older V2.3 clamps at +-2000. The driver clamps to the configured raw limit.
/// - Reply to 0xA1/0x9C: cmd, temperature int8 degC, iq int16 LE, speed int16 LE (1 deg/s),
///   encoder u16 LE.

#include <cstdint>

#include "wheelleg/drivers/can_transport.hpp"
#include "wheelleg/drivers/codec_status.hpp"

namespace wheelleg::drivers {

inline constexpr std::uint32_t kLkBaseId = 0x140;
inline constexpr double kLkMfAmpsPerLsb = 33.0 / 4096.0;
inline constexpr double kLkMgAmpsPerLsb = 66.0 / 4096.0;
inline constexpr std::int16_t kLkIqMaxRawV235 = 2048;
inline constexpr std::int16_t kLkIqMaxRawV23 = 2000;

enum class LkCommand : std::uint8_t {
  kMotorOff = 0x80,
  kMotorStop = 0x81,
  kMotorRun = 0x88,
  kClearError = 0x9B,
  kReadStatus2 = 0x9C,
  kTorque = 0xA1,
};

/// 0x140 + id for id 1..32, 0 otherwise.
[[nodiscard]] std::uint32_t LkFrameId(int motor_id) noexcept;

/// 0xA1 torque command; iq clamped to +-iq_limit_raw (kClamped).
[[nodiscard]] EncodeStatus EncodeLkTorque(int motor_id, std::int32_t iq_raw,
                                          std::int16_t iq_limit_raw, CanFrame* frame) noexcept;
/// Single-byte commands (off, stop, run, read status, clear error): cmd 00 00 00 00 00 00 00.
[[nodiscard]] EncodeStatus EncodeLkSimple(int motor_id, LkCommand command,
                                          CanFrame* frame) noexcept;

/// Reply to 0xA1 / 0x9C (and 0xA2.. which share the layout).
struct LkFeedback {
  int motor_id = 0;
  std::uint8_t command = 0;
  std::int8_t temperature_c = 0;
  std::int16_t iq_raw = 0;
  std::int16_t speed_dps = 0;
  std::uint16_t encoder_raw = 0;
};

/// Decodes a state reply; `expected_command` 0 accepts 0x9C and 0xA1..0xA8.
DecodeStatus DecodeLkFeedback(const CanFrame& frame, std::uint8_t expected_command,
                              LkFeedback* feedback) noexcept;

}  // namespace wheelleg::drivers
