#pragma once
/// @file motor_bus.hpp
/// Actuators on one CAN bus, in SI units at the output shaft.
///
/// State per motor (MotorState): position_rad, velocity_radps, torque_nm (measured),
/// temperature_c (DM: rotor/coil, DJI/LK: motor). Signs: the configured `direction` maps the
/// motor's own positive direction to the joint's (MotorConfig). Every value is NaN until the
/// first valid feedback and again whenever the feedback is older than the motor's watchdog
/// (freshness kStale): an old value is never passed off as a current one.
///
/// Lifecycle (like ros2_control): kUnconfigured -Configure()-> kInactive -Activate()->
/// kActive -Deactivate()-> kInactive. A motor fault (DM status nibble 0x8..0xE, or a DM that
/// reports itself disabled while it should be active, or a DM whose PMAX/VMAX/TMAX registers
/// differ from the configuration) moves only that motor to kError; it stays there until
/// ClearError() (DM 0xFB / LK 0x9B), which returns it to kInactive. Nothing re-enables a
/// motor automatically: Activate() must be called again, and it is refused unless the motor's
/// feedback is fresh and (DM) its limit registers have been verified.
///
/// Command age: every torque command carries the time it was made (SetTorque() stamps the
/// transport clock, or the caller passes the controller's own stamp). A kActive motor whose
/// command is older than its command_timeout_s (can.command_timeout_s) is sent zero torque
/// (limp: DM MIT kp = kd = t = 0, DJI 0 A, LK iq 0) and reports command_timed_out until a new
/// command arrives: a stalled controller thread cannot leave the last torque on the joints.
///
/// Frames per Cycle(): kActive DM -> MIT torque frame (kp = kd = 0); kActive LK -> 0xA1;
/// DJI -> one group frame per used group ID, zero current for motors not active;
/// inactive/error DM -> register traffic of Configure() or a status refresh (0x7FF ... CC);
/// inactive/error LK -> 0x9C read status. DJI ESCs stream feedback on their own.
///
/// Real-time entry points SetTorque(), Cycle(), state() allocate nothing, take no lock and
/// throw nothing. Lifecycle calls also allocate nothing but are not meant for every cycle.
/// Not thread-safe: one thread drives one MotorBus and its transport (one thread per bus); a
/// controller on another thread hands torques over through its own lock-free mailbox and
/// passes its command stamp to SetTorque(i, torque_nm, command_ns).
///
/// Multi-turn positions: DJI and LK encoders are single-turn and DM MIT feedback positions wrap
/// at +-PMAX (16 bits over +-PMAX; a DM wheel passes PMAX = 12.5 rad after two turns). MotorBus
/// counts the wraps from the first sample on: a jump by more than half the range between two
/// samples (DJI/LK: half a turn; DM: PMAX) is one wrap, so position_rad is continuous as long as
/// the shaft moves less than that between two replies (DM8009 at VMAX 45 rad/s: 0.09 rad per
/// 2 ms). A DM hip never gets near +-PMAX, so for it the count stays 0.
///
/// Register replies (DM, 0x33/0x55 on the MST_ID) are never decoded as motor state, whether a
/// register operation is pending or not (a late duplicate reply would otherwise read as a
/// shaft near -P_MAX, reference 1.4).

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/can_transport.hpp"
#include "wheelleg/drivers/codec_status.hpp"
#include "wheelleg/drivers/dji_codec.hpp"
#include "wheelleg/drivers/dm_codec.hpp"

namespace wheelleg::drivers {

enum class Lifecycle { kUnconfigured, kInactive, kActive, kError };
enum class Freshness { kNoData, kFresh, kStale };
enum class MotorFault {
  kNone,
  kOverVoltage,
  kUnderVoltage,
  kOverCurrent,
  kMosOverTemperature,
  kCoilOverTemperature,
  kCommunicationLost,  ///< DM 0xD: the motor's own TIMEOUT expired
  kOverload,
  kUnexpectedDisable,  ///< DM reports disabled after it had confirmed the enable (reset, brown-out)
  kEnableTimeout,      ///< DM did not report "enabled" within kDmEnableTimeoutNs of Activate()
  kLimitMismatch,      ///< DM PMAX/VMAX/TMAX register differs from the configuration
};

[[nodiscard]] std::string_view ToString(Lifecycle v) noexcept;
[[nodiscard]] std::string_view ToString(Freshness v) noexcept;
[[nodiscard]] std::string_view ToString(MotorFault v) noexcept;

struct MotorState {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double position_rad = kNaN;
  double velocity_radps = kNaN;
  double torque_nm = kNaN;
  double temperature_c = kNaN;
  Freshness freshness = Freshness::kNoData;
  Lifecycle lifecycle = Lifecycle::kUnconfigured;
  MotorFault fault = MotorFault::kNone;
  std::int64_t last_feedback_ns = 0;  ///< transport clock of the newest valid feedback
  std::uint64_t feedback_frames = 0;
  std::uint64_t bad_frames = 0;  ///< frames on this motor's ID that failed to decode
  DecodeStatus last_bad_frame = DecodeStatus::kOk;
  std::uint64_t stale_events = 0;      ///< fresh -> stale transitions
  bool command_timed_out = false;      ///< kActive and the torque command is older than its timeout
  std::uint64_t command_timeouts = 0;  ///< transitions into command_timed_out
};

enum class [[nodiscard]] CommandStatus{kOk, kClamped, kNonFinite, kNotActive, kNoSuchMotor};
enum class [[nodiscard]] LifecycleStatus{
    kOk,
    kWrongState,   ///< transition not allowed from the current state
    kNoFeedback,   ///< Activate() needs fresh feedback
    kNotVerified,  ///< DM limit registers not yet read back
    kSendFailed,   ///< the enable/disable/clear frame could not be sent
    kNoSuchMotor,
};
enum class [[nodiscard]] CycleStatus{
    kOk,
    kSendFailed,  ///< at least one frame was not sent (queue full, error)
    kBusOff,      ///< transport reports bus-off: recover the interface (docs/drivers.md)
    kReceiveError,
    kLinkDown,  ///< interface down or gone (the transport re-checks / re-opens it)
};

[[nodiscard]] std::string_view ToString(CycleStatus v) noexcept;
[[nodiscard]] std::string_view ToString(LifecycleStatus v) noexcept;

/// What one Cycle() did.
struct CycleReport {
  CycleStatus status = CycleStatus::kOk;
  int frames_sent = 0;
  int send_failures = 0;
  int frames_received = 0;
  int unknown_id_frames = 0;  ///< frames no configured motor owns
  int bad_frames = 0;         ///< frames on a motor's ID that failed to decode
};

struct MotorBusStats {
  std::uint64_t cycles = 0;
  std::uint64_t unknown_id_frames = 0;
  std::uint64_t bad_frames = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t register_replies = 0;
  std::uint64_t unsolicited_register_replies = 0;  ///< register replies with nothing pending
  std::uint64_t command_timeouts = 0;
};

class MotorBus {
 public:
  static constexpr std::size_t kMaxMotors = 16;
  /// After Activate() a DM motor has this long to report "enabled" (replies to frames sent
  /// before the enable still say "disabled"); afterwards "disabled" is a fault.
  static constexpr std::int64_t kDmEnableTimeoutNs = 50'000'000;

  /// Motors must all name `bus_name`; throws std::invalid_argument otherwise, if more than
  /// kMaxMotors, or if a motor's watchdog_s or command_timeout_s is not > 0 (CanConfig always
  /// sets both). The transport must outlive the MotorBus.
  MotorBus(std::string bus_name, std::vector<MotorConfig> motors, CanTransport* transport);

  /// Feedback IDs to filter on (for SocketCanTransport::Open).
  [[nodiscard]] static std::vector<std::uint32_t> FeedbackIds(
      const std::vector<MotorConfig>& motors);

  // ---- lifecycle (per motor, or all) ----
  /// kUnconfigured -> kInactive. DM: queues the TIMEOUT register write (if comm_timeout_s > 0)
  /// and reads of PMAX/VMAX/TMAX, done over the next cycles.
  LifecycleStatus Configure(std::size_t i) noexcept;
  LifecycleStatus Activate(std::size_t i) noexcept;
  LifecycleStatus Deactivate(std::size_t i) noexcept;
  LifecycleStatus ClearError(std::size_t i) noexcept;
  void ConfigureAll() noexcept;
  /// Activates every inactive motor; returns the first failure (others are still tried).
  LifecycleStatus ActivateAll() noexcept;
  void DeactivateAll() noexcept;

  // ---- real time ----
  /// Torque at the output shaft, clamped to the motor's torque_limit_nm. Ignored unless active.
  /// The command is stamped with the transport clock now.
  CommandStatus SetTorque(std::size_t i, double torque_nm) noexcept;
  /// Same, with the time the controller made the command (transport clock, ns): its age is
  /// measured from `command_ns`, so a command computed long ago times out even if handed over
  /// just now.
  CommandStatus SetTorque(std::size_t i, double torque_nm, std::int64_t command_ns) noexcept;
  /// Sends this cycle's frames, receives until `deadline_ns` (transport clock), decodes, and
  /// runs the freshness watchdog. Returns by the deadline even while frames keep arriving.
  /// Called after its deadline (an overrun loop), it still decodes the frames already queued,
  /// at most 4 per motor + 8, without waiting.
  CycleReport Cycle(std::int64_t deadline_ns) noexcept;

  [[nodiscard]] const MotorState& state(std::size_t i) const noexcept { return motors_[i].state; }
  [[nodiscard]] const MotorConfig& config(std::size_t i) const noexcept {
    return motors_[i].config;
  }
  [[nodiscard]] std::size_t size() const noexcept { return motors_.size(); }
  [[nodiscard]] std::optional<std::size_t> Find(std::string_view name) const noexcept;
  [[nodiscard]] const MotorBusStats& stats() const noexcept { return stats_; }
  [[nodiscard]] CanTransport& transport() noexcept { return *transport_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// DM: true once every limit register read back equal to the configuration; false while
  /// reads are pending and after a mismatch (always true for DJI/LK once configured).
  [[nodiscard]] bool limits_verified(std::size_t i) const noexcept {
    return motors_[i].state.lifecycle != Lifecycle::kUnconfigured &&
           motors_[i].register_count == 0 && !motors_[i].limit_mismatch;
  }

 private:
  struct RegisterOp {
    std::uint8_t rid = 0;
    bool write = false;
    double value = 0.0;
  };
  struct Motor {
    MotorConfig config;
    MotorState state;
    double command_torque_nm = 0.0;
    EncoderUnwrapper unwrapper{kDjiEncoderCounts};
    // DM: the firmware wraps the MIT feedback position at +-PMAX; turns counted here.
    DmPositionUnwrapper dm_unwrapper;
    std::array<RegisterOp, 4> registers{};
    std::size_t register_head = 0;
    std::size_t register_count = 0;
    bool enable_confirmed = true;  // DM: "enabled" seen since Activate()
    std::int64_t enable_deadline_ns = 0;
    bool resend_disable = false;
    bool limit_mismatch = false;
    std::int64_t command_ns = 0;  // transport clock of the current torque command
  };
  void Enter(Motor& m, Lifecycle next, MotorFault fault) noexcept;
  bool SendOne(const CanFrame& frame, CycleReport* report) noexcept;
  void SendCommands(CycleReport* report) noexcept;
  /// The torque to send [N*m], in the motor's own sense (joint_units.hpp): the joint command, or
  /// 0 once it is older than command_timeout_s.
  [[nodiscard]] double OutputCommandTorque(Motor& m, std::int64_t now_ns) noexcept;
  void HandleFrame(const CanFrame& frame, CycleReport* report) noexcept;
  void HandleDm(Motor& m, const CanFrame& frame, CycleReport* report) noexcept;
  void HandleDji(Motor& m, const CanFrame& frame, CycleReport* report) noexcept;
  void HandleLk(Motor& m, const CanFrame& frame, CycleReport* report) noexcept;
  void MarkBad(Motor& m, DecodeStatus status, CycleReport* report) noexcept;
  void MarkFresh(Motor& m, std::int64_t now_ns) noexcept;
  void Watchdog(std::int64_t now_ns) noexcept;

  std::string name_;
  CanTransport* transport_;
  std::vector<Motor> motors_;
  MotorBusStats stats_;
};

}  // namespace wheelleg::drivers
