#include "wheelleg/drivers/lk_codec.hpp"

#include <algorithm>

namespace wheelleg::drivers {

std::uint32_t LkFrameId(int motor_id) noexcept {
  return (motor_id >= 1 && motor_id <= 32) ? kLkBaseId + static_cast<std::uint32_t>(motor_id) : 0u;
}

EncodeStatus EncodeLkTorque(int motor_id, std::int32_t iq_raw, std::int16_t iq_limit_raw,
                            CanFrame* frame) noexcept {
  const std::uint32_t id = LkFrameId(motor_id);
  if (id == 0) return EncodeStatus::kInvalidId;
  const std::int32_t limit = std::abs(static_cast<std::int32_t>(iq_limit_raw));
  const std::int32_t clamped = std::clamp(iq_raw, -limit, limit);
  *frame = CanFrame{};
  frame->id = id;
  frame->dlc = 8;
  frame->data[0] = static_cast<std::uint8_t>(LkCommand::kTorque);
  const auto u = static_cast<std::uint16_t>(static_cast<std::int16_t>(clamped));
  frame->data[4] = static_cast<std::uint8_t>(u & 0xFF);
  frame->data[5] = static_cast<std::uint8_t>(u >> 8);
  return clamped == iq_raw ? EncodeStatus::kOk : EncodeStatus::kClamped;
}

EncodeStatus EncodeLkSimple(int motor_id, LkCommand command, CanFrame* frame) noexcept {
  const std::uint32_t id = LkFrameId(motor_id);
  if (id == 0) return EncodeStatus::kInvalidId;
  *frame = CanFrame{};
  frame->id = id;
  frame->dlc = 8;
  frame->data[0] = static_cast<std::uint8_t>(command);
  return EncodeStatus::kOk;
}

DecodeStatus DecodeLkFeedback(const CanFrame& frame, std::uint8_t expected_command,
                              LkFeedback* feedback) noexcept {
  if (frame.remote || frame.extended || frame.error) return DecodeStatus::kRemoteOrExtended;
  if (frame.id < kLkBaseId + 1 || frame.id > kLkBaseId + 32) return DecodeStatus::kWrongId;
  if (frame.dlc != 8) return DecodeStatus::kWrongLength;
  const std::uint8_t cmd = frame.data[0];
  const bool state_layout = cmd == 0x9C || (cmd >= 0xA1 && cmd <= 0xA8);
  if (expected_command != 0 ? cmd != expected_command : !state_layout) {
    return DecodeStatus::kWrongCommandEcho;
  }
  LkFeedback out;
  out.motor_id = static_cast<int>(frame.id - kLkBaseId);
  out.command = cmd;
  out.temperature_c = static_cast<std::int8_t>(frame.data[1]);
  out.iq_raw =
      static_cast<std::int16_t>(static_cast<std::uint16_t>(frame.data[2] | (frame.data[3] << 8)));
  out.speed_dps =
      static_cast<std::int16_t>(static_cast<std::uint16_t>(frame.data[4] | (frame.data[5] << 8)));
  out.encoder_raw = static_cast<std::uint16_t>(frame.data[6] | (frame.data[7] << 8));
  *feedback = out;
  return DecodeStatus::kOk;
}

}  // namespace wheelleg::drivers
