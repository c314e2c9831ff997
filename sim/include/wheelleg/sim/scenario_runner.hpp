#pragma once
/// @file scenario_runner.hpp
/// Runs a Scenario (scenario.hpp) in the software-in-the-loop rig: the MuJoCo plant (generated
/// from the robot file, or an external MJCF) with the scenario's bumps, the SilBridge (motor
/// emulators on the virtual CAN bus, SimImu), one drivers::MotorBus per configured bus, a
/// ScenarioOperatorSource with the scenario's commands, a runtime::LogWriter, and the
/// controller under test (the onboard runtime, through SilController) in every CAN cycle step
/// between the bridge's BeginStep and EndStep. Headless and as fast as the machine allows.
///
/// The MPC in simulated time. The runtime's MPC runs in its own thread on the robot; here it is
/// called synchronously and deterministically: every MpcSchedule::period_s the runner takes the
/// loop's latest MpcRequest (SilController::mpc_requests()), solves it (MpcSchedule::solve, i.e.
/// runtime::MpcWorker::SolveOnce) and publishes the plan into SilController::mpc_plans() in the
/// first cycle at or after request.stamp_ns + latency_s: the loop sees the plan exactly as late
/// as a solver thread finishing within latency_s would deliver it, whatever the wall time.
///
/// Operator script: ScenarioOperatorSource (below): each time command at its time, each
/// position-triggered command when the axle (truth) reaches its position, a heartbeat between.
///
/// What is measured (ScenarioResult): the ground truth per cycle (plant, not the estimator), the
/// runtime's CycleRecord (mode, MPC status), the torques the plant got, the loop closure, MuJoCo's
/// status (any warning fails the run), the wall time of each controller Step (an "overrun" is a
/// Step longer than the CAN cycle period on this machine) and of each MPC solve, and the
/// realtime factor = simulated time / wall time of the loop (frame callbacks excluded).
/// Success criteria: EvaluateScenario (pure; tests feed it synthetic samples).

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "wheelleg/drivers/imu.hpp"
#include "wheelleg/drivers/motor_bus.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/cycle_log.hpp"
#include "wheelleg/runtime/mode_machine.hpp"
#include "wheelleg/runtime/mpc_link.hpp"
#include "wheelleg/runtime/operator_command.hpp"
#include "wheelleg/runtime/spsc_queue.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"
#include "wheelleg/sim/scenario.hpp"
#include "wheelleg/sim/sil_bridge.hpp"

namespace wheelleg::sim {

/// What the controller gets: the same interfaces as on the robot (runtime::RuntimeIo).
struct SilIo {
  std::vector<drivers::MotorBus*> buses;  ///< one per can.buses entry, in that order
  drivers::Imu* imu = nullptr;
  runtime::OperatorSource* operator_source = nullptr;
  runtime::LogWriter* log = nullptr;  ///< nullptr when the run writes no log
};

/// What the controller planned for the scenario's `planner:` jump (NaN: nothing planned).
struct PlannedJump {
  double com_rise_m = std::numeric_limits<double>::quiet_NaN();  ///< CoM apex above the start CoM
  /// Axle x of the touch-down (the first landing node) relative to the plan's start [m].
  double touch_down_dx_m = std::numeric_limits<double>::quiet_NaN();
  double wheel_radius_m = std::numeric_limits<double>::quiet_NaN();  ///< for the landed height
  /// The plan's wheel clearance over the obstacle (JumpPlan::clearance_m; NaN: no obstacle).
  double clearance_m = std::numeric_limits<double>::quiet_NaN();
};

/// The controller under test. Step() runs one control cycle at the bridge clock now_ns: it reads
/// the IMU and buses, decides, sets the torques and cycles every bus with cycle_deadline_ns
/// (runtime::Runtime::Step). It must not allocate, block or throw.
class SilController {
 public:
  virtual ~SilController() = default;
  virtual const runtime::CycleRecord& Step(std::int64_t now_ns,
                                           std::int64_t cycle_deadline_ns) noexcept = 0;
  /// The MPC link; nullptr when the controller has no MPC.
  virtual runtime::Mailbox<runtime::MpcRequest>* mpc_requests() noexcept { return nullptr; }
  virtual runtime::Mailbox<runtime::MpcPlan>* mpc_plans() noexcept { return nullptr; }
  /// Adds the controller's own counters to the result at the end of the run (fallbacks as the
  /// controller counted them, ...).
  virtual void Report(struct ScenarioResult* /*result*/) const {}
  /// Before the first Step (configuration time): what the scenario needs beyond the robot, e.g.
  /// its `planner:` jump. Throws common::ConfigError. Default: a controller without a planner
  /// refuses a scenario with one.
  virtual void Prepare(const Scenario& scenario);
  /// The jump loaded by Prepare (NaN fields: none).
  [[nodiscard]] virtual PlannedJump Planned() const { return {}; }
};

/// Makes the controller for one run (called once, after the rig is built).
using ControllerFactory =
    std::function<std::unique_ptr<SilController>(const robot::RobotConfig&, const SilIo&)>;

/// One MPC solve in simulated time (runtime::MpcWorker::SolveOnce).
using MpcSolveFunction =
    std::function<runtime::MpcPlan(const runtime::MpcRequest&, std::int64_t now_ns)>;

struct MpcSchedule {
  MpcSolveFunction solve;   ///< empty: requests are not served
  double period_s = 0.01;   ///< a solve every period (the MPC thread's rate)
  double latency_s = 0.01;  ///< plan available this long after its request's sampling instant
};

/// One frame callback (rendering): the plant after Step1 at simulated time t_s.
using FrameCallback = std::function<void(const MujocoPlant& plant, double t_s)>;

struct ScenarioRunOptions {
  std::string model_path;  ///< external MJCF (naming convention of mjcf_model.hpp); "": generated
  SimModelOptions model;   ///< options of the generated model
  SilBridgeOptions bridge;
  /// Before the controller's first Step: configure and enable every motor on every bus (the
  /// preflight of `wheelleg run` on the robot) over 50 plant steps; the controller then starts
  /// at t = 0.05 s. A motor that does not come up is a failed run (criterion bring_up).
  bool bring_up = true;
  std::string log_path;        ///< the runtime's binary cycle log; "": none
  std::string truth_csv_path;  ///< ground truth + commands per cycle (CSV); "": none
  MpcSchedule mpc;
  double heartbeat_s = 0.05;         ///< operator script heartbeat
  std::ostream* progress = nullptr;  ///< a line per simulated second (nullptr: quiet)
  std::string progress_label;        ///< prefix of the progress lines
  double frame_period_s = 0.0;       ///< > 0: on_frame every period (from t = 0)
  FrameCallback on_frame;
};

/// The monitored values of one control cycle (ground truth of the plant unless stated).
struct ScenarioSample {
  double t_s = 0.0;
  double pitch_rad = 0.0;  ///< phi, > 0 nose up
  double x_m = 0.0;
  double dx_mps = 0.0;
  double yaw_rad = 0.0;        ///< unwrapped
  double leg_length_m = 0.0;   ///< mean of the legs
  double cmd_speed_mps = 0.0;  ///< what the script commands at t_s
  double cmd_leg_length_m = 0.0;
  runtime::Mode mode = runtime::Mode::kIdle;  ///< the runtime's (CycleRecord::mode)
  double torque_abs_max_nm = 0.0;             ///< largest |torque| the plant got, any joint
  double torque_sq_sum_nm2 = 0.0;             ///< sum of the squared torques of the six joints
  double com_height_m = 0.0;                  ///< whole-robot CoM above the ground (truth)
  double floor_force_n = 0.0;  ///< total ground (floor + terrain) contact normal force (truth)
  double axle_height_m = 0.0;  ///< mean axle height above z = 0 (truth)
  /// Normal force of the contacts with the task's bar geom (bump_task_bar; 0 without one) [N].
  double bar_force_n = 0.0;
};

struct CriterionResult {
  std::string name;    ///< the criterion's key in `success:` (or loop_closure, mujoco)
  double value = 0.0;  ///< what was measured (NaN: could not be measured)
  double limit = 0.0;
  bool pass = false;
  std::string detail;  ///< "max |pitch| 0.41 rad > 0.35 rad", ...
};

struct PushOutcome {
  std::string name;
  double at_s = 0.0;
  double impulse_ns = 0.0;
  bool recovered = false;  ///< not fallen and settled before the next push (or the end)
  double settle_s = 0.0;   ///< settle time after it (NaN if not settled)
};

// One per run, fields grouped by meaning: its padding does not matter.
struct ScenarioResult {  // NOLINT(clang-analyzer-optin.performance.Padding)
  std::string scenario;
  bool success = false;
  std::vector<CriterionResult> criteria;
  std::string failure;  ///< the first failed criterion's detail ("" on success)
  std::vector<PushOutcome> pushes;
  double largest_push_recovered_ns = 0.0;  ///< 0 when none (or no pushes)

  double simulated_s = 0.0;
  double wall_s = 0.0;
  double sim_realtime_factor = 0.0;
  std::uint64_t cycles = 0;
  runtime::Mode final_mode = runtime::Mode::kIdle;
  double max_abs_pitch_rad = 0.0;  ///< over [check_from_s, end]
  double settle_time_s = 0.0;      ///< after the last event; NaN: never settled
  double loop_closure_max_m = 0.0;
  SimStatus sim_status = SimStatus::kOk;
  std::string sim_message;
  double rms_speed_error_mps = 0.0;  ///< |dx - v_cmd| RMS over the whole run
  double max_speed_error_mps = 0.0;  ///< over the criterion's window (or the whole run)
  double rms_torque_nm = 0.0;        ///< sqrt(mean over cycles of sum of squared torques / 6)
  double max_torque_nm = 0.0;
  double travel_m = 0.0;
  double yaw_change_rad = 0.0;
  double final_leg_length_m = 0.0;
  // Controller timing and MPC.
  std::uint64_t overruns = 0;  ///< controller Steps longer than the CAN cycle (wall, this machine)
  double step_wall_max_s = 0.0;
  double step_wall_mean_s = 0.0;
  std::uint64_t mpc_solves = 0;
  std::uint64_t fallbacks = 0;         ///< MPC plans not usable (the loop ran its LQR instead)
  std::uint64_t mpc_stale_cycles = 0;  ///< cycles in MPC mode without a fresh usable plan
  std::uint64_t mpc_cycles = 0;        ///< cycles run on an MPC plan
  std::uint64_t clamped_cycles = 0;    ///< cycles with a joint torque at its motor limit
  double max_switch_jump_nm = 0.0;     ///< largest input jump at an LQR <-> MPC switch
  double mpc_solve_wall_max_s = 0.0;
  double mpc_solve_wall_mean_s = 0.0;
  std::uint64_t log_records = 0;
  std::uint64_t log_dropped = 0;
  // Jump (scenarios with planner:; NaN otherwise). Truth lift-off: the floor force 0 for 20 ms.
  double jump_planned_rise_m = std::numeric_limits<double>::quiet_NaN();
  double jump_executed_rise_m = std::numeric_limits<double>::quiet_NaN();
  double jump_lift_off_s = std::numeric_limits<double>::quiet_NaN();
  double jump_touch_down_s = std::numeric_limits<double>::quiet_NaN();
  double jump_balanced_after_s = std::numeric_limits<double>::quiet_NaN();
  double jump_landing_x_error_m = std::numeric_limits<double>::quiet_NaN();  ///< truth - plan
  double jump_final_axle_height_m = std::numeric_limits<double>::quiet_NaN();
  double jump_peak_torque_nm = std::numeric_limits<double>::quiet_NaN();  ///< any joint, in kJump
  /// Bar tasks: the wheel's smallest clearance over the bar after the request (truth: distance of
  /// the axle to the bar's box in x-z minus the wheel radius) [m], the plan's (PlannedJump), and
  /// the largest contact force of the robot on the bar [N].
  double jump_bar_clearance_m = std::numeric_limits<double>::quiet_NaN();
  double jump_planned_clearance_m = std::numeric_limits<double>::quiet_NaN();
  double jump_bar_force_max_n = std::numeric_limits<double>::quiet_NaN();
};

/// The criteria of `scenario` on the monitored samples of a run (pure: no simulation).
/// `loop_closure_max_m` and `sim_status`/`sim_message` add the always-checked criteria.
ScenarioResult EvaluateScenario(const Scenario& scenario,
                                const std::vector<ScenarioSample>& samples,
                                double loop_closure_max_m, SimStatus sim_status,
                                const std::string& sim_message, const PlannedJump& planned = {});

/// Settle time: the first t >= t_ref from which |pitch| <= pitch_tol and |dx - cmd| <= speed_tol
/// hold in every sample up to t_end, measured from t_ref, provided they hold for at least hold_s
/// before t_end; NaN otherwise. Samples are in time order.
double SettleTime(const std::vector<ScenarioSample>& samples, double t_ref, double t_end,
                  double pitch_tol_rad, double speed_tol_mps, double hold_s);

/// Builds the rig, runs the scenario to its duration (or the first plant error) and evaluates
/// it. Throws common::ConfigError for a bad model file, an unreachable start pose, a bump on an
/// external model without </worldbody>, or a log file that cannot be created.
ScenarioResult RunScenario(const robot::RobotConfig& robot, const Scenario& scenario,
                           const ControllerFactory& make_controller,
                           const ScenarioRunOptions& options = {});

/// The operator of a scenario run (runtime::OperatorSource): the scenario's time commands each at
/// its time, its position-triggered commands (ScenarioCommand::at_x_m) in the first cycle the
/// axle reaches their position (Observe, called by the runner with the truth before each
/// controller Step), and between them a heartbeat every heartbeat_s repeating the current values
/// (the runtime treats an old command as stale and stops). Deadman held unless a command releases
/// it. A command changes only the values it names. Poll, Observe and values() allocate nothing.
class ScenarioOperatorSource final : public runtime::OperatorSource {
 public:
  ScenarioOperatorSource(const Scenario& scenario, double start_leg_length_m, double heartbeat_s);
  /// The axle's world x (truth) at the coming cycle: fires the position-triggered commands.
  void Observe(double now_s, double axle_x_m) noexcept;
  [[nodiscard]] bool Poll(double now_s, runtime::OperatorCommand* command) noexcept override;
  /// The current values (what the script commands now).
  [[nodiscard]] const runtime::OperatorCommand& values() const noexcept { return current_; }
  /// Time the position-triggered command `i` (in Scenario::commands order) fired; NaN: not yet.
  [[nodiscard]] double fired_at_s(std::size_t i) const noexcept { return fired_s_[i]; }

 private:
  void Apply(const ScenarioCommand& c, double stamp_s) noexcept;
  const Scenario* sc_;
  double heartbeat_s_;
  runtime::OperatorCommand current_;
  std::size_t next_time_ = 0;
  double next_beat_s_ = 0.0;
  bool any_ = false;  ///< something new since the last Poll
  runtime::ModeRequest request_ = runtime::ModeRequest::kNone;
  bool estop_ = false;
  std::uint32_t sequence_ = 0;
  std::vector<double> fired_s_;  ///< per command (time commands: unused)
};

}  // namespace wheelleg::sim
