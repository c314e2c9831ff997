#include "wheelleg/drivers/codec_status.hpp"

namespace wheelleg::drivers {

std::string_view ToString(DecodeStatus status) noexcept {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kWrongLength:
      return "wrong_length";
    case DecodeStatus::kWrongId:
      return "wrong_id";
    case DecodeStatus::kWrongKind:
      return "wrong_kind";
    case DecodeStatus::kWrongCommandEcho:
      return "wrong_command_echo";
    case DecodeStatus::kUnknownStatus:
      return "unknown_status";
    case DecodeStatus::kOutOfRange:
      return "out_of_range";
    case DecodeStatus::kRemoteOrExtended:
      return "remote_or_extended";
  }
  return "unknown";
}

std::string_view ToString(EncodeStatus status) noexcept {
  switch (status) {
    case EncodeStatus::kOk:
      return "ok";
    case EncodeStatus::kClamped:
      return "clamped";
    case EncodeStatus::kNonFinite:
      return "non_finite";
    case EncodeStatus::kInvalidId:
      return "invalid_id";
  }
  return "unknown";
}

}  // namespace wheelleg::drivers
