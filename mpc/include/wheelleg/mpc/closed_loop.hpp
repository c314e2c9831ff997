#pragma once
/// @file closed_loop.hpp
/// In-process closed-loop simulation of the wheel-leg robot under the MPC or the LQR: the
/// nonlinear model (dynamics/wheel_leg_model.hpp) integrated by RK4 at the fast-loop step with the
/// input held over each step (zero-order hold), the actuator torque limits applied to every input
/// (saturation), an optional transport delay, and a reference (forward speed command, leg length
/// changing linearly over the run).
///
/// Controllers:
///   kLqr: u = sat(-K(L0) (x - x_ref)) every plant step (the seed's firmware loop).
///   kMpc: one MPC solve every mpc_period_s; between solves the fast loop applies
///         u = sat(u0 + K_mpc (x - x_solve)) (the sensitivity feedback), or, while the last
///         solve fell back, the same LQR law as kLqr (with the reference). Both laws:
///         feedback_law.hpp (LqrLawInput, SensitivityLawInput), used here and by the controller.
/// Solve times are wall-clock times of MpcController::Solve on this machine (the simulation does
/// not wait for them: the solve is treated as instantaneous, the delay models the latency).

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"

namespace wheelleg::mpc {

enum class ControllerKind { kMpc, kLqr };
const char* ToString(ControllerKind kind);

struct ClosedLoopOptions {
  ControllerKind controller = ControllerKind::kMpc;
  double duration_s = 3.0;
  double plant_step_s = 0.001;  ///< RK4 step and fast-loop period
  double mpc_period_s = 0.01;   ///< time between MPC solves (multiple of plant_step_s)
  double delay_s = 0.0;         ///< input transport delay (rounded to plant steps)
  double leg_length_m = std::numeric_limits<double>::quiet_NaN();      ///< NaN: mid range
  double leg_length_end_m = std::numeric_limits<double>::quiet_NaN();  ///< NaN: constant
  MpcReference reference;  ///< x_ref(t) = position_m + speed_mps t
  bool sensitivity_feedback = true;
  double settle_band_rad = 0.02;  ///< |theta|, |phi| inside this band counts as settled
  double fall_angle_rad = 1.2;    ///< |theta| or |phi| beyond this: fallen, the run stops
  bool keep_log = false;
  MpcOptions mpc;  ///< for kMpc (solve_period_s is set to mpc_period_s)
};

struct ClosedLoopSample {
  double t_s = 0.0;
  State x = State::Zero();
  Input u = Input::Zero();  ///< applied (saturated, delayed) torques, N*m
  double leg_length_m = 0.0;
  int mpc_status = -1;  ///< MpcStatus of the last solve (-1 for the LQR)
};

struct SolveTimeStats {
  double median_s = 0.0, p99_s = 0.0, max_s = 0.0;
  static SolveTimeStats From(std::vector<double> times_s);
};

struct ClosedLoopResult {
  bool recovered = false;  ///< never fell, settled, and ended at rest (rates small)
  bool fell = false;
  double max_abs_theta_rad = 0.0;
  double max_abs_pitch_rad = 0.0;
  double settle_time_s = std::numeric_limits<double>::quiet_NaN();  ///< NaN: never settled
  State final_state = State::Zero();
  double mean_speed_last_second_mps = 0.0;
  int solves = 0;
  int fallbacks = 0;
  std::array<int, kNumMpcStatus> fallback_counts{};
  std::vector<double> solve_times_s;
  std::vector<int> iterations;
  std::vector<ClosedLoopSample> log;  ///< every plant step if keep_log
};

/// Runs one closed loop from x0. Throws std::invalid_argument for bad options (non-positive
/// steps, leg length outside the model's range) before simulating.
ClosedLoopResult RunClosedLoop(const dynamics::WheelLegModel& model,
                               const dynamics::WheelLegLimits& limits, const lqr::LqrDesign& design,
                               const State& x0, const ClosedLoopOptions& options);

/// The largest initial leg angle theta0 (other states 0) in [0, theta_max_rad] from which the
/// controller recovers, by bisection to `resolution_rad` (assumes the recovered set of theta0 is
/// an interval containing 0). Returns 0 if even `resolution_rad` is not recovered.
double MaxRecoverableTheta0(const dynamics::WheelLegModel& model,
                            const dynamics::WheelLegLimits& limits, const lqr::LqrDesign& design,
                            const ClosedLoopOptions& options, double theta_max_rad,
                            double resolution_rad);

/// CSV of a log: t_s,theta_rad,dtheta_radps,x_m,dx_mps,phi_rad,dphi_radps,T_nm,Tp_nm,
/// leg_length_m,mpc_status.
std::string ClosedLoopLogCsv(const std::vector<ClosedLoopSample>& log);

}  // namespace wheelleg::mpc
