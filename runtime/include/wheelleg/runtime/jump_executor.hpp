#pragma once
/// @file jump_executor.hpp
/// The runtime's jump mode (issue 11 "Output and execution"; docs/runtime.md "Jump mode"): tracks
/// a planner::JumpPlan (push -> flight -> landing) with its feed-forward and the time-varying LQR
/// gains of planner/tracking.hpp, u = u_ref(t) + K_k (s - s_ref(t)), in the planar model's state
/// and input order (planar_model.hpp: s = [x, z, theta, L0, phi, rates], u = [T, Tp, F], lumped
/// over both sides; signs those of dynamics/wheel_leg_model.hpp).
///
/// Phases switch on events, not on the clock:
///   push    t = now - start. Lift-off: the sum of the two wheels' support-force estimates
///           (estimation/support_force.hpp) below lift_off_below_n for lift_off_cycles cycles
///           (when that sum is not finite: both off-ground detectors off ground; the detectors
///           are not used otherwise, their 30 ms hold is a large part of a flight); accepted once t
///           >= min_push_fraction of the planned push (earlier: estimate noise). Early lift-off
///           (before the planned push end): the flight starts early, but only with the legs at
///           least at the plan's lift-off length (the last push node's L0); shorter, the push
///           still presses the wheel down and the force drop is a bounce of the wheel (measured
///           in MuJoCo: dm_balance's wheel off the floor for 2 cycles at L0 = 0.148 m, the plan
///           lifting off at 0.1725 m; taken for the lift-off it cut the push and the jump reached
///           82 % of the planned CoM rise) or noise. From the planned push end on, the force below
///           touch_down_above_n for one cycle is a lift-off (the estimate lags the unloading by
///           its derivative filter; measured in MuJoCo, waiting for the 25 % threshold let the
///           legs over-extend by centimetres). Late (the force still above that): the last push
///           node is held (Sample clamps) until lift-off, or until the push lasts
///           lift_off_timeout_s longer than planned: then the jump is aborted (outcome
///           kLiftOffTimeout, done: balance takes over).
///   flight  t re-anchored at the first cycle of the detected lift-off (the instant the force
///           first fell below the threshold). Touch-down: the summed force above
///           touch_down_above_n for touch_down_cycles cycles (not finite: either detector
///           on ground), accepted after min_flight_fraction of the planned flight. With a model
///           (Load's third argument) the flight estimate (FlightEstimate) gates it: the
///           predicted axle at touch_down_near_m above the landing ground is a touch-down, the
///           force alone is not while the axle is predicted more than touch_down_far_m above it
///           before the planned flight end (hysteresis: the plan's catch force reads as contact). A
///           late touch-down holds the last flight node's state as reference without its
///           feed-forward (the plan's catch force is meant for the instant of contact);
///           flight_timeout_s beyond the planned flight: landing anyway (outcome
///           kTouchDownTimeout).
///   landing t re-anchored at the first cycle of the detected touch-down; done at the end of the
///           planned landing (outcome kLanded); the runtime's balance takes over (kJumpComplete).
/// Lift-off also: after the planned push, the legs at the plan's lift-off length and extending
/// (kinematic, no filter lag; held longer the last node's push force over-extends them).
/// Measured state: x relative to where the jump started plus the plan's start x; theta, L0, phi
/// and their rates from the estimate; z, dz are not measured (the runtime has no wheel height):
/// in stance the gains do not use them, in flight their reference is used (deviation 0; the
/// flight estimate is used for the touch-down only).
/// In flight the wheel torque is 0 (the plan holds it 0).
///
/// Load() allocates (configuration time, before the loop starts); Start(), Step() and the
/// accessors are noexcept and allocation-free.

#include <cstdint>
#include <optional>
#include <string_view>

#include "wheelleg/planner/tracking.hpp"

namespace wheelleg::runtime {

struct JumpExecutorConfig {
  double lift_off_below_n = 5.0;     ///< summed support force below this: off the ground [N]
  double touch_down_above_n = 10.0;  ///< summed support force above this: contact [N]
  int lift_off_cycles = 2;
  int touch_down_cycles = 2;
  double min_push_fraction = 0.5;    ///< of the planned push before a lift-off is accepted
  double min_flight_fraction = 0.5;  ///< of the planned flight before a touch-down is accepted
  double lift_off_timeout_s = 0.1;   ///< beyond the planned push
  double flight_timeout_s = 0.3;     ///< beyond the planned flight
  /// Flight estimate (Load with a model): the predicted axle height above the landing stance's
  /// axle height at or below which the flight is over (touch-down), whatever the lagging force
  /// estimate says [m]. -1 cm: in MuJoCo the prediction runs 0.5-2.6 cm low by the end of the
  /// flight (docs/runtime.md section 17) ...
  double touch_down_near_m = -0.01;
  /// ... and above which the force above touch_down_above_n is not yet one (the plan's catch
  /// force read as contact) until the planned flight has passed [m].
  double touch_down_far_m = 0.03;
  void Validate() const;  ///< throws common::ConfigError naming the field
};

/// The flight-phase height estimate: ballistic prediction of the whole-robot CoM from the
/// lift-off (its height and vertical speed from the measured stance state at the lift-off
/// cycle, the axle on the push ground with dz = 0), then the axle below the CoM by the measured
/// leg geometry (planar_model.hpp CenterOfMass at z = 0): z_com(t) = z0 + v0 t - g t^2 / 2 with t
/// the real time since the lift-off cycle (the loop's own clock, not a nominal step).
struct FlightEstimate {
  bool valid = false;            ///< in flight with a model (Load with a PlanarModel)
  double axle_z_m = 0.0;         ///< predicted axle height (the plan's z frame)
  double axle_dz_mps = 0.0;      ///< its rate
  double above_landing_m = 0.0;  ///< axle_z_m - the landing stance's axle height
};

enum class JumpPhase : std::uint8_t { kIdle, kPush, kFlight, kLanding, kDone };
enum class JumpOutcome : std::uint8_t { kNone, kLanded, kLiftOffTimeout, kTouchDownTimeout };
std::string_view ToString(JumpPhase phase) noexcept;
std::string_view ToString(JumpOutcome outcome) noexcept;

/// What the executor reads each cycle (the runtime's estimate, model conventions).
struct JumpMeasurement {
  double x_m = 0.0, dx_mps = 0.0;  ///< axle position / speed (the runtime's odometry frame)
  double theta_rad = 0.0, dtheta_radps = 0.0;
  double leg_length_m = 0.0, leg_length_rate_mps = 0.0;
  double phi_rad = 0.0, dphi_radps = 0.0;
  double normal_force_n[2] = {0.0, 0.0};  ///< support-force estimate per wheel [left, right]
  bool on_ground[2] = {true, true};       ///< off-ground detectors
};

/// The lumped command of one cycle: per side T/2, Tp/2, F/2 (the runtime's per-side path).
struct JumpCommand {
  double wheel_torque_nm = 0.0;  ///< T
  double hip_torque_nm = 0.0;    ///< Tp
  double leg_force_n = 0.0;      ///< F
  JumpPhase phase = JumpPhase::kIdle;
};

/// Event times (monotonic, s; NaN until they happened) and the plan time at each.
struct JumpEvents {
  double start_s = 0.0;
  double lift_off_s = 0.0;    ///< first cycle below the threshold of the accepted lift-off
  double touch_down_s = 0.0;  ///< first cycle above the threshold of the accepted touch-down
  double done_s = 0.0;
  bool lifted_off = false, touched_down = false;
};

class JumpExecutor {
 public:
  JumpExecutor() = default;
  /// Takes a designed tracking (must be ok) and the thresholds; throws common::ConfigError.
  /// Without a model there is no flight estimate (touch-down from the support force alone).
  void Load(planner::JumpTracking tracking, const JumpExecutorConfig& config);
  /// The same with the plan's model: the flight estimate (FlightEstimate) gates the touch-down.
  void Load(planner::JumpTracking tracking, const JumpExecutorConfig& config,
            const planner::PlanarModel& model);
  [[nodiscard]] bool loaded() const noexcept { return loaded_; }
  [[nodiscard]] const planner::JumpTracking& tracking() const noexcept { return tracking_; }
  [[nodiscard]] const JumpExecutorConfig& config() const noexcept { return config_; }

  /// Begins the push at now_s from the measured state (anchors x). No-op when not loaded.
  void Start(double now_s, const JumpMeasurement& m) noexcept;
  /// One cycle: event detection, then the command. kIdle / kDone: zero command.
  [[nodiscard]] JumpCommand Step(double now_s, const JumpMeasurement& m) noexcept;
  /// Back to kIdle (the mode was left: fall, safe stop).
  void Cancel() noexcept;

  [[nodiscard]] JumpPhase phase() const noexcept { return phase_; }
  [[nodiscard]] bool done() const noexcept { return phase_ == JumpPhase::kDone; }
  [[nodiscard]] JumpOutcome outcome() const noexcept { return outcome_; }
  [[nodiscard]] const JumpEvents& events() const noexcept { return events_; }
  /// The reference and the measured state of the last Step (planar order).
  [[nodiscard]] const planner::TrackingSample& last_sample() const noexcept { return sample_; }
  [[nodiscard]] const planner::PlanarState& last_state() const noexcept { return state_; }
  /// The flight estimate of the last Step (valid in flight with a model).
  [[nodiscard]] const FlightEstimate& flight_estimate() const noexcept { return flight_; }
  /// Time into the current phase of the last Step [s].
  [[nodiscard]] double phase_time_s() const noexcept { return phase_time_s_; }

 private:
  void Enter(JumpPhase phase, double anchor_s) noexcept;
  void StartFlightEstimate(double now_s, const JumpMeasurement& m) noexcept;
  void UpdateFlightEstimate(double now_s, const JumpMeasurement& m) noexcept;
  [[nodiscard]] planner::PlanarState Measured(const JumpMeasurement& m) const noexcept;
  /// The measured entries of `s` (all but z, dz) from `m`, in the plan's x frame.
  void SetMeasured(const JumpMeasurement& m, planner::PlanarState* s) const noexcept;

  planner::JumpTracking tracking_;
  JumpExecutorConfig config_;
  bool loaded_ = false;
  JumpPhase phase_ = JumpPhase::kIdle;
  JumpOutcome outcome_ = JumpOutcome::kNone;
  JumpEvents events_;
  double anchor_s_ = 0.0;  ///< start of the current phase (monotonic)
  double x_offset_m_ = 0.0;
  int below_cycles_ = 0, above_cycles_ = 0;
  double below_since_s_ = 0.0, above_since_s_ = 0.0;
  double phase_time_s_ = 0.0;
  std::optional<planner::PlanarModel> model_;
  FlightEstimate flight_;
  double flight_t0_s_ = 0.0, com_z0_m_ = 0.0, com_dz0_mps_ = 0.0;
  planner::TrackingSample sample_;
  planner::PlanarState state_ = planner::PlanarState::Zero();
};

}  // namespace wheelleg::runtime
