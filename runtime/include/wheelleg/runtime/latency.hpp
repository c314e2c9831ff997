#pragma once
/// @file latency.hpp
/// Stability of the balance loop AS THE RUNTIME BUILDS IT (runtime.hpp), for the delay-margin
/// requirement of issue 9. Configuration/analysis time only (allocates; never throws).
///
/// The plant dx/dt = A x + B u is sampled every period T. At cycle k the runtime reads the state
/// of `measurement_age_periods` cycles before (the feedback of the previous bus cycle: 1),
/// predicts it forward over `predict_periods` with the same ZOH model and the inputs it applied
///     x_hat[k] = Ad^P y[k] + sum_{j=1..P} Ad^(P-j) Bd u[k-j],   y[k] = x[k - D],
/// and applies u[k] = -K x_hat[k], which reaches the plant after a further transport delay
/// extra_delay_s (0 for the nominal loop; the delay margin is the largest such extra delay with
/// the loop still stable). With D = P the nominal loop equals the undelayed DARE loop.
/// The sensing-to-command latency of the loop as built is D T + extra_delay_s.

#include <Eigen/Core>

namespace wheelleg::runtime {

/// Spectral radius of the lifted closed loop (+inf on bad input: sizes, non-finite values,
/// negative counts or delay).
double CompensatedLoopSpectralRadius(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                     const Eigen::MatrixXd& k, double period_s,
                                     int measurement_age_periods, int predict_periods,
                                     double extra_delay_s);

struct CompensatedLoopMargin {
  double spectral_radius = 0.0;  ///< nominal loop (extra delay 0)
  /// Largest extra transport delay [s] beyond D T with the loop stable (to 1e-3 T); 0 if unstable
  /// at 0, max_extra_delay_s if still stable there (capped).
  double extra_delay_margin_s = 0.0;
  bool capped = false;
  /// Total sensing-to-command latency the loop tolerates: D T + extra_delay_margin_s [s].
  double total_latency_margin_s = 0.0;
};

CompensatedLoopMargin CompensatedLoopMarginOf(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                              const Eigen::MatrixXd& k, double period_s,
                                              int measurement_age_periods, int predict_periods,
                                              double max_extra_delay_s);

}  // namespace wheelleg::runtime
