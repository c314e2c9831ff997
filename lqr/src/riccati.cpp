#include "wheelleg/lqr/riccati.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <complex>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

namespace wheelleg::lqr {

namespace {

using Eigen::MatrixXd;

constexpr double kSymmetryTol = 1e-9;
constexpr double kResidualTol = 1e-8;
constexpr int kMaxIterations = 100;
constexpr int kRefinementSteps = 3;

std::string Shape(const MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

// Returns an empty string if the inputs are valid, else what is wrong.
std::string CheckInputs(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q,
                        const MatrixXd& r) {
  const Eigen::Index n = a.rows(), m = b.cols();
  if (n == 0 || a.cols() != n) return "A must be square and non-empty, got " + Shape(a);
  if (b.rows() != n || m == 0)
    return "B must be " + std::to_string(n) + "xm (m > 0), got " + Shape(b);
  if (q.rows() != n || q.cols() != n)
    return "Q must be " + std::to_string(n) + "x" + std::to_string(n) + ", got " + Shape(q);
  if (r.rows() != m || r.cols() != m)
    return "R must be " + std::to_string(m) + "x" + std::to_string(m) + ", got " + Shape(r);
  if (!a.allFinite()) return "A has a NaN or infinite entry";
  if (!b.allFinite()) return "B has a NaN or infinite entry";
  if (!q.allFinite()) return "Q has a NaN or infinite entry";
  if (!r.allFinite()) return "R has a NaN or infinite entry";
  if ((q - q.transpose()).norm() > kSymmetryTol * std::max(1.0, q.norm()))
    return "Q is not symmetric";
  if ((r - r.transpose()).norm() > kSymmetryTol * std::max(1.0, r.norm()))
    return "R is not symmetric";
  const Eigen::VectorXd qe = Eigen::SelfAdjointEigenSolver<MatrixXd>(q).eigenvalues();
  if (qe.minCoeff() < -1e-12 * std::max(1.0, q.norm())) {
    std::ostringstream os;
    os << "Q is not positive semidefinite (smallest eigenvalue " << qe.minCoeff() << ")";
    return os.str();
  }
  const Eigen::VectorXd re = Eigen::SelfAdjointEigenSolver<MatrixXd>(r).eigenvalues();
  if (re.minCoeff() <= 1e-14 * std::max(1.0, r.norm())) {
    std::ostringstream os;
    os << "R is not positive definite (smallest eigenvalue " << re.minCoeff() << ")";
    return os.str();
  }
  return "";
}

// PBH test: every eigenvalue lambda of A that is not stable must have rank [A - lambda I, B] = n.
std::string CheckStabilizable(const MatrixXd& a, const MatrixXd& b, bool discrete) {
  const Eigen::Index n = a.rows();
  const Eigen::VectorXcd eig = Eigen::EigenSolver<MatrixXd>(a).eigenvalues();
  const double scale = std::max({1.0, a.norm(), b.norm()});
  for (Eigen::Index i = 0; i < eig.size(); ++i) {
    const std::complex<double> lambda = eig[i];
    const bool unstable = discrete ? std::abs(lambda) >= 1.0 - 1e-12 : lambda.real() >= -1e-12;
    if (!unstable) continue;
    Eigen::MatrixXcd pbh(n, n + b.cols());
    pbh.leftCols(n) = a.cast<std::complex<double>>() - lambda * Eigen::MatrixXcd::Identity(n, n);
    pbh.rightCols(b.cols()) = b.cast<std::complex<double>>();
    const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(pbh).singularValues();
    if (sv[n - 1] <= 1e-10 * scale) {
      std::ostringstream os;
      os << "(A, B) is not stabilizable: the mode with eigenvalue " << lambda.real()
         << (lambda.imag() >= 0 ? "+" : "") << lambda.imag() << "i is "
         << (discrete ? "not inside the unit circle" : "not in the left half-plane")
         << " and not reachable from B";
      return os.str();
    }
  }
  return "";
}

// Solves A'X + XA + C = 0 (continuous) or A'XA - X + C = 0 (discrete) by the Kronecker form.
bool SolveLyapunov(const MatrixXd& a, const MatrixXd& c, bool discrete, MatrixXd* x) {
  const Eigen::Index n = a.rows();
  const MatrixXd at = a.transpose();
  const MatrixXd id = MatrixXd::Identity(n, n);
  MatrixXd big(n * n, n * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      // Block (i, j) of kron(X1, Y1) is X1(i, j) * Y1.
      if (discrete) {
        big.block(i * n, j * n, n, n) = at(i, j) * at - (i == j ? id : MatrixXd::Zero(n, n));
      } else {
        big.block(i * n, j * n, n, n) = (i == j ? at : MatrixXd::Zero(n, n)) + at(i, j) * id;
      }
    }
  }
  const Eigen::FullPivLU<MatrixXd> lu(big);
  if (!lu.isInvertible()) return false;
  const Eigen::VectorXd vx = lu.solve(-Eigen::Map<const Eigen::VectorXd>(c.data(), n * n));
  *x = Eigen::Map<const MatrixXd>(vx.data(), n, n);
  *x = 0.5 * (*x + x->transpose());
  return x->allFinite();
}

MatrixXd GainOf(const MatrixXd& a, const MatrixXd& b, const MatrixXd& r, const MatrixXd& p,
                bool discrete) {
  if (discrete) return (r + b.transpose() * p * b).ldlt().solve(b.transpose() * p * a);
  return r.ldlt().solve(b.transpose() * p);
}

MatrixXd Residual(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r,
                  const MatrixXd& p, bool discrete) {
  if (discrete) {
    const MatrixXd bpa = b.transpose() * p * a;
    return a.transpose() * p * a - p -
           bpa.transpose() * (r + b.transpose() * p * b).ldlt().solve(bpa) + q;
  }
  return a.transpose() * p + p * a - p * b * r.ldlt().solve(b.transpose() * p) + q;
}

// Newton (Kleinman / Hewer) refinement from a stabilizing initial P, then the final result.
RiccatiResult Finish(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r,
                     MatrixXd p, int iterations, bool discrete) {
  RiccatiResult res;
  p = 0.5 * (p + p.transpose());
  for (int step = 0; step < kRefinementSteps; ++step) {
    const MatrixXd k = GainOf(a, b, r, p, discrete);
    const MatrixXd ak = a - b * k;
    MatrixXd next;
    if (!SolveLyapunov(ak, q + k.transpose() * r * k, discrete, &next)) break;
    const double before = Residual(a, b, q, r, p, discrete).norm();
    const double after = Residual(a, b, q, r, next, discrete).norm();
    if (!(after < before)) break;
    p = next;
    ++iterations;
  }
  res.P = p;
  res.K = GainOf(a, b, r, p, discrete);
  res.closed_loop_eigenvalues = Eigen::EigenSolver<MatrixXd>(a - b * res.K).eigenvalues();
  res.relative_residual = Residual(a, b, q, r, p, discrete).norm() / std::max(1.0, p.norm());
  res.iterations = iterations;
  if (!res.K.allFinite() || !res.P.allFinite()) {
    res.status = RiccatiStatus::kNoSolution;
    res.message = "the iteration produced non-finite values";
    return res;
  }
  for (Eigen::Index i = 0; i < res.closed_loop_eigenvalues.size(); ++i) {
    const std::complex<double> e = res.closed_loop_eigenvalues[i];
    if (discrete ? std::abs(e) >= 1.0 : e.real() >= 0.0) {
      res.status = RiccatiStatus::kNoSolution;
      std::ostringstream os;
      os << "no stabilizing solution: closed-loop eigenvalue " << e.real() << "+" << e.imag()
         << "i (the Hamiltonian may have eigenvalues on the stability boundary)";
      res.message = os.str();
      return res;
    }
  }
  if (res.relative_residual > kResidualTol) {
    res.status = RiccatiStatus::kInaccurate;
    std::ostringstream os;
    os << "Riccati residual " << res.relative_residual << " relative to |P| exceeds "
       << kResidualTol;
    res.message = os.str();
    return res;
  }
  res.status = RiccatiStatus::kOk;
  return res;
}

RiccatiResult Failure(RiccatiStatus status, std::string message) {
  RiccatiResult r;
  r.status = status;
  r.message = std::move(message);
  return r;
}

}  // namespace

const char* ToString(RiccatiStatus status) {
  switch (status) {
    case RiccatiStatus::kOk:
      return "ok";
    case RiccatiStatus::kInvalidInput:
      return "invalid input";
    case RiccatiStatus::kNotStabilizable:
      return "not stabilizable";
    case RiccatiStatus::kNoSolution:
      return "no solution";
    case RiccatiStatus::kInaccurate:
      return "inaccurate";
  }
  return "?";
}

RiccatiResult SolveCare(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q,
                        const MatrixXd& r) {
  if (std::string e = CheckInputs(a, b, q, r); !e.empty())
    return Failure(RiccatiStatus::kInvalidInput, e);
  if (std::string e = CheckStabilizable(a, b, false); !e.empty())
    return Failure(RiccatiStatus::kNotStabilizable, e);
  const Eigen::Index n = a.rows();
  const MatrixXd g = b * r.ldlt().solve(b.transpose());
  MatrixXd z(2 * n, 2 * n);
  z << a, -g, -q, -a.transpose();
  // Matrix sign function by the scaled Newton iteration Z <- (c Z + (c Z)^-1) / 2.
  int it = 0;
  for (; it < kMaxIterations; ++it) {
    const Eigen::PartialPivLU<MatrixXd> lu(z);
    const double det = std::abs(lu.determinant());
    if (!(det > 0.0) || !std::isfinite(det)) {
      return Failure(RiccatiStatus::kNoSolution,
                     "the Hamiltonian is singular: it has eigenvalues on the imaginary axis");
    }
    const double c = std::pow(det, -1.0 / static_cast<double>(2 * n));
    const MatrixXd next = 0.5 * (c * z + lu.inverse() / c);
    const double change = (next - z).norm();
    z = next;
    if (change <= 1e-12 * z.norm()) break;
  }
  if (!z.allFinite()) return Failure(RiccatiStatus::kNoSolution, "the sign iteration diverged");
  MatrixXd lhs(2 * n, n), rhs(2 * n, n);
  lhs << z.topRightCorner(n, n), z.bottomRightCorner(n, n) + MatrixXd::Identity(n, n);
  rhs << -(z.topLeftCorner(n, n) + MatrixXd::Identity(n, n)), -z.bottomLeftCorner(n, n);
  const MatrixXd p = lhs.colPivHouseholderQr().solve(rhs);
  return Finish(a, b, q, r, p, it + 1, false);
}

RiccatiResult SolveDare(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q,
                        const MatrixXd& r) {
  if (std::string e = CheckInputs(a, b, q, r); !e.empty())
    return Failure(RiccatiStatus::kInvalidInput, e);
  if (std::string e = CheckStabilizable(a, b, true); !e.empty())
    return Failure(RiccatiStatus::kNotStabilizable, e);
  const Eigen::Index n = a.rows();
  const MatrixXd id = MatrixXd::Identity(n, n);
  // Structure-preserving doubling: H_k -> P.
  MatrixXd ak = a, gk = b * r.ldlt().solve(b.transpose()), hk = q;
  int it = 0;
  for (; it < kMaxIterations; ++it) {
    const Eigen::PartialPivLU<MatrixXd> w(id + gk * hk);
    const MatrixXd w_a = w.solve(ak);
    const MatrixXd w_g = w.solve(gk);
    const MatrixXd h_next = hk + ak.transpose() * hk * w_a;
    gk = gk + ak * w_g * ak.transpose();
    ak = ak * w_a;
    const double change = (h_next - hk).norm();
    hk = 0.5 * (h_next + h_next.transpose());
    if (!hk.allFinite())
      return Failure(RiccatiStatus::kNoSolution, "the doubling iteration diverged");
    if (change <= 1e-14 * std::max(1.0, hk.norm())) break;
  }
  return Finish(a, b, q, r, hk, it + 1, true);
}

void DiscretizeZoh(const MatrixXd& a, const MatrixXd& b, double dt_s, MatrixXd* ad, MatrixXd* bd) {
  const Eigen::Index n = a.rows(), m = b.cols();
  MatrixXd aug = MatrixXd::Zero(n + m, n + m);
  aug.topLeftCorner(n, n) = a * dt_s;
  aug.topRightCorner(n, m) = b * dt_s;
  const MatrixXd e = aug.exp();
  *ad = e.topLeftCorner(n, n);
  *bd = e.topRightCorner(n, m);
}

}  // namespace wheelleg::lqr
