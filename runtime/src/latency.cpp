#include "wheelleg/runtime/latency.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "wheelleg/lqr/riccati.hpp"

namespace wheelleg::runtime {

using Eigen::Index;
using Eigen::MatrixXd;

double CompensatedLoopSpectralRadius(const MatrixXd& a, const MatrixXd& b, const MatrixXd& k,
                                     double period_s, int measurement_age_periods,
                                     int predict_periods, double extra_delay_s) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Index n = a.rows(), nu = b.cols();
  if (a.cols() != n || b.rows() != n || k.rows() != nu || k.cols() != n || n == 0 || nu == 0 ||
      !a.allFinite() || !b.allFinite() || !k.allFinite() || !std::isfinite(period_s) ||
      !(period_s > 0.0) || !std::isfinite(extra_delay_s) || extra_delay_s < 0.0 ||
      measurement_age_periods < 0 || predict_periods < 0) {
    return kInf;
  }
  const Index d = measurement_age_periods, p = predict_periods;
  const double whole = std::floor(extra_delay_s / period_s);
  const auto m = static_cast<Index>(whole);
  const double r = std::max(0.0, extra_delay_s - whole * period_s);
  MatrixXd e_late, gamma_late, e_r, gamma_r, ad, bd;
  lqr::DiscretizeZoh(a, b, period_s - r, &e_late, &gamma_late);
  lqr::DiscretizeZoh(a, b, r, &e_r, &gamma_r);
  lqr::DiscretizeZoh(a, b, period_s, &ad, &bd);  // the runtime's predictor model
  const MatrixXd ad_plant = e_late * e_r;
  const MatrixXd gamma_early = e_late * gamma_r;
  // z = [x[k]; x[k-1]; ...; x[k-d]; u[k-1]; ...; u[k-nu_hist]].
  const Index nu_hist = std::max<Index>({m + 1, p, 1});
  const Index nz = n * (d + 1) + nu * nu_hist;
  auto x_col = [&](Index j) { return n * j; };                       // x[k-j]
  auto u_col = [&](Index j) { return n * (d + 1) + nu * (j - 1); };  // u[k-j], j >= 1
  // u[k] = -K (Ad^p x[k-d] + sum_j Ad^(p-j) Bd u[k-j]) as a row block over z.
  MatrixXd ku = MatrixXd::Zero(nu, nz);
  MatrixXd ad_pow = MatrixXd::Identity(n, n);
  for (Index j = p; j >= 1; --j) {
    // Ad^(p-j): j = p -> I, j = p-1 -> Ad, ...
    ku.block(0, u_col(j), nu, nu) = -k * ad_pow * bd;
    ad_pow = ad * ad_pow;
  }
  ku.block(0, x_col(d), nu, n) += -k * ad_pow;  // ad_pow = Ad^p now
  MatrixXd phi = MatrixXd::Zero(nz, nz);
  phi.block(0, x_col(0), n, n) += ad_plant;
  if (m == 0) {
    phi.topRows(n) += gamma_late * ku;
  } else {
    phi.block(0, u_col(m), n, nu) += gamma_late;
  }
  phi.block(0, u_col(m + 1), n, nu) += gamma_early;
  for (Index j = 1; j <= d; ++j) phi.block(x_col(j), x_col(j - 1), n, n).setIdentity();
  phi.middleRows(u_col(1), nu) = ku;
  for (Index j = 2; j <= nu_hist; ++j) {
    phi.block(u_col(j), u_col(j - 1), nu, nu).setIdentity();
  }
  const Eigen::VectorXcd eig = phi.eigenvalues();
  double rho = 0.0;
  for (Index i = 0; i < eig.size(); ++i) rho = std::max<double>(rho, std::abs(eig[i]));
  if (!std::isfinite(rho)) return kInf;
  return rho;
}

CompensatedLoopMargin CompensatedLoopMarginOf(const MatrixXd& a, const MatrixXd& b,
                                              const MatrixXd& k, double period_s,
                                              int measurement_age_periods, int predict_periods,
                                              double max_extra_delay_s) {
  CompensatedLoopMargin out;
  auto rho = [&](double delay) {
    return CompensatedLoopSpectralRadius(a, b, k, period_s, measurement_age_periods,
                                         predict_periods, delay);
  };
  out.spectral_radius = rho(0.0);
  const double base = measurement_age_periods * period_s;
  if (!(out.spectral_radius < 1.0)) {
    out.total_latency_margin_s = 0.0;
    return out;
  }
  const double step = period_s / 8.0;
  double stable = 0.0;
  for (int n = 1; n * step <= max_extra_delay_s + 1e-15; ++n) {
    const double t = n * step;
    if (rho(t) < 1.0) {
      stable = t;
      continue;
    }
    double lo = stable, hi = t;
    while (hi - lo > 1e-3 * period_s) {
      const double mid = 0.5 * (lo + hi);
      (rho(mid) < 1.0 ? lo : hi) = mid;
    }
    out.extra_delay_margin_s = lo;
    out.total_latency_margin_s = base + lo;
    return out;
  }
  out.extra_delay_margin_s = max_extra_delay_s;
  out.capped = true;
  out.total_latency_margin_s = base + max_extra_delay_s;
  return out;
}

}  // namespace wheelleg::runtime
