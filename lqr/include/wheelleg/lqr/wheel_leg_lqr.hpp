#pragma once
/// @file wheel_leg_lqr.hpp
/// LQR design for the wheel-leg model (seed 001 section 4.1.3, `get_k_length`) and its gain
/// schedule K(L0) over the leg-length range: sampled, fitted by a polynomial per entry, and
/// exported for MCU firmware (JSON and a C header of float arrays).
///
/// State order and signs are those of dynamics/wheel_leg_model.hpp; the gain is applied as
/// u = -K(L0) X, u = [T, Tp] (N*m), X = [theta, dtheta, x, dx, phi, dphi].

#include <Eigen/Core>
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/dynamics/wheel_leg_model.hpp"
#include "wheelleg/lqr/riccati.hpp"

namespace wheelleg::lqr {

using WheelLegGain = Eigen::Matrix<double, 2, 6>;

/// Diagonal LQR weights and the schedule settings, from the `lqr:` section of a robot file.
struct LqrDesign {
  Eigen::Matrix<double, 6, 1> q_diag;  ///< state weights, order of WheelLegState
  Eigen::Vector2d r_diag;              ///< input weights [T, Tp]
  double schedule_step_m = 0.005;      ///< K(L0) sample spacing
  int fit_degree = 3;                  ///< polynomial degree of the K(L0) fit
  /// The seed's get_k_length weights: Q = diag(1, 0.07, 10, 5, 300, 0.6), R = diag(20, 1).
  static LqrDesign Seed001();
  /// Reads `q`, `r`, `schedule_step_m`, `fit_degree`; throws common::ConfigError.
  static LqrDesign FromConfig(const common::ConfigSection& section);
};

/// Continuous (dt_s == 0) or discrete (ZOH at dt_s) LQR of the model linearized at leg length L0.
RiccatiResult DesignWheelLegLqr(const dynamics::WheelLegModel& model, double leg_length_m,
                                const LqrDesign& design, double dt_s = 0.0);

struct GainScheduleOptions {
  double step_m = 0.005;
  int degree = 3;
  double dt_s = 0.0;  ///< 0: continuous-time design (as the seed), else discrete at dt_s
};

/// K(L0) sampled over [leg_length_min_m, leg_length_max_m] and fitted per entry:
/// K_ij(L0) = sum_k coeffs[i][j][k] L0^k (k = 0..degree, ascending powers, L0 in metres).
struct GainSchedule {
  std::vector<double> leg_lengths_m;   ///< sample points (both ends included)
  std::vector<WheelLegGain> gains;     ///< exact K at each sample
  std::vector<double> worst_real_eig;  ///< max Re(eig(A - BK)) (continuous) or max |eig| (discrete)
  int degree = 3;
  double dt_s = 0.0;           ///< design sample time (0: continuous-time CARE)
  double loop_period_s = 0.0;  ///< period of the loop that will run it (0: not stated)
  /// coeffs[(i * 6 + j) * (degree + 1) + k].
  std::vector<double> coefficients;
  /// max over entries of max |fit - K| / max |K_ij| over the samples and the mid-points.
  double max_relative_fit_error = 0.0;
  int worst_entry_row = 0, worst_entry_col = 0;

  /// The fitted K at L0 (no allocation).
  [[nodiscard]] WheelLegGain Evaluate(double leg_length_m) const;
};

/// Status of a schedule computation.
struct GainScheduleResult {
  bool ok = false;
  std::string message;  ///< which leg length failed and why
  GainSchedule schedule;
};

GainScheduleResult ComputeGainSchedule(const dynamics::WheelLegModel& model,
                                       const LqrDesign& design, const GainScheduleOptions& options);

/// JSON document of the schedule (robot name, Q, R, range, samples, coefficients, fit error).
std::string GainScheduleToJson(const GainSchedule& schedule, const LqrDesign& design,
                               const std::string& robot_name);
/// A C header (C99, float arrays and an inline evaluation function) for MCU firmware.
std::string GainScheduleToCHeader(const GainSchedule& schedule, const LqrDesign& design,
                                  const std::string& robot_name);

}  // namespace wheelleg::lqr
