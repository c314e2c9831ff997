#pragma once
/// @file riccati.hpp
/// Continuous (CARE) and discrete (DARE) algebraic Riccati equations for LQR design.
///
/// Convention (as MATLAB's lqr/dlqr): the optimal feedback is u = -K x.
///   CARE: A'P + PA - P B R^-1 B'P + Q = 0,          K = R^-1 B'P
///   DARE: A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q = 0, K = (R + B'PB)^-1 B'PA
///
/// Method: CARE by the matrix sign function of the Hamiltonian (Newton iteration with
/// determinant scaling), DARE by the structure-preserving doubling algorithm; both followed by
/// Newton (Kleinman / Hewer) refinement steps and a residual check. The inputs are checked first:
/// sizes, finite entries, Q symmetric positive semidefinite, R symmetric positive definite, and
/// (A, B) stabilizable (PBH test on the unstable eigenvalues). Solvers return a result with a
/// status; they never throw.

#include <Eigen/Core>
#include <string>

namespace wheelleg::lqr {

enum class RiccatiStatus {
  kOk,
  kInvalidInput,     ///< wrong sizes, NaN/inf, Q not PSD, R not PD (message says which)
  kNotStabilizable,  ///< an unstable mode of A is not reachable from B
  kNoSolution,       ///< the iteration failed (eigenvalues on the stability boundary, ...)
  kInaccurate,       ///< a solution was found but its residual is above tolerance
};

/// Text of a status ("ok", "invalid input", ...).
const char* ToString(RiccatiStatus status);

struct RiccatiResult {
  RiccatiStatus status = RiccatiStatus::kNoSolution;
  std::string message;                       ///< what is wrong, when status != kOk
  Eigen::MatrixXd K;                         ///< gain, u = -K x (nu x nx)
  Eigen::MatrixXd P;                         ///< stabilizing solution (nx x nx, symmetric)
  Eigen::VectorXcd closed_loop_eigenvalues;  ///< of A - B K
  double relative_residual = 0.0;            ///< ||residual||_F / max(1, ||P||_F)
  int iterations = 0;
  [[nodiscard]] bool ok() const { return status == RiccatiStatus::kOk; }
};

/// Continuous-time LQR: minimises integral of x'Qx + u'Ru for dx/dt = Ax + Bu.
RiccatiResult SolveCare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                        const Eigen::MatrixXd& q, const Eigen::MatrixXd& r);

/// Discrete-time LQR: minimises sum of x'Qx + u'Ru for x+ = Ax + Bu.
RiccatiResult SolveDare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                        const Eigen::MatrixXd& q, const Eigen::MatrixXd& r);

/// Zero-order-hold discretization: Ad = e^{A dt}, Bd = int_0^dt e^{A s} ds B.
void DiscretizeZoh(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double dt_s,
                   Eigen::MatrixXd* ad, Eigen::MatrixXd* bd);

}  // namespace wheelleg::lqr
