#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "wheelleg/lqr/sampled_loop.hpp"

namespace wheelleg::lqr {
namespace {

using Eigen::MatrixXd;

MatrixXd S(double v) { return MatrixXd::Constant(1, 1, v); }

// Integrator dx/dt = u, u = -k x, sampled at T. Hand calculations:
//  no delay: x[k+1] = (1 - kT) x[k], rho = |1 - kT|;
//  delay r < T: x[k+1] = (1 - k(T - r)) x[k] - k r x[k-1], z^2 - (1 - kT + kr) z + kr = 0;
//  for kT = 1.5 the roots are complex with |z|^2 = kr, so the loop is stable iff r < 1/k.
TEST(SampledLoop, IntegratorMatchesTheHandCalculation) {
  const double t = 0.002;
  EXPECT_NEAR(SampledLoopSpectralRadius(S(0), S(1), S(100), t, 0.0), 0.8, 1e-12);
  EXPECT_NEAR(SampledLoopSpectralRadius(S(0), S(1), S(1500), t, 0.0), 2.0, 1e-12);
  const double k = 750.0;  // kT = 1.5
  EXPECT_NEAR(SampledLoopSpectralRadius(S(0), S(1), S(k), t, 0.0), 0.5, 1e-12);
  EXPECT_NEAR(SampledLoopSpectralRadius(S(0), S(1), S(k), t, 0.001), std::sqrt(k * 0.001), 1e-9);
  const SampledLoopMargin m = SampledLoopMarginOf(S(0), S(1), S(k), t, 0.02);
  EXPECT_NEAR(m.delay_margin_s, 1.0 / k, 1e-3 * t);
  EXPECT_FALSE(m.delay_margin_capped);
  // One whole period of delay: x[k+1] = x[k] - kT x[k-1], z^2 - z + kT, |z|^2 = kT.
  EXPECT_NEAR(SampledLoopSpectralRadius(S(0), S(1), S(400), t, t), std::sqrt(0.8), 1e-9);
}

TEST(SampledLoop, SlowLoopApproachesTheContinuousDelayMargin) {
  // Continuous integrator loop k/s with delay tau: phase margin pi/2 at the crossover k, so the
  // delay margin is pi / (2 k). Sampling at T << 1/k adds about T/2 of delay (the hold).
  const double k = 1.0, t = 0.05;
  const SampledLoopMargin m = SampledLoopMarginOf(S(0), S(1), S(k), t, 2.0);
  EXPECT_NEAR(m.delay_margin_s, std::numbers::pi / 2.0 - t / 2.0, 0.01);
}

TEST(SampledLoop, UnstableWithoutDelayHasNoMargin) {
  const SampledLoopMargin m = SampledLoopMarginOf(S(0), S(1), S(1500), 0.002, 0.02);
  EXPECT_NEAR(m.spectral_radius, 2.0, 1e-12);
  EXPECT_EQ(m.delay_margin_s, 0.0);
}

TEST(SampledLoop, InvalidInputIsInfinite) {
  EXPECT_TRUE(std::isinf(SampledLoopSpectralRadius(S(0), S(1), S(1), 0.0, 0.0)));
  EXPECT_TRUE(std::isinf(SampledLoopSpectralRadius(S(0), S(1), S(NAN), 0.002, 0.0)));
  EXPECT_TRUE(std::isinf(SampledLoopSpectralRadius(S(0), MatrixXd::Ones(2, 1), S(1), 0.002, 0.0)));
}

}  // namespace
}  // namespace wheelleg::lqr
