#pragma once
/// @file gamepad.hpp
/// A gamepad through Linux evdev (/dev/input/eventN) as an OperatorSource (docs/runtime.md
/// section 5).
///
/// Event stream (linux/input.h): struct input_event {struct timeval time; __u16 type; __u16 code;
/// __s32 value;} (24 bytes on 64-bit Linux). EV_ABS events carry axis positions, EV_KEY events
/// button states (1 pressed, 0 released, 2 autorepeat: ignored); the events between two
/// SYN_REPORTs form one atomic frame. SYN_DROPPED means the kernel buffer overflowed: events up to
/// the next SYN_REPORT are discarded, the axes are re-centred (zero command) and the deadman
/// counts as released until it is pressed again, because the button states are unknown.
///
/// Mapping (GamepadConfig): an axis raw value r in [raw_min, raw_max] is normalised to
/// n = (r - c) / h in [-1, 1] (c, h the centre and half-range), negated if `invert`, then the
/// deadzone d is removed: n' = sign(n) max(0, |n| - d) / (1 - d). Forward speed = n' * max,
/// yaw rate = n' * max (> 0 left, REP-103), leg length = min + (n' + 1)/2 (max - min).
/// A press of a mode button is a ModeRequest edge; the E-stop button is latched until read.
/// Releasing the deadman -> deadman false (the loop safe-stops).
///
/// Liveness: evdev sends nothing while the pad is still, so the source stamps the command with
/// the poll time while the device is open and readable; a disconnect (ENODEV, EOF) stops the
/// stamp (the loop's stale check fires) and releases the deadman at once.

#include <linux/input.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "wheelleg/runtime/operator_command.hpp"

namespace wheelleg::runtime {

struct AxisMapping {
  std::uint16_t code = ABS_Y;
  std::int32_t raw_min = -32768;
  std::int32_t raw_max = 32767;
  bool invert = false;
  double deadzone = 0.1;  ///< fraction of the half-range, [0, 1)
};

struct GamepadConfig {
  AxisMapping forward{ABS_Y, -32768, 32767, true, 0.1};  ///< left stick up = forward
  AxisMapping yaw{ABS_RX, -32768, 32767, true, 0.1};     ///< right stick left = turn left
  AxisMapping leg{ABS_RY, -32768, 32767, true, 0.0};     ///< right stick up = long legs
  double max_forward_speed_mps = 1.0;
  double max_yaw_rate_radps = 3.0;
  double leg_length_min_m = 0.1;
  double leg_length_max_m = 0.3;
  std::uint16_t deadman_button = BTN_TL;
  std::uint16_t estop_button = BTN_EAST;
  std::uint16_t idle_button = BTN_SELECT;
  std::uint16_t stand_up_button = BTN_START;
  std::uint16_t balance_button = BTN_SOUTH;
  std::uint16_t jump_button = BTN_NORTH;
  std::uint16_t recover_button = BTN_WEST;
  void Validate() const;  ///< throws common::ConfigError naming the field
};

/// Pure decoder of an event stream (no I/O). Allocation-free and noexcept after construction.
class GamepadDecoder {
 public:
  explicit GamepadDecoder(const GamepadConfig& config);  ///< throws common::ConfigError

  /// Feeds one event; true when it completed a frame (SYN_REPORT).
  bool Feed(const input_event& event) noexcept;
  /// The command of the last complete frame, with the request edge and E-stop latch accumulated
  /// since the previous Take (then cleared). stamp_s is the last frame's event time.
  OperatorCommand Take() noexcept;
  /// The device is gone: deadman released, axes centred.
  void Disconnect() noexcept;

  [[nodiscard]] std::uint64_t frames() const { return frames_; }
  [[nodiscard]] std::uint64_t dropped_syncs() const { return dropped_; }
  [[nodiscard]] const GamepadConfig& config() const { return config_; }

  /// Normalised, deadzoned axis value n' in [-1, 1] (see the file comment).
  static double Normalize(const AxisMapping& axis, std::int32_t raw) noexcept;

 private:
  void ApplyButton(std::uint16_t code, bool pressed) noexcept;
  void CommitFrame(double stamp_s) noexcept;
  void Centre() noexcept;

  GamepadConfig config_;
  // Committed state.
  std::int32_t forward_raw_, yaw_raw_, leg_raw_;
  bool deadman_ = false;
  bool deadman_needs_press_ = false;
  OperatorCommand command_;
  ModeRequest pending_request_ = ModeRequest::kNone;
  bool estop_latched_ = false;
  // Frame under construction.
  std::int32_t frame_forward_, frame_yaw_, frame_leg_;
  struct ButtonEvent {
    std::uint16_t code;
    bool pressed;
  };
  static constexpr int kMaxButtonsPerFrame = 16;
  ButtonEvent frame_buttons_[kMaxButtonsPerFrame];
  int frame_button_count_ = 0;
  bool dropping_ = false;
  std::uint64_t frames_ = 0;
  std::uint64_t dropped_ = 0;
};

/// Splits raw bytes into events; false (events untouched) if the size is not a multiple of
/// sizeof(input_event). Configuration-time / test helper (allocates).
bool EventsFromBytes(std::span<const std::uint8_t> bytes, std::vector<input_event>* events);

/// The evdev device as an OperatorSource.
class EvdevGamepad final : public OperatorSource {
 public:
  /// Opens `path` non-blocking (configuration time), asks for CLOCK_MONOTONIC event stamps and
  /// reads the axis ranges of the mapped axes from the device (EVIOCGABS) when it reports them.
  /// Throws common::ConfigError naming the path and the OS error.
  static std::unique_ptr<EvdevGamepad> Open(const std::string& path, const GamepadConfig& config);
  /// Wraps an already open non-blocking descriptor (tests: a pipe); takes ownership.
  EvdevGamepad(int fd, const GamepadConfig& config);
  ~EvdevGamepad() override;
  EvdevGamepad(const EvdevGamepad&) = delete;
  EvdevGamepad& operator=(const EvdevGamepad&) = delete;

  /// Reads every pending event without blocking (bounded: at most kMaxReadsPerPoll reads).
  [[nodiscard]] bool Poll(double now_s, OperatorCommand* command) noexcept override;
  [[nodiscard]] bool connected() const { return fd_ >= 0; }
  [[nodiscard]] const GamepadDecoder& decoder() const { return decoder_; }
  /// errno of the read that disconnected the device (0: end of file).
  [[nodiscard]] int disconnect_errno() const { return disconnect_errno_; }

  static constexpr int kMaxReadsPerPoll = 8;

 private:
  void Close(int err) noexcept;

  int fd_;
  GamepadDecoder decoder_;
  input_event partial_{};
  std::size_t partial_bytes_ = 0;
  double last_alive_s_ = -1e300;
  int disconnect_errno_ = 0;
};

}  // namespace wheelleg::runtime
