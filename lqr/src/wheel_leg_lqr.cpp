#include "wheelleg/lqr/wheel_leg_lqr.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <complex>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

namespace wheelleg::lqr {

using common::ConfigSection;
using common::Range;

LqrDesign LqrDesign::Seed001() {
  LqrDesign d;
  d.q_diag << 1, 0.07, 10, 5, 300, 0.6;
  d.r_diag << 20, 1;
  return d;
}

LqrDesign LqrDesign::FromConfig(const ConfigSection& s) {
  LqrDesign d;
  const std::vector<double> q = s.Numbers("q", 6, Range::NonNegative(1e9));
  const std::vector<double> r = s.Numbers("r", 2, Range::Positive(1e9));
  for (int i = 0; i < 6; ++i) d.q_diag[i] = q[i];
  for (int i = 0; i < 2; ++i) d.r_diag[i] = r[i];
  d.schedule_step_m = s.Number("schedule_step_m", Range::Closed(1e-4, 0.1));
  d.fit_degree = static_cast<int>(s.Integer("fit_degree", 1, 6));
  s.Finish();
  return d;
}

RiccatiResult DesignWheelLegLqr(const dynamics::WheelLegModel& model, double leg_length_m,
                                const LqrDesign& design, double dt_s) {
  dynamics::WheelLegStateMatrix a;
  dynamics::WheelLegInputMatrix b;
  model.Linearize(leg_length_m, &a, &b);
  const Eigen::MatrixXd q = design.q_diag.asDiagonal();
  const Eigen::MatrixXd r = design.r_diag.asDiagonal();
  if (dt_s > 0.0) {
    Eigen::MatrixXd ad, bd;
    DiscretizeZoh(a, b, dt_s, &ad, &bd);
    return SolveDare(ad, bd, q, r);
  }
  return SolveCare(a, b, q, r);
}

namespace {

// Least-squares polynomial fit in the scaled variable t = L0 / scale, returned in powers of L0.
Eigen::VectorXd FitPolynomial(const std::vector<double>& x, const std::vector<double>& y,
                              int degree, double scale) {
  const Eigen::Index n = static_cast<Eigen::Index>(x.size());
  Eigen::MatrixXd v(n, degree + 1);
  Eigen::VectorXd rhs(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double t = 1.0;
    for (int k = 0; k <= degree; ++k) {
      v(i, k) = t;
      t *= x[i] / scale;
    }
    rhs[i] = y[i];
  }
  Eigen::VectorXd c = v.colPivHouseholderQr().solve(rhs);
  double s = 1.0;
  for (int k = 0; k <= degree; ++k) {
    c[k] /= s;
    s *= scale;
  }
  return c;
}

double MaxEigenMeasure(const Eigen::VectorXcd& eig, bool discrete) {
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < eig.size(); ++i) {
    worst = std::max(worst, discrete ? std::abs(eig[i]) : eig[i].real());
  }
  return worst;
}

}  // namespace

WheelLegGain GainSchedule::Evaluate(double leg_length_m) const {
  WheelLegGain k;
  const int nc = degree + 1;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 6; ++j) {
      const double* c =
          &coefficients[static_cast<std::size_t>(i * 6 + j) * static_cast<std::size_t>(nc)];
      double v = c[degree];
      for (int p = degree - 1; p >= 0; --p) v = v * leg_length_m + c[p];
      k(i, j) = v;
    }
  }
  return k;
}

GainScheduleResult ComputeGainSchedule(const dynamics::WheelLegModel& model,
                                       const LqrDesign& design,
                                       const GainScheduleOptions& options) {
  GainScheduleResult out;
  const double lo = model.params().leg_length_min_m, hi = model.params().leg_length_max_m;
  if (!(options.step_m > 0.0) || !std::isfinite(options.step_m)) {
    out.message = "the schedule step must be a positive number of metres";
    return out;
  }
  if (options.degree < 0 || options.degree > 8) {
    out.message = "the fit degree must be in [0, 8]";
    return out;
  }
  GainSchedule& s = out.schedule;
  s.degree = options.degree;
  s.dt_s = options.dt_s;
  for (int i = 0;; ++i) {
    const double l0 = lo + i * options.step_m;
    if (l0 > hi + 1e-12) break;
    s.leg_lengths_m.push_back(std::min(l0, hi));
  }
  if (s.leg_lengths_m.back() < hi - 1e-9) s.leg_lengths_m.push_back(hi);
  if (static_cast<int>(s.leg_lengths_m.size()) < options.degree + 1) {
    out.message = "the schedule has " + std::to_string(s.leg_lengths_m.size()) +
                  " samples, fewer than the " + std::to_string(options.degree + 1) + " a degree-" +
                  std::to_string(options.degree) + " fit needs: reduce the step";
    return out;
  }
  auto design_at = [&](double l0, WheelLegGain* k, double* eig_measure) -> bool {
    const RiccatiResult r = DesignWheelLegLqr(model, l0, design, options.dt_s);
    if (!r.ok()) {
      std::ostringstream os;
      os << "LQR design failed at leg length " << l0 << " m: " << ToString(r.status) << ": "
         << r.message;
      out.message = os.str();
      return false;
    }
    *k = r.K;
    if (eig_measure) *eig_measure = MaxEigenMeasure(r.closed_loop_eigenvalues, options.dt_s > 0.0);
    return true;
  };
  for (double l0 : s.leg_lengths_m) {
    WheelLegGain k;
    double eig = 0.0;
    if (!design_at(l0, &k, &eig)) return out;
    s.gains.push_back(k);
    s.worst_real_eig.push_back(eig);
  }
  // Validation points: the samples and the mid-points between them.
  std::vector<double> check_l;
  std::vector<WheelLegGain> check_k;
  for (std::size_t i = 0; i < s.leg_lengths_m.size(); ++i) {
    check_l.push_back(s.leg_lengths_m[i]);
    check_k.push_back(s.gains[i]);
    if (i + 1 < s.leg_lengths_m.size()) {
      const double mid = 0.5 * (s.leg_lengths_m[i] + s.leg_lengths_m[i + 1]);
      WheelLegGain k;
      if (!design_at(mid, &k, nullptr)) return out;
      check_l.push_back(mid);
      check_k.push_back(k);
    }
  }
  const int nc = options.degree + 1;
  s.coefficients.assign(12 * static_cast<std::size_t>(nc), 0.0);
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 6; ++j) {
      std::vector<double> y;
      y.reserve(s.gains.size());
      for (const auto& k : s.gains) y.push_back(k(i, j));
      const Eigen::VectorXd c = FitPolynomial(s.leg_lengths_m, y, options.degree, hi);
      for (int p = 0; p < nc; ++p)
        s.coefficients[static_cast<std::size_t>(i * 6 + j) * static_cast<std::size_t>(nc) +
                       static_cast<std::size_t>(p)] = c[p];
    }
  }
  s.max_relative_fit_error = 0.0;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 6; ++j) {
      double peak = 0.0, worst = 0.0;
      for (const auto& k : check_k) peak = std::max(peak, std::abs(k(i, j)));
      for (std::size_t t = 0; t < check_l.size(); ++t) {
        worst = std::max(worst, std::abs(s.Evaluate(check_l[t])(i, j) - check_k[t](i, j)));
      }
      const double rel = peak > 0.0 ? worst / peak : 0.0;
      if (rel > s.max_relative_fit_error) {
        s.max_relative_fit_error = rel;
        s.worst_entry_row = i;
        s.worst_entry_col = j;
      }
    }
  }
  out.ok = true;
  return out;
}

namespace {
const char* const kStateNames[6] = {"theta_rad", "dtheta_radps", "x_m",
                                    "dx_mps",    "phi_rad",      "dphi_radps"};
const char* const kInputNames[2] = {"T_nm", "Tp_nm"};
}  // namespace

std::string GainScheduleToJson(const GainSchedule& s, const LqrDesign& design,
                               const std::string& robot_name) {
  nlohmann::ordered_json j;
  j["robot"] = robot_name;
  j["convention"] =
      "u = -K(L0) x; x = [theta, dtheta, x, dx, phi, dphi] (rad, rad/s, m, m/s, rad, rad/s); u = "
      "[T, Tp] (N*m); K_ij(L0) = sum_k coefficients[i][j][k] * L0^k, L0 in m";
  j["state"] = std::vector<std::string>(kStateNames, kStateNames + 6);
  j["input"] = std::vector<std::string>(kInputNames, kInputNames + 2);
  j["q_diag"] = std::vector<double>(design.q_diag.data(), design.q_diag.data() + 6);
  j["r_diag"] = std::vector<double>(design.r_diag.data(), design.r_diag.data() + 2);
  j["time"] = s.dt_s > 0.0 ? "discrete" : "continuous";
  j["dt_s"] = s.dt_s;
  if (s.loop_period_s > 0.0) j["loop_period_s"] = s.loop_period_s;
  j["leg_length_range_m"] = {s.leg_lengths_m.front(), s.leg_lengths_m.back()};
  j["degree"] = s.degree;
  const int nc = s.degree + 1;
  nlohmann::ordered_json coeffs = nlohmann::ordered_json::array();
  for (int i = 0; i < 2; ++i) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int jj = 0; jj < 6; ++jj) {
      std::vector<double> c(s.coefficients.begin() + (i * 6 + jj) * nc,
                            s.coefficients.begin() + (i * 6 + jj + 1) * nc);
      row.push_back(c);
    }
    coeffs.push_back(row);
  }
  j["coefficients"] = coeffs;
  j["max_relative_fit_error"] = s.max_relative_fit_error;
  j["worst_fit_entry"] = {s.worst_entry_row, s.worst_entry_col};
  nlohmann::ordered_json samples = nlohmann::ordered_json::array();
  for (std::size_t t = 0; t < s.leg_lengths_m.size(); ++t) {
    nlohmann::ordered_json smp;
    smp["leg_length_m"] = s.leg_lengths_m[t];
    nlohmann::ordered_json k = nlohmann::ordered_json::array();
    for (int i = 0; i < 2; ++i) {
      std::vector<double> row;
      row.reserve(6);
      for (int c = 0; c < 6; ++c) row.push_back(s.gains[t](i, c));
      k.push_back(row);
    }
    smp["K"] = k;
    smp[s.dt_s > 0.0 ? "max_abs_closed_loop_eig" : "max_real_closed_loop_eig"] =
        s.worst_real_eig[t];
    samples.push_back(smp);
  }
  j["samples"] = samples;
  return j.dump(2) + "\n";
}

std::string GainScheduleToCHeader(const GainSchedule& s, const LqrDesign& design,
                                  const std::string& robot_name) {
  std::string guard = "WHEELLEG_GAINS_";
  for (char c : robot_name)
    guard += std::isalnum(static_cast<unsigned char>(c))
                 ? static_cast<char>(std::toupper(static_cast<unsigned char>(c)))
                 : '_';
  guard += "_H";
  const int nc = s.degree + 1;
  std::ostringstream os;
  os << std::setprecision(9);
  os << "/* LQR gain schedule K(L0) for robot '" << robot_name
     << "', generated by `wheelleg gains`.\n"
     << " * Apply as u = -K(L0) x with\n"
     << " *   x = [theta dtheta x dx phi dphi]  (rad, rad/s, m, m/s, rad, rad/s)\n"
     << " *   u = [T Tp]                        (wheel and hip torque, N*m)\n"
     << " * and the sign conventions of docs/models/wheel_leg.md.\n"
     << " * K[i][j](L0) = sum_k wheelleg_gain_coeffs[i][j][k] * L0^k, L0 in metres,\n"
     << " * valid for L0 in [WHEELLEG_LEG_LENGTH_MIN_M, WHEELLEG_LEG_LENGTH_MAX_M].\n"
     << " * Design: " << (s.dt_s > 0.0 ? "discrete-time" : "continuous-time") << " LQR, Q = diag(";
  for (int i = 0; i < 6; ++i) os << (i ? ", " : "") << design.q_diag[i];
  os << "), R = diag(" << design.r_diag[0] << ", " << design.r_diag[1] << ")";
  if (s.dt_s > 0.0) os << ", dt = " << s.dt_s << " s";
  if (s.loop_period_s > 0.0) {
    os << ";\n * for a control loop of period " << s.loop_period_s << " s"
       << (s.dt_s == s.loop_period_s ? " (designed at that period)"
                                     : " (WARNING: not designed at that period; check it with "
                                       "`wheelleg check`)");
  }
  os << ".\n * Maximum relative fit error: " << s.max_relative_fit_error << " (entry K["
     << s.worst_entry_row << "][" << s.worst_entry_col << "]).\n */\n"
     << "#ifndef " << guard << "\n#define " << guard << "\n\n"
     << "#define WHEELLEG_GAIN_DEGREE " << s.degree << "\n"
     << "#define WHEELLEG_GAIN_DESIGN_DT_S " << s.dt_s << "f /* 0: continuous-time design */\n"
     << "#define WHEELLEG_LEG_LENGTH_MIN_M " << s.leg_lengths_m.front() << "f\n"
     << "#define WHEELLEG_LEG_LENGTH_MAX_M " << s.leg_lengths_m.back() << "f\n\n"
     << "static const float wheelleg_gain_coeffs[2][6][" << nc << "] = {\n";
  for (int i = 0; i < 2; ++i) {
    os << "  {\n";
    for (int j = 0; j < 6; ++j) {
      os << "    {";
      for (int p = 0; p < nc; ++p) {
        os << (p ? ", " : "")
           << s.coefficients[static_cast<std::size_t>(i * 6 + j) * static_cast<std::size_t>(nc) +
                             static_cast<std::size_t>(p)]
           << "f";
      }
      os << "}" << (j < 5 ? "," : "") << "  /* " << kInputNames[i] << " <- " << kStateNames[j]
         << " */\n";
    }
    os << "  }" << (i == 0 ? "," : "") << "\n";
  }
  os << "};\n\n"
     << "/* K(L0) by Horner's rule; L0 is clamped to the fitted range. */\n"
     << "static inline void wheelleg_gain_eval(float leg_length_m, float k[2][6]) {\n"
     << "  float l = leg_length_m;\n"
     << "  if (l < WHEELLEG_LEG_LENGTH_MIN_M) l = WHEELLEG_LEG_LENGTH_MIN_M;\n"
     << "  if (l > WHEELLEG_LEG_LENGTH_MAX_M) l = WHEELLEG_LEG_LENGTH_MAX_M;\n"
     << "  for (int i = 0; i < 2; ++i) {\n"
     << "    for (int j = 0; j < 6; ++j) {\n"
     << "      float v = wheelleg_gain_coeffs[i][j][WHEELLEG_GAIN_DEGREE];\n"
     << "      for (int p = WHEELLEG_GAIN_DEGREE - 1; p >= 0; --p) v = v * l + "
        "wheelleg_gain_coeffs[i][j][p];\n"
     << "      k[i][j] = v;\n"
     << "    }\n  }\n}\n\n#endif /* " << guard << " */\n";
  return os.str();
}

}  // namespace wheelleg::lqr
