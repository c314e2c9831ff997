#pragma once
/// @file operator_command.hpp
/// The one operator interface (docs/runtime.md section 4): a remote control, a script, a test
/// or the gamepad fills an OperatorCommand through an OperatorSource, and the loop polls it once
/// per cycle without blocking.
///
/// Conventions: forward_speed_mps > 0 drives forward (the model's x); yaw_rate_radps > 0 turns
/// LEFT (REP-103, counter-clockwise seen from above); leg_length_m is the virtual-leg length L0
/// target. The loop treats the command as stale when now_s - stamp_s exceeds
/// ModeConfig::operator_max_age_s (-> safe stop), and a released deadman as a safe-stop request.

#include <cstdint>
#include <vector>

#include "wheelleg/runtime/mode_machine.hpp"

namespace wheelleg::runtime {

struct OperatorCommand {
  double stamp_s = -1e300;  ///< monotonic time the command was produced (never: very old)
  double forward_speed_mps = 0.0;
  double yaw_rate_radps = 0.0;
  double leg_length_m = 0.0;
  ModeRequest request = ModeRequest::kNone;  ///< an edge: delivered by exactly one Poll
  bool estop = false;                        ///< E-stop pressed at any time since the previous Poll
  bool deadman = false;                      ///< deadman held
  std::uint32_t sequence = 0;                ///< increments with every new command from the source
};

/// Age of a command at `now_s` [s].
constexpr double OperatorAge(const OperatorCommand& c, double now_s) { return now_s - c.stamp_s; }

/// A source of operator commands. Poll() is called from the real-time loop: it must not block,
/// allocate or throw.
class OperatorSource {
 public:
  virtual ~OperatorSource() = default;
  /// Writes the latest command (with the request edges and E-stop presses accumulated since the
  /// previous call) into *command; returns true when anything new arrived.
  [[nodiscard]] virtual bool Poll(double now_s, OperatorCommand* command) noexcept = 0;
};

/// A timed script of commands (tests, scripted runs): each entry becomes the current command
/// when now_s reaches its stamp_s. Entries must be in stamp order (checked at construction,
/// throws common::ConfigError naming the entry).
class ScriptedOperatorSource final : public OperatorSource {
 public:
  explicit ScriptedOperatorSource(std::vector<OperatorCommand> script);
  [[nodiscard]] bool Poll(double now_s, OperatorCommand* command) noexcept override;

 private:
  std::vector<OperatorCommand> script_;
  std::size_t next_ = 0;
  std::uint32_t sequence_ = 0;
};

}  // namespace wheelleg::runtime
