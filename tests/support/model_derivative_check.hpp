#pragma once
/// @file model_derivative_check.hpp
/// One check for every model's exact derivatives: at the given samples of z = [x; u], the
/// analytic Jacobian against central differences of f, each analytic Hessian against central
/// differences of the analytic Jacobian's row, and the Hessians' symmetry.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <vector>

#include "finite_difference.hpp"

namespace wheelleg::testing {

struct DerivativeErrors {
  double jacobian = 0.0;   ///< worst scaled |analytic - FD|
  double hessian = 0.0;    ///< worst scaled |analytic - FD of the Jacobian|
  double asymmetry = 0.0;  ///< worst |H - H'| / (1 + |H|)
};

/// `f(z)` -> xdot (VectorXd), `jac(z)` -> NX x NZ (MatrixXd), `hess(z)` -> std::array of NX
/// NZ x NZ matrices.
template <int NX, typename F, typename J, typename H>
DerivativeErrors CheckModelDerivatives(const F& f, const J& jac, const H& hess,
                                       const std::vector<Eigen::VectorXd>& samples) {
  DerivativeErrors e;
  for (const Eigen::VectorXd& z : samples) {
    e.jacobian = std::max(e.jacobian, MaxScaledError(jac(z), CentralDifferenceJacobian(f, z)));
    const auto hs = hess(z);
    for (int r = 0; r < NX; ++r) {
      auto grad = [&](const Eigen::VectorXd& zz) {
        return Eigen::VectorXd(jac(zz).row(r).transpose());
      };
      e.hessian = std::max(e.hessian, MaxScaledError(hs[r], CentralDifferenceOfGradient(grad, z)));
      e.asymmetry =
          std::max(e.asymmetry, (hs[r] - hs[r].transpose()).norm() / (1.0 + hs[r].norm()));
    }
  }
  return e;
}

/// The same check for a model with the common interface `Dynamics(x, u, &xdot)`,
/// `Jacobians(x, u, nullptr, &fx, &fu)`, `Hessians(x, u, &array)` (cart-pole, two-wheel).
template <int NX, int NU, typename Model>
DerivativeErrors CheckModelDerivatives(const Model& model,
                                       const std::vector<Eigen::VectorXd>& samples) {
  using X = Eigen::Matrix<double, NX, 1>;
  using U = Eigen::Matrix<double, NU, 1>;
  return CheckModelDerivatives<NX>(
      [&](const Eigen::VectorXd& z) {
        X out;
        model.Dynamics(X(z.head(NX)), U(z.tail(NU)), &out);
        return Eigen::VectorXd(out);
      },
      [&](const Eigen::VectorXd& z) {
        Eigen::Matrix<double, NX, NX> fx;
        Eigen::Matrix<double, NX, NU> fu;
        model.Jacobians(X(z.head(NX)), U(z.tail(NU)), nullptr, &fx, &fu);
        Eigen::MatrixXd j(NX, NX + NU);
        j << fx, fu;
        return j;
      },
      [&](const Eigen::VectorXd& z) {
        std::array<Eigen::Matrix<double, NX + NU, NX + NU>, NX> h;
        model.Hessians(X(z.head(NX)), U(z.tail(NU)), &h);
        return h;
      },
      samples);
}

}  // namespace wheelleg::testing
