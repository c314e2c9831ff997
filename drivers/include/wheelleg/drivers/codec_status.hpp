#pragma once
/// @file codec_status.hpp
/// Result of decoding one received frame. Decoders are pure functions on CanFrame bytes.

#include <string_view>

namespace wheelleg::drivers {

enum class [[nodiscard]] DecodeStatus{
    kOk,
    kWrongLength,       ///< DLC differs from the protocol's
    kWrongId,           ///< identifier is not one this decoder handles
    kWrongKind,         ///< e.g. a DM register reply where a state frame was expected
    kWrongCommandEcho,  ///< LK reply to a different command than expected
    kUnknownStatus,     ///< DM status nibble not in the documented table
    kOutOfRange,        ///< a field outside its documented range (e.g. DJI angle > 8191)
    kRemoteOrExtended,  ///< RTR or 29-bit frame where a standard data frame is expected
};

/// Stable lower-case name ("ok", "wrong_length", ...).
[[nodiscard]] std::string_view ToString(DecodeStatus status) noexcept;

/// Result of encoding a command: kClamped means a value was limited to its range;
/// kNonFinite means a NaN/inf input was replaced by the safe value (zero torque).
enum class [[nodiscard]] EncodeStatus{kOk, kClamped, kNonFinite, kInvalidId};

[[nodiscard]] std::string_view ToString(EncodeStatus status) noexcept;

}  // namespace wheelleg::drivers
