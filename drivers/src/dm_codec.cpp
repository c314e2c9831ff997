#include "wheelleg/drivers/dm_codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace wheelleg::drivers {
namespace {

constexpr std::uint8_t kRegRead = 0x33;
constexpr std::uint8_t kRegWrite = 0x55;
constexpr std::uint8_t kRegSave = 0xAA;
constexpr std::uint8_t kRegRefresh = 0xCC;

bool ValidStandardId(std::uint32_t id) noexcept { return id <= 0x7FF; }

void StartFrame(std::uint32_t id, CanFrame* frame) noexcept {
  *frame = CanFrame{};
  frame->id = id;
  frame->dlc = 8;
}

// Clamps x to [lo, hi]; NaN -> fallback. Updates the combined status.
double Sanitize(double x, double lo, double hi, double fallback, EncodeStatus* status) noexcept {
  if (!std::isfinite(x)) {
    *status = EncodeStatus::kNonFinite;
    return fallback;
  }
  if (x < lo || x > hi) {
    if (*status == EncodeStatus::kOk) *status = EncodeStatus::kClamped;
    return std::clamp(x, lo, hi);
  }
  return x;
}

EncodeStatus RegisterFrame(std::uint32_t can_id, std::uint8_t op, std::uint8_t rid,
                           CanFrame* frame) noexcept {
  if (can_id == 0 || can_id >= kDmRegisterId) return EncodeStatus::kInvalidId;
  StartFrame(kDmRegisterId, frame);
  frame->data[0] = static_cast<std::uint8_t>(can_id & 0xFF);
  frame->data[1] = static_cast<std::uint8_t>((can_id >> 8) & 0xFF);
  frame->data[2] = op;
  frame->data[3] = rid;
  return EncodeStatus::kOk;
}

}  // namespace

std::string_view ToString(DmStatus status) noexcept {
  switch (status) {
    case DmStatus::kDisabled:
      return "disabled";
    case DmStatus::kEnabled:
      return "enabled";
    case DmStatus::kOverVoltage:
      return "over_voltage";
    case DmStatus::kUnderVoltage:
      return "under_voltage";
    case DmStatus::kOverCurrent:
      return "over_current";
    case DmStatus::kMosOverTemperature:
      return "mos_over_temperature";
    case DmStatus::kCoilOverTemperature:
      return "coil_over_temperature";
    case DmStatus::kCommunicationLost:
      return "communication_lost";
    case DmStatus::kOverload:
      return "overload";
  }
  return "unknown";
}

bool IsFault(DmStatus status) noexcept { return static_cast<std::uint8_t>(status) >= 0x8; }

bool DmRegisterIsInteger(std::uint8_t rid) noexcept {
  return (rid >= 7 && rid <= 10) || (rid >= 13 && rid <= 16) || rid == 35 || rid == 36;
}

std::uint32_t DmFloatToUint(double x, double x_min, double x_max, int bits) noexcept {
  const double span = x_max - x_min;
  const double scale = static_cast<double>((1u << bits) - 1u);
  const double clamped = std::clamp(x, x_min, x_max);
  // Official order: (x - x_min) * (2^bits - 1) / span, truncated toward zero.
  return static_cast<std::uint32_t>((clamped - x_min) * scale / span);
}

double DmUintToFloat(std::uint32_t u, double x_min, double x_max, int bits) noexcept {
  const double span = x_max - x_min;
  const double scale = static_cast<double>((1u << bits) - 1u);
  return static_cast<double>(u) * span / scale + x_min;
}

EncodeStatus EncodeDmSpecial(std::uint32_t can_id, DmSpecial code, CanFrame* frame) noexcept {
  if (!ValidStandardId(can_id) || can_id == kDmRegisterId) return EncodeStatus::kInvalidId;
  StartFrame(can_id, frame);
  frame->data.fill(0xFF);
  frame->data[7] = static_cast<std::uint8_t>(code);
  return EncodeStatus::kOk;
}

EncodeStatus EncodeDmMit(std::uint32_t can_id, const DmLimits& limits, const DmMitCommand& command,
                         CanFrame* frame) noexcept {
  if (!ValidStandardId(can_id) || can_id == kDmRegisterId) return EncodeStatus::kInvalidId;
  EncodeStatus status = EncodeStatus::kOk;
  const double pmax = limits.position_max_rad;
  const double vmax = limits.velocity_max_radps;
  const double tmax = limits.torque_max_nm;
  double p = Sanitize(command.position_rad, -pmax, pmax, 0.0, &status);
  double v = Sanitize(command.velocity_radps, -vmax, vmax, 0.0, &status);
  double kp = Sanitize(command.kp_nm_per_rad, 0.0, kDmKpMax, 0.0, &status);
  double kd = Sanitize(command.kd_nms_per_rad, 0.0, kDmKdMax, 0.0, &status);
  double t = Sanitize(command.torque_nm, -tmax, tmax, 0.0, &status);
  if (status == EncodeStatus::kNonFinite) {  // any NaN: the whole command goes limp
    p = v = kp = kd = t = 0.0;
  }
  const std::uint32_t pu = DmFloatToUint(p, -pmax, pmax, 16);
  const std::uint32_t vu = DmFloatToUint(v, -vmax, vmax, 12);
  const std::uint32_t kpu = DmFloatToUint(kp, 0.0, kDmKpMax, 12);
  const std::uint32_t kdu = DmFloatToUint(kd, 0.0, kDmKdMax, 12);
  const std::uint32_t tu = DmFloatToUint(t, -tmax, tmax, 12);
  StartFrame(can_id, frame);
  frame->data[0] = static_cast<std::uint8_t>(pu >> 8);
  frame->data[1] = static_cast<std::uint8_t>(pu & 0xFF);
  frame->data[2] = static_cast<std::uint8_t>(vu >> 4);
  frame->data[3] = static_cast<std::uint8_t>(((vu & 0xF) << 4) | (kpu >> 8));
  frame->data[4] = static_cast<std::uint8_t>(kpu & 0xFF);
  frame->data[5] = static_cast<std::uint8_t>(kdu >> 4);
  frame->data[6] = static_cast<std::uint8_t>(((kdu & 0xF) << 4) | (tu >> 8));
  frame->data[7] = static_cast<std::uint8_t>(tu & 0xFF);
  DmSpecial special{};
  if (IsDmSpecial(*frame, &special)) {
    // p, v, kp, kd at their maxima and t within 4 LSB of it spell enable/disable/zero/clear,
    // which the firmware obeys instead: one position LSB less keeps it an MIT command.
    frame->data[1] = 0xFE;
    if (status == EncodeStatus::kOk) status = EncodeStatus::kClamped;
  }
  return status;
}

EncodeStatus EncodeDmRegisterRead(std::uint32_t can_id, std::uint8_t rid,
                                  CanFrame* frame) noexcept {
  return RegisterFrame(can_id, kRegRead, rid, frame);
}

EncodeStatus EncodeDmRegisterWrite(std::uint32_t can_id, std::uint8_t rid, double value,
                                   CanFrame* frame) noexcept {
  if (!std::isfinite(value)) return EncodeStatus::kNonFinite;
  const EncodeStatus status = RegisterFrame(can_id, kRegWrite, rid, frame);
  if (status != EncodeStatus::kOk) return status;
  std::uint32_t raw = 0;
  if (DmRegisterIsInteger(rid)) {
    raw = static_cast<std::uint32_t>(std::clamp(value, 0.0, 4294967295.0));
  } else {
    const float f = static_cast<float>(value);
    std::memcpy(&raw, &f, sizeof raw);
  }
  for (int i = 0; i < 4; ++i) frame->data[4 + i] = static_cast<std::uint8_t>(raw >> (8 * i));
  return EncodeStatus::kOk;
}

EncodeStatus EncodeDmRefresh(std::uint32_t can_id, CanFrame* frame) noexcept {
  return RegisterFrame(can_id, kRegRefresh, 0, frame);
}

EncodeStatus EncodeDmSaveParameters(std::uint32_t can_id, CanFrame* frame) noexcept {
  return RegisterFrame(can_id, kRegSave, 0x01, frame);
}

std::uint32_t DmTimeoutRaw(double timeout_s) noexcept {
  if (!std::isfinite(timeout_s) || timeout_s <= 0.0) return 0;
  return static_cast<std::uint32_t>(std::lround(timeout_s / 50e-6));
}

bool LooksLikeDmRegisterReply(const CanFrame& frame, std::uint32_t can_id) noexcept {
  return frame.dlc == 8 && frame.data[0] == (can_id & 0xFF) &&
         frame.data[1] == ((can_id >> 8) & 0xFF) &&
         (frame.data[2] == kRegRead || frame.data[2] == kRegWrite);
}

bool IsDmSpecial(const CanFrame& frame, DmSpecial* code) noexcept {
  // Exactly FF x 7 + FB/FC/FD/FE: FF x 8 is a legal MIT command (every field at its maximum).
  if (frame.dlc != 8 || frame.data[7] < 0xFB || frame.data[7] > 0xFE) return false;
  for (int i = 0; i < 7; ++i) {
    if (frame.data[i] != 0xFF) return false;
  }
  *code = static_cast<DmSpecial>(frame.data[7]);
  return true;
}

DecodeStatus DecodeDmMit(const CanFrame& frame, const DmLimits& limits,
                         DmMitCommand* command) noexcept {
  if (frame.remote || frame.extended || frame.error) return DecodeStatus::kRemoteOrExtended;
  if (frame.dlc != 8) return DecodeStatus::kWrongLength;
  const auto& d = frame.data;
  const std::uint32_t pu = (d[0] << 8) | d[1];
  const std::uint32_t vu = (d[2] << 4) | (d[3] >> 4);
  const std::uint32_t kpu = ((d[3] & 0xF) << 8) | d[4];
  const std::uint32_t kdu = (d[5] << 4) | (d[6] >> 4);
  const std::uint32_t tu = ((d[6] & 0xF) << 8) | d[7];
  const double pmax = limits.position_max_rad;
  const double vmax = limits.velocity_max_radps;
  const double tmax = limits.torque_max_nm;
  command->position_rad = DmUintToFloat(pu, -pmax, pmax, 16);
  command->velocity_radps = DmUintToFloat(vu, -vmax, vmax, 12);
  command->kp_nm_per_rad = DmUintToFloat(kpu, 0.0, kDmKpMax, 12);
  command->kd_nms_per_rad = DmUintToFloat(kdu, 0.0, kDmKdMax, 12);
  command->torque_nm = DmUintToFloat(tu, -tmax, tmax, 12);
  return DecodeStatus::kOk;
}

EncodeStatus EncodeDmFeedback(std::uint32_t master_id, std::uint32_t can_id, DmStatus status,
                              const DmLimits& limits, double position_rad, double velocity_radps,
                              double torque_nm, double mos_temperature_c,
                              double rotor_temperature_c, CanFrame* frame) noexcept {
  if (!ValidStandardId(master_id)) return EncodeStatus::kInvalidId;
  const double pmax = limits.position_max_rad;
  const double vmax = limits.velocity_max_radps;
  const double tmax = limits.torque_max_nm;
  const std::uint32_t pu = DmFloatToUint(position_rad, -pmax, pmax, 16);
  const std::uint32_t vu = DmFloatToUint(velocity_radps, -vmax, vmax, 12);
  const std::uint32_t tu = DmFloatToUint(torque_nm, -tmax, tmax, 12);
  auto temperature = [](double c) {
    return static_cast<std::uint8_t>(std::clamp(std::lround(c), 0L, 255L));
  };
  StartFrame(master_id, frame);
  frame->data[0] =
      static_cast<std::uint8_t>((static_cast<std::uint8_t>(status) << 4) | (can_id & 0x0F));
  frame->data[1] = static_cast<std::uint8_t>(pu >> 8);
  frame->data[2] = static_cast<std::uint8_t>(pu & 0xFF);
  frame->data[3] = static_cast<std::uint8_t>(vu >> 4);
  frame->data[4] = static_cast<std::uint8_t>(((vu & 0xF) << 4) | (tu >> 8));
  frame->data[5] = static_cast<std::uint8_t>(tu & 0xFF);
  frame->data[6] = temperature(mos_temperature_c);
  frame->data[7] = temperature(rotor_temperature_c);
  return EncodeStatus::kOk;
}

DecodeStatus DecodeDmFeedback(const CanFrame& frame, const DmLimits& limits,
                              DmFeedback* feedback) noexcept {
  if (frame.remote || frame.extended || frame.error) return DecodeStatus::kRemoteOrExtended;
  if (frame.dlc != 8) return DecodeStatus::kWrongLength;
  const std::uint8_t nibble = frame.data[0] >> 4;
  if (!(nibble <= 0x1 || (nibble >= 0x8 && nibble <= 0xE))) return DecodeStatus::kUnknownStatus;
  DmFeedback out;
  out.id_low_nibble = frame.data[0] & 0x0F;
  out.status = static_cast<DmStatus>(nibble);
  out.position_raw = static_cast<std::uint16_t>((frame.data[1] << 8) | frame.data[2]);
  out.velocity_raw = static_cast<std::uint16_t>((frame.data[3] << 4) | (frame.data[4] >> 4));
  out.torque_raw = static_cast<std::uint16_t>(((frame.data[4] & 0x0F) << 8) | frame.data[5]);
  const double pmax = limits.position_max_rad;
  const double vmax = limits.velocity_max_radps;
  const double tmax = limits.torque_max_nm;
  out.position_rad = DmUintToFloat(out.position_raw, -pmax, pmax, 16);
  out.velocity_radps = DmUintToFloat(out.velocity_raw, -vmax, vmax, 12);
  out.torque_nm = DmUintToFloat(out.torque_raw, -tmax, tmax, 12);
  out.mos_temperature_c = frame.data[6];
  out.rotor_temperature_c = frame.data[7];
  *feedback = out;
  return DecodeStatus::kOk;
}

DecodeStatus DecodeDmRegisterReply(const CanFrame& frame, DmRegisterReply* reply) noexcept {
  if (frame.remote || frame.extended || frame.error) return DecodeStatus::kRemoteOrExtended;
  if (frame.dlc != 8) return DecodeStatus::kWrongLength;
  if (frame.data[2] != kRegRead && frame.data[2] != kRegWrite) return DecodeStatus::kWrongKind;
  DmRegisterReply out;
  out.can_id = static_cast<std::uint16_t>(frame.data[0] | (frame.data[1] << 8));
  out.is_write = frame.data[2] == kRegWrite;
  out.rid = frame.data[3];
  for (int i = 0; i < 4; ++i) {
    out.value_raw |= static_cast<std::uint32_t>(frame.data[4 + i]) << (8 * i);
  }
  if (DmRegisterIsInteger(out.rid)) {
    out.value = static_cast<double>(out.value_raw);
  } else {
    float f = 0.0F;
    std::memcpy(&f, &out.value_raw, sizeof f);
    out.value = static_cast<double>(f);
  }
  *reply = out;
  return DecodeStatus::kOk;
}

}  // namespace wheelleg::drivers
