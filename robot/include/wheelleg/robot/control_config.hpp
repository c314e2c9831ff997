#pragma once
/// @file control_config.hpp
/// The optional `control:` section of a robot file: how the onboard runtime (runtime/runtime.hpp)
/// balances, holds the legs, turns and fails safe. Parsed by the one robot loader (robot owns the
/// file): unknown keys and bad values are a common::ConfigError naming the key. Without the
/// section every value takes its default below; the robot-dependent defaults (marked "derived")
/// are computed from the robot's masses by ResolveControlDefaults.
///
/// Keys (units in the names; docs/runtime.md has the law they enter):
///
///   control:
///     balance: lqr                      # lqr | mpc (MPC plan u0 + K_mpc (x - x0) while fresh)
///     balance_weights: {q: [6], r: [2]}  # the runtime's DARE weights (default: lqr.q, lqr.r)
///     wheel_stator: link2               # link2 | link3 | virtual_leg: the wheel motor's stator
///     latency_compensation_periods: 1   # 0 | 1: predict the state forward over the feedback age
///     leg_length_range_m: [lo, hi]      # operating range of the leg-length command
///     stand_leg_length_m: L             # leg length after stand-up (and when no command)
///     leg_length: {natural_frequency_radps: 30, damping_ratio: 1.0, max_rate_mps: 0.2}
///     anti_split: {stiffness_ratio: 5.0, damping_ratio: 0.7}
///     yaw: {rate_gain_nm_per_radps: derived, max_rate_radps: 3.0}
///     roll: {stiffness_n_per_rad: derived, damping_n_s_per_rad: derived}
///     speed: {max_mps: 1.0, max_accel_mps2: 1.0, max_position_error_m: 0.3}
///     damping_nm_per_radps: derived     # fallen / safe-stop damping per motor
///     stand_up: {tolerance_m: 0.005, settle_s: 0.3}
///     mpc: {max_age_s: 0.05, blend_s: 0.02, linear_solver: mumps}  # mumps | suitesparse
///     planner: {linear_solver: mumps}  # mumps | suitesparse: the jump planner's (`wheelleg plan`)
///     modes: {fall_pitch_rad, fall_leg_angle_rad, fall_roll_rad, motor_max_age_s, imu_max_age_s,
///             operator_max_age_s, stand_up_timeout_s, recover_timeout_s, zero_torque_s}

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>
#include <string_view>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::robot {

enum class BalanceLaw { kLqr, kMpc };
[[nodiscard]] std::string_view ToString(BalanceLaw law) noexcept;

/// Which five-bar link the wheel motor's stator is fixed to (estimation::WheelStatorLink).
enum class WheelStator { kLink2, kLink3, kVirtualLeg };

/// The mode machine's thresholds (runtime::ModeConfig, same names and defaults).
struct ModeThresholds {
  double fall_pitch_rad = 0.6;
  double fall_leg_angle_rad = 0.9;
  double fall_roll_rad = 1.0;
  double motor_max_age_s = 0.01;
  double imu_max_age_s = 0.01;
  double operator_max_age_s = 0.25;
  double stand_up_timeout_s = 5.0;
  double recover_timeout_s = 10.0;
  double zero_torque_s = 0.2;
};

struct ControlConfig {
  static constexpr double kDerived = std::numeric_limits<double>::quiet_NaN();

  BalanceLaw balance = BalanceLaw::kLqr;
  /// The runtime's balance-gain weights, replacing lqr.q / lqr.r for the loop's K(L0) (the DARE
  /// at the loop period) when given: the lqr: weights of a preset may be tuned for another rate
  /// (docs/runtime.md section 11). The MPC keeps lqr:.
  bool has_balance_weights = false;
  Eigen::Matrix<double, 6, 1> balance_q = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Vector2d balance_r = Eigen::Vector2d::Zero();
  WheelStator wheel_stator = WheelStator::kLink2;
  int latency_compensation_periods = 1;
  /// Operating range of the leg-length command [m] (within dynamics.leg_length_range_m). Default:
  /// derived (the upper 80 % of the model range: the shortest legs reach only small hip angles).
  std::array<double, 2> leg_length_range_m{kDerived, kDerived};
  double stand_leg_length_m = kDerived;  ///< default: middle of the model range
  // Leg length PD per leg on the mass it carries (half the body + a quarter of the legs).
  double leg_natural_frequency_radps = 30.0;
  double leg_damping_ratio = 1.0;
  double leg_max_rate_mps = 0.2;  ///< slew of the leg-length reference
  // Anti-split PD on theta_left - theta_right: stiffness = ratio * (M/2) g L0, damping ratio on
  // the half body's inertia (M/2) L0^2 about the axle.
  double split_stiffness_ratio = 5.0;
  double split_damping_ratio = 0.7;
  double yaw_rate_gain_nm_per_radps = kDerived;  ///< per wheel, on (yaw rate cmd - measured)
  double max_yaw_rate_radps = 3.0;
  double roll_stiffness_n_per_rad = kDerived;  ///< leg-force difference per rad of roll
  double roll_damping_n_s_per_rad = kDerived;
  /// Roll loop gain G = 2 k_r / (k_L D) of the derived roll gains: a steady roll disturbance is
  /// reduced to 1 / (1 + G) of what the legs' length PD alone allows (docs/runtime.md section 9).
  double roll_loop_gain = 4.0;
  /// Wheel centre to wheel centre [m] (roll gains, wheel-agreement check of the velocity
  /// filter). Default: derived 6 R (the SIL's model, sim/mjcf_model.cpp: wheels at +-3 R).
  double track_width_m = kDerived;
  /// Gain of the balance law's axle-speed filter (runtime, docs/runtime.md section 8): dx =
  /// prior + K (odometry - prior), the prior from the lumped model. 1: odometry alone. The
  /// steady-state Kalman gain of a random walk with process noise sigma_q per step and
  /// measurement noise sigma_r solves K^2 / (1 - K) = (sigma_q / sigma_r)^2: 0.3 for sigma_q /
  /// sigma_r = 0.36 (model error 0.25 m/s^2 = 0.5 mm/s per 2 ms step against 1.4 mm/s odometry
  /// noise, measured on the SIL).
  double axle_speed_gain = 0.3;
  double max_speed_mps = 1.0;
  double max_accel_mps2 = 1.0;             ///< slew of the speed reference
  double max_position_error_m = 0.3;       ///< position reference dragged to within this of x
  double damping_nm_per_radps = kDerived;  ///< fallen / safe-stop damping, every motor
  double stand_up_tolerance_m = 0.005;
  double stand_up_settle_s = 0.3;
  double mpc_max_age_s = 0.05;  ///< a plan older than this (from its sampling instant) is stale
  double mpc_blend_s = 0.02;    ///< LQR <-> MPC switching blend time
  /// Ipopt's linear solver for the MPC: "mumps" | "suitesparse" (optim::ParseLinearSolver's
  /// spelling; `wheelleg mpc --linear-solver` overrides it).
  std::string mpc_linear_solver = "mumps";
  /// Ipopt's linear solver for the offline jump planner (`wheelleg plan`; its --linear-solver
  /// overrides it): "mumps" | "suitesparse". MUMPS by default: it is faster on the planner's
  /// larger KKT systems (docs/bench.md, "planner").
  std::string planner_linear_solver = "mumps";
  ModeThresholds modes;
};

/// Parses a `control:` section (throws common::ConfigError naming the key). Values that must
/// agree with the rest of the file (leg lengths within dynamics.leg_length_range_m) are checked
/// against `dynamics`.
[[nodiscard]] ControlConfig ControlConfigFromSection(const common::ConfigSection& section,
                                                     const dynamics::WheelLegParams& dynamics);

/// Fills every kDerived value from the robot's masses and leg range (documented in
/// docs/runtime.md): yaw 0.02 (M/2 + mw/2) R^2 / R per rad/s ... see the .cpp.
void ResolveControlDefaults(const dynamics::WheelLegParams& dynamics, ControlConfig* config);

}  // namespace wheelleg::robot
