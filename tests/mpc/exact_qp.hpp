#pragma once
// An exact solver for the MPC's QP (the collocation NLP of the *linearized* model: quadratic
// cost, linear defects, box bounds), independent of Ipopt and of the controller's KKT code: a
// primal-dual active-set iteration (Hintermueller, Ito, Kunisch 2002) on the dense KKT system,
// solved by Eigen's partial-pivot LU with iterative refinement, ending in an explicit check of the
// KKT conditions (bounds hold, defects vanish, stationarity, multiplier signs). The QP data
// (Hessian, gradient, Jacobian, bounds) are read from a Transcription set up by the test itself;
// the transcription's derivatives are checked against finite differences in test_transcription.cpp.
#include <Eigen/Dense>
#include <vector>

#include "mpc_test_support.hpp"
#include "wheelleg/mpc/transcription.hpp"

namespace wheelleg::testing {

struct ExactQpResult {
  bool verified = false;  ///< the KKT conditions hold at `w` (tolerance 1e-9)
  int iterations = 0;
  Eigen::VectorXd w;      ///< the optimum
  Eigen::VectorXd nu;     ///< bound multipliers (> 0 upper active, < 0 lower active)
  std::vector<int> side;  ///< per variable: +1 upper active, -1 lower active, 0 free, 2 fixed
};

/// Minimises the transcription's objective subject to its defects and bounds. The transcription
/// must use a linear model (LinearWheelLeg), so that its Hessian and Jacobian are constant.
/// `start_side` (optional): the active set to start from (e.g. a neighbouring solve's `side`).
inline ExactQpResult SolveExactQp(mpc::Transcription& t,
                                  const std::vector<int>* start_side = nullptr) {
  const int n = t.num_variables(), m = t.num_constraints();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  t.Prepare(zero.data());
  const Eigen::MatrixXd a = DenseJacobian(t);
  Eigen::VectorXd c0(m);
  t.Constraints(zero.data(), c0.data());
  const Eigen::MatrixXd h = DenseHessian(t, zero, 1.0, Eigen::VectorXd::Zero(m));
  Eigen::VectorXd g(n);
  t.ObjectiveGradient(zero.data(), g.data());
  Eigen::VectorXd lo(n), hi(n);
  t.Bounds(lo.data(), hi.data());

  ExactQpResult r;
  r.side.assign(n, 0);
  if (start_side != nullptr && static_cast<int>(start_side->size()) == n) r.side = *start_side;
  for (int i = 0; i < n; ++i) {
    if (lo(i) == hi(i)) r.side[i] = 2;
  }
  r.nu = Eigen::VectorXd::Zero(n);
  for (r.iterations = 1; r.iterations <= 100; ++r.iterations) {
    std::vector<int> rows;
    for (int i = 0; i < n; ++i) {
      if (r.side[i] != 0) rows.push_back(i);
    }
    const int k = static_cast<int>(rows.size());
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(n + m + k, n + m + k);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + m + k);
    kkt.topLeftCorner(n, n) = h;
    kkt.block(0, n, n, m) = a.transpose();
    kkt.block(n, 0, m, n) = a;
    rhs.head(n) = -g;
    rhs.segment(n, m) = -c0;
    for (int e = 0; e < k; ++e) {
      const int i = rows[e];
      kkt(n + m + e, i) = kkt(i, n + m + e) = 1.0;
      rhs(n + m + e) = r.side[i] == -1 ? lo(i) : hi(i);
    }
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(kkt);
    Eigen::VectorXd sol = lu.solve(rhs);
    for (int refine = 0; refine < 3; ++refine) sol += lu.solve(rhs - kkt * sol);
    r.w = sol.head(n);
    r.nu.setZero();
    for (int e = 0; e < k; ++e) r.nu(rows[e]) = sol(n + m + e);
    // Primal-dual active-set update with constant 1.
    std::vector<int> next = r.side;
    for (int i = 0; i < n; ++i) {
      if (r.side[i] == 2 || lo(i) <= -mpc::kNoBound) continue;
      if (r.nu(i) + (r.w(i) - hi(i)) > 0.0) {
        next[i] = 1;
      } else if (r.nu(i) + (r.w(i) - lo(i)) < 0.0) {
        next[i] = -1;
      } else {
        next[i] = 0;
      }
    }
    if (next == r.side) break;
    r.side = next;
  }
  // KKT conditions, checked directly.
  const double tol = 1e-9;
  bool ok = (a * r.w + c0).cwiseAbs().maxCoeff() < tol;
  ok = ok &&
       (h * r.w + g +
        a.transpose() * (a.transpose().colPivHouseholderQr().solve(-(h * r.w + g + r.nu))) + r.nu)
               .cwiseAbs()
               .maxCoeff() < 1e-7;
  for (int i = 0; i < n; ++i) {
    ok = ok && r.w(i) >= lo(i) - tol && r.w(i) <= hi(i) + tol;
    if (r.side[i] == 1) ok = ok && r.nu(i) >= -tol;
    if (r.side[i] == -1) ok = ok && r.nu(i) <= tol;
    if (r.side[i] == 0) ok = ok && r.nu(i) == 0.0;
  }
  r.verified = ok;
  return r;
}

}  // namespace wheelleg::testing
