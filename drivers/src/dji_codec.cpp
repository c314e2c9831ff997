#include "wheelleg/drivers/dji_codec.hpp"

#include <cmath>

namespace wheelleg::drivers {

std::uint32_t DjiCommandId(int esc_id) noexcept {
  if (esc_id >= 1 && esc_id <= 4) return kDjiGroupLowId;
  if (esc_id >= 5 && esc_id <= 8) return kDjiGroupHighId;
  return 0;
}

int DjiCommandSlot(int esc_id) noexcept { return (esc_id - 1) % 4; }

std::uint32_t DjiFeedbackId(int esc_id) noexcept {
  return (esc_id >= 1 && esc_id <= 8) ? 0x200u + static_cast<std::uint32_t>(esc_id) : 0u;
}

EncodeStatus C620CurrentToRaw(double current_a, std::int16_t* raw) noexcept {
  if (!std::isfinite(current_a)) {
    *raw = 0;
    return EncodeStatus::kNonFinite;
  }
  const double scaled = std::round(current_a * kC620CurrentMaxRaw / kC620CurrentMaxA);
  if (scaled > kC620CurrentMaxRaw) {
    *raw = kC620CurrentMaxRaw;
    return EncodeStatus::kClamped;
  }
  if (scaled < -kC620CurrentMaxRaw) {
    *raw = -kC620CurrentMaxRaw;
    return EncodeStatus::kClamped;
  }
  *raw = static_cast<std::int16_t>(scaled);
  return EncodeStatus::kOk;
}

double C620RawToCurrentA(std::int16_t raw) noexcept {
  return static_cast<double>(raw) * kC620CurrentMaxA / kC620CurrentMaxRaw;
}

EncodeStatus EncodeC620Group(std::uint32_t group_id, const std::array<std::int16_t, 4>& current_raw,
                             CanFrame* frame) noexcept {
  if (group_id != kDjiGroupLowId && group_id != kDjiGroupHighId) return EncodeStatus::kInvalidId;
  *frame = CanFrame{};
  frame->id = group_id;
  frame->dlc = 8;
  for (std::size_t slot = 0; slot < 4; ++slot) {
    const auto u = static_cast<std::uint16_t>(current_raw[slot]);
    frame->data[2 * slot] = static_cast<std::uint8_t>(u >> 8);
    frame->data[2 * slot + 1] = static_cast<std::uint8_t>(u & 0xFF);
  }
  return EncodeStatus::kOk;
}

std::int16_t C620GroupSlot(const CanFrame& frame, int slot) noexcept {
  if (slot < 0 || slot > 3) return 0;
  const auto i = static_cast<std::size_t>(slot) * 2;
  return static_cast<std::int16_t>(
      static_cast<std::uint16_t>((frame.data[i] << 8) | frame.data[i + 1]));
}

DecodeStatus DecodeC620Feedback(const CanFrame& frame, C620Feedback* feedback) noexcept {
  if (frame.remote || frame.extended || frame.error) return DecodeStatus::kRemoteOrExtended;
  if (frame.id < 0x201 || frame.id > 0x208) return DecodeStatus::kWrongId;
  if (frame.dlc != 8) return DecodeStatus::kWrongLength;
  C620Feedback out;
  out.esc_id = static_cast<int>(frame.id - 0x200);
  out.angle_raw = static_cast<std::uint16_t>((frame.data[0] << 8) | frame.data[1]);
  if (out.angle_raw >= kDjiEncoderCounts) return DecodeStatus::kOutOfRange;
  out.speed_rpm =
      static_cast<std::int16_t>(static_cast<std::uint16_t>((frame.data[2] << 8) | frame.data[3]));
  out.current_raw =
      static_cast<std::int16_t>(static_cast<std::uint16_t>((frame.data[4] << 8) | frame.data[5]));
  out.temperature_c = static_cast<std::int8_t>(frame.data[6]);  // int8: reference 2.2
  out.current_a = C620RawToCurrentA(out.current_raw);
  *feedback = out;
  return DecodeStatus::kOk;
}

std::int64_t EncoderUnwrapper::Update(std::uint32_t raw) noexcept {
  if (!initialized_) {
    initialized_ = true;
    last_raw_ = raw;
    total_ = raw;
    return total_;
  }
  std::int64_t delta = static_cast<std::int64_t>(raw) - static_cast<std::int64_t>(last_raw_);
  const std::int64_t half = counts_ / 2;
  if (delta > half) delta -= counts_;
  if (delta < -half) delta += counts_;
  total_ += delta;
  last_raw_ = raw;
  return total_;
}

}  // namespace wheelleg::drivers
