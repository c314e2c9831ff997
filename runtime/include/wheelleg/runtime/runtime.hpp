#pragma once
/// @file runtime.hpp
/// The onboard controller's brain: what one control cycle does (issue 9). The fixed-rate thread
/// (RealtimeLoop), the MPC thread (MpcWorker) and `wheelleg run` are built around this class.
///
/// One Step(now_ns, deadline_ns):
///   1. poll the IMU; read every motor's state as left by the previous Cycle() (one sampling
///      instant: the feedback of one bus cycle, up to one loop period old);
///   2. estimate (estimation/): attitude (the REP-103 owner, phi = -pitch), each leg from its
///      motors (kinematics/), support force and contact per wheel, the body-velocity Kalman
///      filter on the wheels + IMU acceleration, the axle state of the lumped model on the MEAN
///      of the two legs; then predict that state forward over the feedback age with the model
///      (latency compensation, control.latency_compensation_periods);
///   3. poll the operator, step the ModeMachine (faults: stale motor/IMU/operator data, motor in
///      error, non-finite values, E-stop, deadman; falls; completion flags);
///   4. compute the commands of the mode's output policy (control, zero torque, damping,
///      disabled) and send them with SetTorque; publish an MpcRequest, take the latest MpcPlan;
///   5. Cycle() every bus with cycle_deadline_ns; fill and log the CycleRecord.
///
/// Control law (docs/runtime.md section 8): lumped balance u = [T, Tp] by LqrLawInput(K(L0)) on
/// the DARE schedule at the loop period, or SensitivityLawInput(u0, K_mpc, x, x0) of a fresh MPC
/// plan (blended over control.mpc_blend_s at every switch); per side the wheel torque is T/2 -+
/// the yaw term (REP-103: yaw rate > 0 left, so the right wheel pushes forward to turn left), the
/// leg torque Tp/2 -+ the anti-split PD on theta_left - theta_right, the leg force F = gravity
/// feed-forward + leg-length PD -+ the roll term; VMC: (T1, T2) = J^T (F, Tp); every joint torque
/// clamped to its motor's torque_limit_nm and the VMC pair scaled together.
///
/// Signs: joint sense everywhere (MotorBus states and SetTorque are in joint sense through
/// drivers' joint_units; RobotConfig::motor(side, joint) says which motor drives which joint).
/// No other sign is applied here.
///
/// Real time: Step, DisableAll and the accessors are noexcept, allocate nothing and take no lock.

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "wheelleg/drivers/imu.hpp"
#include "wheelleg/drivers/motor_bus.hpp"
#include "wheelleg/dynamics/wheel_leg_model.hpp"
#include "wheelleg/estimation/attitude.hpp"
#include "wheelleg/estimation/body_velocity_filter.hpp"
#include "wheelleg/estimation/leg_estimate.hpp"
#include "wheelleg/estimation/support_force.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/cycle_log.hpp"
#include "wheelleg/runtime/jump_executor.hpp"
#include "wheelleg/runtime/mode_machine.hpp"
#include "wheelleg/runtime/mpc_link.hpp"
#include "wheelleg/runtime/operator_command.hpp"
#include "wheelleg/runtime/recover.hpp"
#include "wheelleg/runtime/spsc_queue.hpp"

namespace wheelleg::runtime {

struct RuntimeIo {                        // not owned; all outlive the Runtime
  std::vector<drivers::MotorBus*> buses;  // one per robot.can.buses entry (SocketCAN or SIL ports)
  drivers::Imu* imu = nullptr;
  OperatorSource* operator_source = nullptr;
  LogWriter* log = nullptr;  // optional: one CycleRecord per Step
};

/// The runtime's LQR design: lqr: (step, fit degree, weights), the weights replaced by
/// control.balance_weights when the robot file gives them.
[[nodiscard]] lqr::LqrDesign BalanceDesign(const robot::RobotConfig& robot);
/// The runtime's K(L0) schedule: DARE at the loop period over the model's leg range with
/// BalanceDesign (`wheelleg check` reports the same design with the lqr: weights). Allocates.
[[nodiscard]] lqr::GainScheduleResult DesignBalanceSchedule(const robot::RobotConfig& robot);

/// The estimation's IMU input from a driver sample: the one conversion (both REP-103: attitude
/// [roll, pitch, yaw], body rates and specific force in x forward, y left, z up). The estimate and
/// the cycle log's imu_* fields both read it.
[[nodiscard]] estimation::ImuSample ToEstimationImu(const drivers::ImuSample& sample) noexcept;

/// Which balance law produced this cycle's lumped input.
enum class BalanceSource : std::uint8_t { kNone, kLqr, kMpc, kBlend };

/// One cycle's estimate (model conventions, dynamics/wheel_leg_model.hpp).
struct RuntimeEstimate {
  estimation::BodyAttitude attitude;
  std::array<estimation::LegEstimate, 2> legs{};  ///< [0] left, [1] right
  std::array<estimation::SupportForce, 2> support{};
  std::array<bool, 2> on_ground{true, true};
  mpc::State x = mpc::State::Zero();            ///< lumped state at the sampling instant
  mpc::State x_predicted = mpc::State::Zero();  ///< forward over the feedback age: the laws' x
  double leg_length_m = 0.0;                    ///< mean L0
  double leg_length_rate_mps = 0.0;
  double hip_position_m = 0.0;
  double hip_speed_mps = 0.0;
  double wheel_speed_mps = 0.0;  ///< odometry (mean of the legs on the ground)
  estimation::EstimationStatus filter_status = estimation::EstimationStatus::kPredictOnly;
  bool valid = false;  ///< every input finite and both legs' kinematics solved
};

/// The commands of one cycle in joint sense [N*m], indexed [side][robot::LegJoint].
using JointTorqueArray = std::array<std::array<double, 3>, 2>;

struct RuntimeCounters {
  std::uint64_t cycles = 0;
  std::uint64_t mpc_requests = 0;
  std::uint64_t mpc_plans_taken = 0;
  std::uint64_t mpc_plans_unusable = 0;  ///< plans taken whose solve failed (LQR used)
  std::uint64_t mpc_stale_cycles = 0;    ///< cycles in mpc mode without a fresh usable plan
  std::uint64_t mpc_cycles = 0;          ///< cycles run on an MPC plan (incl. blends)
  std::uint64_t invalid_estimates = 0;
  std::uint64_t clamped_commands = 0;  ///< cycles with a joint torque at its motor limit
  std::uint64_t cycle_errors = 0;      ///< bus Cycle() reports not kOk
};

// One instance per process, members grouped by role: its padding does not matter.
class Runtime {  // NOLINT(clang-analyzer-optin.performance.Padding)
 public:
  /// Throws common::ConfigError naming the problem: a bus of robot.can missing from io.buses (or
  /// in another order), a motor of `legs:` not on its bus, no IMU, no operator source, a gain
  /// schedule that cannot be designed.
  Runtime(const robot::RobotConfig& robot, const RuntimeIo& io);

  /// One control cycle at monotonic time now_ns (the transport clock); see the file comment.
  const CycleRecord& Step(std::int64_t now_ns, std::int64_t cycle_deadline_ns) noexcept;
  /// Every motor disabled (signal/exit path): Deactivate on every bus, sends the disable frames.
  /// Latched: later Steps still read, estimate and log, but command nothing and never re-enable a
  /// motor (whatever the mode).
  void DisableAll() noexcept;
  [[nodiscard]] bool shut_down() const noexcept { return shut_down_; }

  /// Jump mode (docs/runtime.md "Jump mode", jump_executor.hpp): designs the time-varying LQR
  /// along `plan` (planner/tracking.hpp, weights TrackingWeights::ForRobot with the plan's largest
  /// |F|) and loads it; from then on ModeInputs::planner_available is true and a jump request in
  /// balance executes it. Uses only the plan's time_s, phase, phase_index, states and inputs.
  /// Configuration time (allocates): call before the loop starts, never while in kJump. Throws
  /// common::ConfigError naming what is wrong with the plan (the runtime is unchanged then).
  void LoadJumpPlan(const planner::JumpPlan& plan);
  void LoadJumpPlan(const planner::JumpPlan& plan, const planner::TrackingWeights& weights,
                    const JumpExecutorConfig& config);
  /// The default event thresholds: lift-off below 25 %, touch-down above 50 % of the static load
  /// of both wheels (as the off-ground detectors' per-wheel thresholds).
  [[nodiscard]] JumpExecutorConfig DefaultJumpConfig() const;
  [[nodiscard]] const JumpExecutor& jump() const noexcept { return jump_; }
  /// The lumped jump command of the last Step in kJump.
  [[nodiscard]] const JumpCommand& jump_command() const noexcept { return jump_cmd_; }

  /// Recover mode's self-righting (recover.hpp, docs/runtime.md section 18): pose, phase, status.
  [[nodiscard]] const RecoverController& recover() const noexcept { return recover_; }

  Mailbox<MpcRequest>& mpc_requests() noexcept { return mpc_requests_; }  ///< loop -> MPC thread
  Mailbox<MpcPlan>& mpc_plans() noexcept { return mpc_plans_; }           ///< MPC thread -> loop

  [[nodiscard]] const ModeMachine& modes() const noexcept { return modes_; }
  [[nodiscard]] const RuntimeEstimate& estimate() const noexcept { return estimate_; }
  [[nodiscard]] const RuntimeCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const CycleRecord& last_record() const noexcept { return record_; }
  [[nodiscard]] const robot::RobotConfig& robot() const noexcept { return robot_; }
  [[nodiscard]] const robot::ControlConfig& control() const noexcept { return robot_.control; }
  [[nodiscard]] const lqr::GainSchedule& gain_schedule() const noexcept { return schedule_; }
  [[nodiscard]] const dynamics::WheelLegModel& model() const noexcept { return model_; }
  [[nodiscard]] const kinematics::FiveBar& five_bar() const noexcept { return five_bar_; }
  /// The joint torques commanded in the last Step [N*m], joint sense, after clamping.
  [[nodiscard]] const JointTorqueArray& commands() const noexcept { return commands_; }
  /// The lumped input [T, Tp] of the last Step (after saturation) and the law that made it.
  [[nodiscard]] const mpc::Input& lumped_input() const noexcept { return u_; }
  [[nodiscard]] BalanceSource balance_source() const noexcept { return source_; }
  /// The two laws' inputs of the last balance cycle (the MPC one: NaN when no plan was in use).
  [[nodiscard]] const mpc::Input& lqr_input() const noexcept { return u_lqr_; }
  [[nodiscard]] const mpc::Input& mpc_input() const noexcept { return u_mpc_; }
  /// Blend weight of the MPC law in the last cycle (0: LQR only, 1: MPC only).
  [[nodiscard]] double mpc_blend() const noexcept { return blend_; }
  /// The reference given to both laws in the last Step.
  [[nodiscard]] const mpc::MpcReference& reference() const noexcept { return reference_; }
  [[nodiscard]] double leg_length_reference_m() const noexcept { return leg_ref_m_; }
  /// Largest |u - u_previous| of any cycle that switched law (LQR <-> MPC, incl. blends) [N*m]
  /// per input (T, Tp), and the bound the blend guarantees for a switch (docs/runtime.md).
  [[nodiscard]] const mpc::Input& max_switch_jump() const noexcept { return max_switch_jump_; }

  /// The lumped state predicted `periods` loop periods ahead from x with the input u held
  /// (ZOH model at the current leg length, interpolated between schedule samples).
  [[nodiscard]] mpc::State Predict(const mpc::State& x, const mpc::Input& u,
                                   double leg_length_m) const noexcept;

 private:
  struct MotorRef {
    std::size_t bus = 0;
    std::size_t motor = 0;
  };
  bool ReadAndEstimate(std::int64_t now_ns) noexcept;
  void StepModes(double now_s) noexcept;
  void ComputeControl(double now_s) noexcept;
  void ComputeBalance(double now_s) noexcept;
  void ComputeDamping(bool zero) noexcept;
  /// kRecover: the RecoverController's joint torques, damping, or the balance law (kCatch).
  void ComputeRecover(double now_s) noexcept;
  [[nodiscard]] RecoverInput RecoverInputNow(double now_s) const noexcept;
  /// kJump: the executor's command into u_ (and jump_cmd_); true while it commands (false once
  /// done: the balance law runs this cycle, references reset to where the robot landed).
  bool ComputeJump(double now_s) noexcept;
  [[nodiscard]] JumpMeasurement JumpMeasurementNow() const noexcept;
  void SendCommands(std::int64_t now_ns) noexcept;
  void UpdateReferences(double now_s) noexcept;
  /// The references from where the robot is (one place for stand-up, recover and the end of a
  /// jump): position at the estimated x, speed (and its slewed reference) speed_mps, the leg
  /// reference from the measured length (even below the operating range: it slews). Without a
  /// valid estimate: x = 0 and the stand length.
  void ResetReferencesToEstimate(double speed_mps) noexcept;
  void FillRecord(std::int64_t now_ns) noexcept;
  void ApplyEnablePolicy(OutputPolicy policy) noexcept;
  [[nodiscard]] const drivers::MotorState& State(int side, robot::LegJoint j) const noexcept;

  robot::RobotConfig robot_;
  RuntimeIo io_;
  dynamics::WheelLegModel model_;
  kinematics::FiveBar five_bar_;
  lqr::GainSchedule schedule_;
  // Discrete model (ZOH at the loop period) at the schedule's leg lengths, for the predictor.
  std::vector<dynamics::WheelLegStateMatrix> ad_;
  std::vector<dynamics::WheelLegInputMatrix> bd_;
  estimation::WheelStatorLink stator_ = estimation::WheelStatorLink::kLink2;
  estimation::BodyVelocityFilter velocity_;
  std::array<estimation::SupportForceEstimator, 2> support_;
  std::array<estimation::ContactDetector, 2> contact_;
  ModeMachine modes_;
  Mailbox<MpcRequest> mpc_requests_;
  Mailbox<MpcPlan> mpc_plans_;
  std::array<std::array<MotorRef, 3>, 2> refs_{};

  // Per-cycle state.
  std::uint64_t cycle_ = 0;
  std::int64_t last_now_ns_ = 0;
  bool have_last_ = false;
  double dt_s_ = 0.0;
  RuntimeEstimate estimate_;
  OperatorCommand command_;
  double operator_age_s_ = 1e300;
  double motor_age_s_ = 0.0;
  double imu_age_s_ = 0.0;
  bool motor_error_ = false;
  bool non_finite_ = false;
  double fall_phi_rad_ = 0.0;  ///< raw -pitch / roll for the fall check when the estimate failed
  double fall_roll_rad_ = 0.0;
  bool filter_primed_ = false;
  drivers::ImuSample imu_snapshot_;  ///< taken right after the previous Cycle()
  bool have_imu_snapshot_ = false;
  mpc::MpcStatus last_plan_status_ = mpc::MpcStatus::kNotConverged;
  double last_solve_time_s_ = 0.0;
  Mode prev_mode_ = Mode::kIdle;
  OutputPolicy applied_policy_ = OutputPolicy::kControl;
  bool policy_applied_ = false;
  bool shut_down_ = false;  ///< DisableAll() was called
  // References.
  mpc::MpcReference reference_;
  double speed_ref_mps_ = 0.0;
  double yaw_rate_ref_radps_ = 0.0;
  double leg_ref_m_ = 0.0;
  double leg_target_m_ = 0.0;
  double stand_settled_s_ = 0.0;
  // Balance law state.
  MpcPlan plan_;
  MpcPlan plan_prev_;         ///< the plan before plan_, fading out
  double plan_weight_ = 1.0;  ///< weight of plan_ against plan_prev_
  bool have_plan_ = false;
  BalanceSource source_ = BalanceSource::kNone;
  BalanceSource prev_source_ = BalanceSource::kNone;
  double blend_ = 0.0;  ///< 0 LQR, 1 MPC
  mpc::Input u_ = mpc::Input::Zero();
  mpc::Input u_prev_ = mpc::Input::Zero();
  mpc::Input u_prev2_ = mpc::Input::Zero();
  mpc::State x_prev_ = mpc::State::Zero();  ///< the previous sample's lumped estimate
  bool model_prior_ok_ = false;  ///< the previous cycle balanced: x_prev_ predicts this sample
  mpc::Input u_lqr_ = mpc::Input::Zero();
  mpc::Input u_mpc_ = mpc::Input::Constant(std::numeric_limits<double>::quiet_NaN());
  mpc::Input max_switch_jump_ = mpc::Input::Zero();
  JointTorqueArray commands_{};
  // Derived gains.
  double leg_mass_kg_ = 0.0;  ///< mass carried by one leg (half body + quarter legs)
  double leg_kp_ = 0.0, leg_kd_ = 0.0;
  double yaw_gain_ = 0.0, roll_kp_ = 0.0, roll_kd_ = 0.0, damping_ = 0.0;
  RuntimeCounters counters_;
  CycleRecord record_;
  // Recover mode.
  RecoverController recover_;
  // Jump mode.
  JumpExecutor jump_;
  JumpCommand jump_cmd_;
};

}  // namespace wheelleg::runtime
