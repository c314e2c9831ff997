#pragma once
/// @file finite_difference.hpp
/// The one shared helper for checking analytic derivatives against central finite differences
/// (step cbrt(eps) * max(1, |x|), as in the house style), and a deterministic sample generator.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <random>

namespace wheelleg::testing {

/// Central-difference Jacobian of f: R^n -> R^m at x.
Eigen::MatrixXd CentralDifferenceJacobian(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x);

/// Central-difference Hessian of a scalar g: R^n -> R at x (from the difference of gradients of
/// an analytic gradient `grad`, which is the usual way to check a Hessian).
Eigen::MatrixXd CentralDifferenceOfGradient(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& grad, const Eigen::VectorXd& x);

/// max |a - b| / max(1, |b|), elementwise.
double MaxScaledError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

/// Fixed-seed uniform samples in [lo_i, hi_i].
class SampleGenerator {
 public:
  explicit SampleGenerator(std::uint64_t seed) : rng_(seed) {}
  Eigen::VectorXd Uniform(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);
  double Uniform(double lo, double hi);

 private:
  std::mt19937_64 rng_;
};

}  // namespace wheelleg::testing
