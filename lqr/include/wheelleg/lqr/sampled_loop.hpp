#pragma once
/// @file sampled_loop.hpp
/// Stability of a state-feedback loop as it runs on a controller: the plant dx/dt = A x + B u
/// (continuous time), the state sampled every `period_s`, u[k] = -K x[k] computed and held
/// constant over one period (zero-order hold), applied after a transport delay `delay_s`
/// (sensor-to-actuator latency beyond the sample-and-hold itself).
///
/// With delay_s = m T + r (m whole periods, 0 <= r < T) the input seen by the plant during
/// [kT, kT + r) is u[k-m-1] and during [kT + r, (k+1) T) is u[k-m], so
///     x[k+1] = Ad x[k] + Gamma_late u[k-m] + Gamma_early u[k-m-1],
///     Gamma_late = int_0^{T-r} e^{As} ds B,   Gamma_early = e^{A(T-r)} int_0^r e^{As} ds B,
/// and the loop is the linear system of z = [x[k]; u[k-1]; ...; u[k-m-1]]. Its spectral radius
/// below 1 means stable. Configuration/analysis time only (allocates; never throws).

#include <Eigen/Core>

namespace wheelleg::lqr {

/// Spectral radius of the sampled closed loop above (A: n x n, B: n x m, K: m x n, period_s > 0,
/// delay_s >= 0). Returns +inf for invalid input (sizes, non-finite values).
double SampledLoopSpectralRadius(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                 const Eigen::MatrixXd& k, double period_s, double delay_s);

struct SampledLoopMargin {
  double spectral_radius = 0.0;  ///< with no transport delay
  /// Largest transport delay [s] with the loop still stable (to 1e-3 of a period), 0 when it is
  /// unstable without delay, max_delay_s when it is still stable there (then capped = true).
  double delay_margin_s = 0.0;
  bool delay_margin_capped = false;
};

/// Spectral radius without delay and the delay margin, searching delays up to max_delay_s in
/// steps of period_s / 8 and refining the first unstable step by bisection.
SampledLoopMargin SampledLoopMarginOf(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                      const Eigen::MatrixXd& k, double period_s,
                                      double max_delay_s);

}  // namespace wheelleg::lqr
