#include "wheelleg/lqr/sampled_loop.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "wheelleg/lqr/riccati.hpp"

namespace wheelleg::lqr {

using Eigen::MatrixXd;

double SampledLoopSpectralRadius(const MatrixXd& a, const MatrixXd& b, const MatrixXd& k,
                                 double period_s, double delay_s) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Eigen::Index n = a.rows(), nu = b.cols();
  if (a.cols() != n || b.rows() != n || k.rows() != nu || k.cols() != n || n == 0 || nu == 0) {
    return kInf;
  }
  if (!a.allFinite() || !b.allFinite() || !k.allFinite() || !std::isfinite(period_s) ||
      !(period_s > 0.0) || !std::isfinite(delay_s) || delay_s < 0.0) {
    return kInf;
  }
  const double whole = std::floor(delay_s / period_s);
  const auto m = static_cast<Eigen::Index>(whole);
  double r = delay_s - whole * period_s;
  if (r < 0.0) r = 0.0;
  MatrixXd ad, gamma_late, e_late, gamma_r, unused;
  DiscretizeZoh(a, b, period_s - r, &e_late, &gamma_late);  // e^{A(T-r)}, int_0^{T-r}
  DiscretizeZoh(a, b, r, &unused, &gamma_r);                // int_0^r
  ad = e_late * unused;                                     // e^{AT}
  const MatrixXd gamma_early = e_late * gamma_r;
  // z = [x[k]; u[k-1]; ...; u[k-m-1]]: m + 1 delayed inputs.
  const Eigen::Index nz = n + (m + 1) * nu;
  MatrixXd phi = MatrixXd::Zero(nz, nz);
  auto u_block = [&](Eigen::Index j) { return n + (j - 1) * nu; };  // column of u[k-j]
  phi.topLeftCorner(n, n) = ad;
  // u[k-m] and u[k-m-1] terms; u[k] = -K x[k] when m == 0.
  if (m == 0) {
    phi.topLeftCorner(n, n) -= gamma_late * k;
  } else {
    phi.block(0, u_block(m), n, nu) += gamma_late;
  }
  phi.block(0, u_block(m + 1), n, nu) += gamma_early;
  // Shift register: new u[k] = -K x[k]; u[k-j] <- u[k-j+1].
  phi.block(u_block(1), 0, nu, n) = -k;
  for (Eigen::Index j = 2; j <= m + 1; ++j) {
    phi.block(u_block(j), u_block(j - 1), nu, nu) = MatrixXd::Identity(nu, nu);
  }
  const Eigen::VectorXcd eig = phi.eigenvalues();
  double rho = 0.0;
  for (Eigen::Index i = 0; i < eig.size(); ++i) rho = std::max<double>(rho, std::abs(eig[i]));
  if (!std::isfinite(rho)) return kInf;
  return rho;
}

SampledLoopMargin SampledLoopMarginOf(const MatrixXd& a, const MatrixXd& b, const MatrixXd& k,
                                      double period_s, double max_delay_s) {
  SampledLoopMargin out;
  out.spectral_radius = SampledLoopSpectralRadius(a, b, k, period_s, 0.0);
  if (!(out.spectral_radius < 1.0)) return out;
  const double step = period_s / 8.0;
  double stable = 0.0;
  const auto num_steps = static_cast<int>(std::floor(max_delay_s / step + 1e-9));
  for (int i = 1; i <= num_steps; ++i) {
    const double tau = i * step;
    if (SampledLoopSpectralRadius(a, b, k, period_s, tau) < 1.0) {
      stable = tau;
      continue;
    }
    double unstable = tau;
    while (unstable - stable > 1e-3 * period_s) {
      const double mid = 0.5 * (stable + unstable);
      (SampledLoopSpectralRadius(a, b, k, period_s, mid) < 1.0 ? stable : unstable) = mid;
    }
    out.delay_margin_s = stable;
    return out;
  }
  out.delay_margin_s = max_delay_s;
  out.delay_margin_capped = true;
  return out;
}

}  // namespace wheelleg::lqr
