#pragma once
/// @file candump_log.hpp
/// Bring-up helpers (not real-time): parse candump log lines
/// `(1700000000.000000) can0 201#1FFF03E8...` (candump -l / -L format) and decode frames of the
/// configured motors into SI units at the output shaft (direction and gear ratio applied, as
/// MotorBus does).

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/can_transport.hpp"
#include "wheelleg/drivers/dji_codec.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace wheelleg::drivers {

struct LogFrame {
  double time_s = 0.0;
  std::string interface;
  CanFrame frame;
};

/// Parses one line; returns std::nullopt and sets *error ("...: what is wrong") on failure.
std::optional<LogFrame> ParseCandumpLine(const std::string& line, std::string* error);

/// One decoded frame. `kind` e.g. dm_feedback, dm_mit_command, dji_command, dji_feedback,
/// lk_torque_command, lk_reply, unknown_id, invalid.
struct DecodedFrame {
  std::string bus;
  std::string motor;  ///< empty for unknown IDs or group frames
  std::string kind;
  std::string problem;                                      ///< why a frame is invalid
  std::vector<std::pair<std::string, double>> fields;       ///< name_with_unit -> value
  std::vector<std::pair<std::string, std::string>> labels;  ///< e.g. status -> enabled
};

/// Stateful decoder: positions are multi-turn, unwrapped per motor from its first frame in the
/// log as MotorBus does (DJI/LK encoder counts: EncoderUnwrapper; DM MIT feedback wrapped at
/// +-PMAX: DmPositionUnwrapper), so they agree with what the runtime sees.
class FrameDecoder {
 public:
  explicit FrameDecoder(CanConfig config);
  /// Decodes one frame seen on `interface` (matched against can.buses.*.interface).
  DecodedFrame Decode(const std::string& interface, const CanFrame& frame);
  /// Number of frames that were invalid or had unknown IDs.
  [[nodiscard]] std::uint64_t bad_frames() const noexcept { return bad_; }

 private:
  CanConfig config_;
  std::map<std::string, EncoderUnwrapper> unwrappers_;
  std::map<std::string, DmPositionUnwrapper> dm_unwrappers_;
  std::uint64_t bad_ = 0;
};

}  // namespace wheelleg::drivers
