#include "wheelleg/planner/vertical_jump.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::planner {

using I = PlanarIndex;
using common::Range;

namespace {

constexpr int kPhases = 3;
constexpr double kInf = optim::kInfinity;
constexpr double kPi = std::numbers::pi;

VerticalJumpTask Parse(const common::ConfigSection& s) {
  VerticalJumpTask t;
  (void)s.String("task", {"vertical_jump"});
  t.apex_rise_m = s.Number("apex_rise_m", Range::Positive(2.0));
  t.start_leg_length_m = s.Number("start_leg_length_m", Range::Positive(2.0));
  t.end_leg_length_m = s.Number("end_leg_length_m", Range::Positive(2.0));
  const common::ConfigSection phases = s.Section("phases");
  const char* names[kPhases] = {"push", "flight", "landing"};
  for (int p = 0; p < kPhases; ++p) {
    const common::ConfigSection ph = phases.Section(names[p]);
    t.intervals[p] = static_cast<int>(ph.Integer("intervals", 2, 200));
    const std::vector<double> d = ph.Numbers("duration_s", 2, Range::Positive(10.0));
    if (!(d[0] < d[1])) {
      std::string value = common::FormatNumber(d[0]);
      value.insert(0, 1, '[');
      value += ", ";
      value += common::FormatNumber(d[1]);
      value += ']';
      ph.Fail("duration_s", value, "the minimum must be below the maximum");
    }
    t.duration_min_s[p] = d[0];
    t.duration_max_s[p] = d[1];
    ph.Finish();
  }
  phases.Finish();
  t.friction_coefficient = s.Number("friction_coefficient", Range::Positive(2.0));
  t.min_normal_force_n = s.NumberOr("min_normal_force_n", 0.0, Range::NonNegative(1e4));
  t.leg_force_max_n = s.Number("leg_force_max_n", Range::Positive(1e5));
  t.effort_weight = s.NumberOr("effort_weight", t.effort_weight, Range::Positive(1e6));
  t.rate_weight = s.NumberOr("rate_weight", t.rate_weight, Range::NonNegative(1e6));
  t.max_iterations = static_cast<int>(
      s.NumberOr("max_iterations", t.max_iterations, Range::Closed(1.0, 100000.0)));
  t.tolerance = s.NumberOr("tolerance", t.tolerance, Range::Positive(1.0));
  t.max_defect = s.NumberOr("max_defect", t.max_defect, Range::Positive(1.0));
  t.time_limit_s = s.NumberOr("time_limit_s", t.time_limit_s, Range::Positive(3600.0));
  s.Finish();
  return t;
}

}  // namespace

VerticalJumpTask VerticalJumpTask::FromFile(const std::string& path) {
  return Parse(common::ConfigSection::LoadFile(path));
}
VerticalJumpTask VerticalJumpTask::FromString(const std::string& yaml, const std::string& source) {
  return Parse(common::ConfigSection::FromString(yaml, source));
}

// ---------------------------------------------------------------------------------------------
// The NLP.

struct VerticalJumpPlanner::Problem final : public optim::SparseNlp {
  const PlanarModel* model;
  VerticalJumpTask task;
  dynamics::WheelLegLimits limits;
  dynamics::WheelLegParams params;
  std::array<int, kPhases> n{}, start{};
  int num_nodes = 0, num_vars = 0, num_rows = 0;
  std::vector<int> node_phase;
  std::vector<double> quad;  // trapezoid weight per node (1/2 at the phase ends)
  std::vector<int> stance_nodes;
  int liftoff = 0, touchdown = 0;  // first and last flight node
  double apex_target_m = 0.0, com_start_z_m = 0.0, com_reference_z_m = 0.0;
  std::array<double, kNi> w{};  // effort weights W
  std::vector<int> jac_rows, jac_cols, hess_rows, hess_cols;
  // Caches per node (SetPoint).
  std::vector<std::array<double, 12>> out;
  std::vector<std::array<double, 12 * kNzp>> jac;
  std::vector<std::array<double, 12>> node_weights;
  std::vector<std::array<double, kNzp * kNzp>> node_hess;
  std::vector<std::array<double, kNzp>> cross_store;  // Hessian rows (duration, node variable)

  int Dur(int p) const { return kNzp * num_nodes + p; }
  Phase Kind(int j) const { return node_phase[j] == 1 ? Phase::kFlight : Phase::kStance; }
  double H(const double* x, int p) const { return x[Dur(p)] / n[p]; }

  Problem(const PlanarModel* m, const VerticalJumpTask& t, const dynamics::WheelLegLimits& lim,
          const dynamics::WheelLegParams& par)
      : model(m), task(t), limits(lim), params(par) {
    for (int p = 0; p < kPhases; ++p) {
      n[p] = t.intervals[p];
      start[p] = num_nodes;
      for (int k = 0; k <= n[p]; ++k) {
        node_phase.push_back(p);
        quad.push_back(k == 0 || k == n[p] ? 0.5 : 1.0);
        if (p != 1) stance_nodes.push_back(num_nodes + k);
      }
      num_nodes += n[p] + 1;
    }
    liftoff = start[1];
    touchdown = start[1] + n[1];
    num_vars = kNzp * num_nodes + kPhases;
    w = {t.effort_weight / (lim.wheel_torque_max_nm * lim.wheel_torque_max_nm),
         t.effort_weight / (lim.hip_torque_max_nm * lim.hip_torque_max_nm),
         t.effort_weight / (t.leg_force_max_n * t.leg_force_max_n)};
    PlanarState s0 = StartState();
    com_start_z_m = model->CenterOfMass(s0)(1);
    // Reference of the apex: the CoM standing upright at the longest leg (jump-planning.md
    // section 7): a rise above it needs a flight, leg extension alone cannot reach it.
    s0(I::kLegLength) = par.leg_length_max_m;
    com_reference_z_m = model->CenterOfMass(s0)(1);
    apex_target_m = com_reference_z_m + t.apex_rise_m;
    out.resize(num_nodes);
    jac.resize(num_nodes);
    node_weights.resize(num_nodes);
    node_hess.resize(num_nodes);
    cross_store.resize(num_nodes);
    // Structures, once (the same emitters fill the values).
    Jacobian(nullptr, [this](int r, int c, double) {
      jac_rows.push_back(r);
      jac_cols.push_back(c);
    });
    num_rows = 0;
    for (int r : jac_rows) num_rows = std::max(num_rows, r + 1);
    Hessian(nullptr, 0.0, nullptr, [this](int r, int c, double) {
      hess_rows.push_back(r);
      hess_cols.push_back(c);
    });
  }

  PlanarState StartState() const {
    PlanarState s = PlanarState::Zero();
    s(I::kZ) = params.wheel_radius_m;
    s(I::kLegLength) = task.start_leg_length_m;
    return s;
  }

  // Rows: defects (10 per interval), continuity (2 x 10), spin (1), contact (3 per stance node),
  // apex (1). Emits (row, col, value) in a fixed order; x null: structure only.
  template <typename Emit>
  void Jacobian(const double* x, Emit&& emit) const {
    int row = 0;
    const bool v = x != nullptr;
    for (int p = 0; p < kPhases; ++p) {
      const double c = v ? 0.5 * H(x, p) : 0.0;
      for (int k = 0; k < n[p]; ++k) {
        const int a = start[p] + k, b = a + 1;
        for (int r = 0; r < kNs; ++r, ++row) {
          for (int col = 0; col < kNzp; ++col) {
            emit(row, kNzp * a + col,
                 v ? (r == col ? -1.0 : 0.0) - c * jac[a][r * kNzp + col] : 0.0);
          }
          for (int col = 0; col < kNzp; ++col) {
            emit(row, kNzp * b + col,
                 v ? (r == col ? 1.0 : 0.0) - c * jac[b][r * kNzp + col] : 0.0);
          }
          emit(row, Dur(p), v ? -(out[a][r] + out[b][r]) / (2.0 * n[p]) : 0.0);
        }
      }
    }
    for (int p = 0; p + 1 < kPhases; ++p) {
      const int e = start[p] + n[p], s = start[p + 1];
      for (int r = 0; r < kNs; ++r, ++row) {
        emit(row, kNzp * e + r, 1.0);
        emit(row, kNzp * s + r, -1.0);
      }
    }
    emit(row, kNzp * touchdown + I::kXDot, 1.0);
    emit(row, kNzp * liftoff + I::kXDot, -1.0);
    ++row;
    const double mu = task.friction_coefficient;
    for (int j : stance_nodes) {
      for (int col = 0; col < kNzp; ++col)
        emit(row, kNzp * j + col, v ? jac[j][10 * kNzp + col] : 0.0);
      ++row;
      for (int col = 0; col < kNzp; ++col) {
        emit(row, kNzp * j + col, v ? mu * jac[j][10 * kNzp + col] - jac[j][11 * kNzp + col] : 0.0);
      }
      ++row;
      for (int col = 0; col < kNzp; ++col) {
        emit(row, kNzp * j + col, v ? mu * jac[j][10 * kNzp + col] + jac[j][11 * kNzp + col] : 0.0);
      }
      ++row;
    }
    std::array<double, kNs> g{};
    if (v) model->ApexHeight(x + kNzp * liftoff, g.data(), nullptr);
    for (int col = 0; col < kNs; ++col) emit(row, kNzp * liftoff + col, g[col]);
    ++row;
    if (v) model->ComVerticalSpeed(x + kNzp * touchdown, g.data(), nullptr);
    for (int col = 0; col < kNs; ++col) emit(row, kNzp * touchdown + col, g[col]);
  }

  // Lagrangian Hessian, lower triangle: per node the 13 x 13 block and its row against its
  // phase's duration, the input-rate coupling of neighbouring nodes, the duration diagonal.
  template <typename Emit>
  void Hessian(const double* x, double sigma, const double* lambda, Emit&& emit) {
    const bool v = x != nullptr;
    std::array<double, kNs * kNs> apex_h{}, descent_h{};
    std::vector<std::array<double, kNzp>>* cross = &cross_store;
    if (v) {
      for (auto& c : cross_store) c.fill(0.0);
      for (auto& nw : node_weights) nw.fill(0.0);
      int row = 0;
      for (int p = 0; p < kPhases; ++p) {
        const double c = 0.5 * H(x, p);
        for (int k = 0; k < n[p]; ++k) {
          const int a = start[p] + k, b = a + 1;
          for (int r = 0; r < kNs; ++r, ++row) {
            node_weights[a][r] += -c * lambda[row];
            node_weights[b][r] += -c * lambda[row];
            for (int col = 0; col < kNzp; ++col) {
              (*cross)[a][col] += -lambda[row] * jac[a][r * kNzp + col] / (2.0 * n[p]);
              (*cross)[b][col] += -lambda[row] * jac[b][r * kNzp + col] / (2.0 * n[p]);
            }
          }
        }
      }
      row += 2 * kNs + 1;
      const double mu = task.friction_coefficient;
      for (int j : stance_nodes) {
        const double l1 = lambda[row], l2 = lambda[row + 1], l3 = lambda[row + 2];
        node_weights[j][10] += l1 + mu * (l2 + l3);
        node_weights[j][11] += -l2 + l3;
        row += 3;
      }
      model->ApexHeight(x + kNzp * liftoff, nullptr, apex_h.data());
      for (double& e : apex_h) e *= lambda[row];
      model->ComVerticalSpeed(x + kNzp * touchdown, nullptr, descent_h.data());
      for (double& e : descent_h) e *= lambda[row + 1];
      for (int j = 0; j < num_nodes; ++j) {
        model->WeightedHessian(Kind(j), x + kNzp * j, node_weights[j].data(), node_hess[j].data());
        const int p = node_phase[j];
        const double h = H(x, p);
        for (int i = 0; i < kNi; ++i) {
          node_hess[j][(kNs + i) * kNzp + kNs + i] += sigma * 2.0 * quad[j] * h * w[i];
          (*cross)[j][kNs + i] += sigma * 2.0 * quad[j] * w[i] * x[kNzp * j + kNs + i] / n[p];
          const bool has_prev = j > start[p], has_next = j < start[p] + n[p];
          const double rate = sigma * 2.0 * task.rate_weight * w[i];
          node_hess[j][(kNs + i) * kNzp + kNs + i] +=
              rate * ((has_prev ? 1 : 0) + (has_next ? 1 : 0));
        }
        if (j == liftoff || j == touchdown) {
          const auto& extra = j == liftoff ? apex_h : descent_h;
          for (int a = 0; a < kNs; ++a)
            for (int b = 0; b < kNs; ++b) node_hess[j][a * kNzp + b] += extra[a * kNs + b];
        }
      }
    }
    for (int j = 0; j < num_nodes; ++j) {
      for (int a = 0; a < kNzp; ++a) {
        for (int b = 0; b <= a; ++b)
          emit(kNzp * j + a, kNzp * j + b, v ? node_hess[j][a * kNzp + b] : 0.0);
      }
      for (int col = 0; col < kNzp; ++col)
        emit(Dur(node_phase[j]), kNzp * j + col, v ? (*cross)[j][col] : 0.0);
    }
    for (int j = 0; j + 1 < num_nodes; ++j) {
      if (node_phase[j] != node_phase[j + 1]) continue;
      for (int i = 0; i < kNi; ++i) {
        emit(kNzp * (j + 1) + kNs + i, kNzp * j + kNs + i,
             v ? -sigma * 2.0 * task.rate_weight * w[i] : 0.0);
      }
    }
    for (int p = 0; p < kPhases; ++p) emit(Dur(p), Dur(p), 0.0);
  }

  // SparseNlp.
  [[nodiscard]] optim::NlpDimensions dimensions() const override {
    return {num_vars, num_rows, static_cast<int>(jac_rows.size()),
            static_cast<int>(hess_rows.size())};
  }
  void JacobianStructure(int* rows, int* cols) const override {
    std::copy(jac_rows.begin(), jac_rows.end(), rows);
    std::copy(jac_cols.begin(), jac_cols.end(), cols);
  }
  void HessianStructure(int* rows, int* cols) const override {
    std::copy(hess_rows.begin(), hess_rows.end(), rows);
    std::copy(hess_cols.begin(), hess_cols.end(), cols);
  }
  void Bounds(double* lo, double* hi, double* g_lo, double* g_hi) const override {
    const double r = params.wheel_radius_m;
    for (int j = 0; j < num_nodes; ++j) {
      double* l = lo + kNzp * j;
      double* u = hi + kNzp * j;
      for (int i = 0; i < kNzp; ++i) {
        l[i] = -kInf;
        u[i] = kInf;
      }
      l[I::kTheta] = -limits.theta_max_rad;
      u[I::kTheta] = limits.theta_max_rad;
      l[I::kPhi] = -limits.phi_max_rad;
      u[I::kPhi] = limits.phi_max_rad;
      l[I::kLegLength] = params.leg_length_min_m;
      u[I::kLegLength] = params.leg_length_max_m;
      l[kNs + I::kWheelTorque] = -limits.wheel_torque_max_nm;
      u[kNs + I::kWheelTorque] = limits.wheel_torque_max_nm;
      l[kNs + I::kHipTorque] = -limits.hip_torque_max_nm;
      u[kNs + I::kHipTorque] = limits.hip_torque_max_nm;
      l[kNs + I::kLegForce] = -task.leg_force_max_n;
      u[kNs + I::kLegForce] = task.leg_force_max_n;
      if (Kind(j) == Phase::kStance) {
        l[I::kZ] = u[I::kZ] = r;
        l[I::kZDot] = u[I::kZDot] = 0.0;
      } else {
        l[I::kZ] = r;
        l[kNs + I::kWheelTorque] = u[kNs + I::kWheelTorque] = 0.0;
      }
    }
    const PlanarState s0 = StartState();
    for (int i = 0; i < kNs; ++i) lo[i] = hi[i] = s0(i);
    double* l = lo + kNzp * (num_nodes - 1);
    double* u = hi + kNzp * (num_nodes - 1);
    for (int i : {I::kXDot, I::kThetaDot, I::kLegLengthDot, I::kPhiDot, I::kTheta, I::kPhi})
      l[i] = u[i] = 0.0;
    l[I::kLegLength] = u[I::kLegLength] = task.end_leg_length_m;
    for (int p = 0; p < kPhases; ++p) {
      lo[Dur(p)] = task.duration_min_s[p];
      hi[Dur(p)] = task.duration_max_s[p];
    }
    int row = 0;
    for (; row < kNs * (n[0] + n[1] + n[2]) + 2 * kNs + 1; ++row) g_lo[row] = g_hi[row] = 0.0;
    for (std::size_t i = 0; i < stance_nodes.size(); ++i) {
      g_lo[row] = task.min_normal_force_n;
      g_hi[row++] = kInf;
      g_lo[row] = 0.0;
      g_hi[row++] = kInf;
      g_lo[row] = 0.0;
      g_hi[row++] = kInf;
    }
    g_lo[row] = g_hi[row] = apex_target_m;
    ++row;
    g_lo[row] = -kInf;  // the CoM descends at touch-down: the apex is inside the flight
    g_hi[row] = 0.0;
  }
  void SetPoint(const double* x) override {
    for (int j = 0; j < num_nodes; ++j)
      model->Derivatives(Kind(j), x + kNzp * j, out[j].data(), jac[j].data());
  }
  bool Objective(const double* x, double* f) override {
    double sum = 0.0;
    for (int j = 0; j < num_nodes; ++j) {
      const int p = node_phase[j];
      const double* u = x + kNzp * j + kNs;
      for (int i = 0; i < kNi; ++i) {
        sum += quad[j] * H(x, p) * w[i] * u[i] * u[i];
        if (j + 1 < num_nodes && node_phase[j + 1] == p) {
          const double d = u[kNzp + i] - u[i];
          sum += task.rate_weight * w[i] * d * d;
        }
      }
    }
    *f = sum;
    return std::isfinite(sum);
  }
  bool ObjectiveGradient(const double* x, double* g) override {
    std::fill(g, g + num_vars, 0.0);
    for (int j = 0; j < num_nodes; ++j) {
      const int p = node_phase[j];
      const double* u = x + kNzp * j + kNs;
      for (int i = 0; i < kNi; ++i) {
        g[kNzp * j + kNs + i] += 2.0 * quad[j] * H(x, p) * w[i] * u[i];
        g[Dur(p)] += quad[j] * w[i] * u[i] * u[i] / n[p];
        if (j + 1 < num_nodes && node_phase[j + 1] == p) {
          const double d = u[kNzp + i] - u[i];
          g[kNzp * (j + 1) + kNs + i] += 2.0 * task.rate_weight * w[i] * d;
          g[kNzp * j + kNs + i] -= 2.0 * task.rate_weight * w[i] * d;
        }
      }
    }
    return true;
  }
  bool Constraints(const double* x, double* g) override {
    int row = 0;
    for (int p = 0; p < kPhases; ++p) {
      const double c = 0.5 * H(x, p);
      for (int k = 0; k < n[p]; ++k) {
        const int a = start[p] + k, b = a + 1;
        for (int r = 0; r < kNs; ++r)
          g[row++] = x[kNzp * b + r] - x[kNzp * a + r] - c * (out[a][r] + out[b][r]);
      }
    }
    for (int p = 0; p + 1 < kPhases; ++p) {
      const int e = start[p] + n[p], s = start[p + 1];
      for (int r = 0; r < kNs; ++r) g[row++] = x[kNzp * e + r] - x[kNzp * s + r];
    }
    g[row++] = x[kNzp * touchdown + I::kXDot] - x[kNzp * liftoff + I::kXDot];
    const double mu = task.friction_coefficient;
    for (int j : stance_nodes) {
      g[row++] = out[j][10];
      g[row++] = mu * out[j][10] - out[j][11];
      g[row++] = mu * out[j][10] + out[j][11];
    }
    g[row++] = model->ApexHeight(x + kNzp * liftoff, nullptr, nullptr);
    g[row] = model->ComVerticalSpeed(x + kNzp * touchdown, nullptr, nullptr);
    return true;
  }
  bool JacobianValues(const double* x, double* values) override {
    int e = 0;
    Jacobian(x, [&](int, int, double v) { values[e++] = v; });
    return true;
  }
  bool HessianValues(const double* x, double sigma, const double* lambda, double* values) override {
    int e = 0;
    Hessian(x, sigma, lambda, [&](int, int, double v) { values[e++] = v; });
    return true;
  }

  // A physically sensible initial guess (docs/models/planar_jump.md): a constant-acceleration
  // push to the lift-off leg length with the lift-off speed of the ballistic apex, a ballistic
  // flight with the wheel lifted by a sin^2 bump, a constant-deceleration landing.
  void ColdGuess(double* x) const {
    const double g = params.gravity_mps2, r = params.wheel_radius_m;
    const PlanarParams& pp = model->params();
    const double k = (pp.mp * pp.ratio + pp.M) / pp.total_mass_kg();
    const double l_start = task.start_leg_length_m, l_end = task.end_leg_length_m;
    const double l_lo = params.leg_length_max_m - 0.01;
    const double v = std::sqrt(2.0 * g * (task.apex_rise_m + k * (params.leg_length_max_m - l_lo)));
    auto clamp_t = [&](int p, double t) {
      return std::clamp(t, task.duration_min_s[p], task.duration_max_s[p]);
    };
    const std::array<double, 3> dur = {clamp_t(0, 2.0 * (l_lo - l_start) * k / v),
                                       clamp_t(1, 2.0 * v / g),
                                       clamp_t(2, 2.0 * std::max(0.02, l_lo - l_end) * k / v)};
    for (int p = 0; p < kPhases; ++p) x[Dur(p)] = dur[p];
    const double bump_m = 0.02;
    for (int j = 0; j < num_nodes; ++j) {
      const int p = node_phase[j];
      const double t = dur[p] * (j - start[p]) / n[p], tn = t / dur[p];
      PlanarState s = PlanarState::Zero();
      double ldd = 0.0;
      if (p == 0) {
        const double a = (v / k) / dur[0];
        s(I::kLegLength) = l_start + 0.5 * a * t * t;
        s(I::kLegLengthDot) = a * t;
        ldd = a;
        s(I::kZ) = r;
      } else if (p == 1) {
        const double zc_dot = v - g * t;
        const double bump = bump_m * std::sin(kPi * tn) * std::sin(kPi * tn);
        const double bump_dot = bump_m * kPi / dur[1] * std::sin(2.0 * kPi * tn);
        // z_com = z + k L0 + M l / m (upright): keep the CoM ballistic, the wheel at r + bump.
        s(I::kZ) = r + bump;
        s(I::kZDot) = bump_dot;
        s(I::kLegLength) = l_lo + (v * t - 0.5 * g * t * t - bump) / k;
        s(I::kLegLengthDot) = (zc_dot - bump_dot) / k;
        ldd = (-g - bump_m * 2.0 * kPi * kPi / (dur[1] * dur[1]) * std::cos(2.0 * kPi * tn)) / k;
      } else {
        const double a = (v / k) / dur[2];
        s(I::kLegLength) = l_lo - (v / k) * t + 0.5 * a * t * t;
        s(I::kLegLengthDot) = -(v / k) + a * t;
        ldd = a;
        s(I::kZ) = r;
      }
      s(I::kLegLength) =
          std::clamp(s(I::kLegLength), params.leg_length_min_m, params.leg_length_max_m);
      // Leg force for the planned ddL0 (accelerations are affine in F).
      const Phase ph = Kind(j);
      PlanarState d0, d1;
      model->Dynamics(ph, s, PlanarInput(0, 0, 0), &d0);
      model->Dynamics(ph, s, PlanarInput(0, 0, 1), &d1);
      const double f = (ldd - d0(I::kLegLengthDot)) / (d1(I::kLegLengthDot) - d0(I::kLegLengthDot));
      for (int i = 0; i < kNs; ++i) x[kNzp * j + i] = s(i);
      x[kNzp * j + kNs + 0] = 0.0;
      x[kNzp * j + kNs + 1] = 0.0;
      x[kNzp * j + kNs + 2] = std::clamp(f, -task.leg_force_max_n, task.leg_force_max_n);
    }
  }
};

// ---------------------------------------------------------------------------------------------

VerticalJumpPlanner::VerticalJumpPlanner(const dynamics::WheelLegParams& params,
                                         const dynamics::WheelLegLimits& limits,
                                         const VerticalJumpTask& task)
    : model_(params), task_(task) {
  auto require_leg = [&](const char* name, double v) {
    if (!(v >= params.leg_length_min_m && v <= params.leg_length_max_m)) {
      std::string message = "planner: ";
      message += name;
      message += " = " + std::to_string(v) + " m, outside the robot's leg range [";
      message += std::to_string(params.leg_length_min_m) + ", ";
      message += std::to_string(params.leg_length_max_m) + "] m";
      throw std::invalid_argument(message);
    }
  };
  require_leg("start_leg_length_m", task.start_leg_length_m);
  require_leg("end_leg_length_m", task.end_leg_length_m);
  problem_ = std::make_unique<Problem>(&model_, task, limits, params);
  optim::IpoptOptions o;
  o.max_iterations = task.max_iterations;
  o.tolerance = task.tolerance;
  o.acceptable_tolerance = 1e-6;
  o.acceptable_iterations = 15;
  o.constraint_violation_tolerance = 0.1 * task.max_defect;
  o.acceptable_constraint_violation_tolerance = 0.1 * task.max_defect;
  o.adaptive_mu = true;
  solver_ = std::make_unique<optim::IpoptSolver>(problem_.get(), o);
  const optim::NlpDimensions d = solver_->dimensions();
  x_.assign(d.num_variables, 0.0);
  zl_.assign(d.num_variables, 0.0);
  zu_.assign(d.num_variables, 0.0);
  lambda_.assign(d.num_constraints, 0.0);
}

VerticalJumpPlanner::~VerticalJumpPlanner() = default;

void VerticalJumpPlanner::SetApexRise(double apex_rise_m) {
  task_.apex_rise_m = apex_rise_m;
  problem_->task.apex_rise_m = apex_rise_m;
  problem_->apex_target_m = problem_->com_reference_z_m + apex_rise_m;
}

JumpPlan VerticalJumpPlanner::Solve() { return Run(false); }
JumpPlan VerticalJumpPlanner::SolveWarm() { return Run(have_solution_); }

JumpPlan VerticalJumpPlanner::Run(bool warm) {
  Problem& pb = *problem_;
  if (!warm) {
    pb.ColdGuess(x_.data());
    std::fill(zl_.begin(), zl_.end(), 0.0);
    std::fill(zu_.begin(), zu_.end(), 0.0);
    std::fill(lambda_.begin(), lambda_.end(), 0.0);
  }
  optim::SolveControl control;
  control.warm_start = warm;
  control.mu_init = warm ? 1e-5 : 0.1;
  const auto t0 = std::chrono::steady_clock::now();
  control.deadline = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(task_.time_limit_s));
  const optim::SolveResult r =
      solver_->Solve(control, {x_.data(), zl_.data(), zu_.data(), lambda_.data()});
  JumpPlan plan;
  plan.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  plan.status = r.status;
  plan.iterations = r.iterations;
  plan.variables = pb.num_vars;
  plan.constraints = pb.num_rows;
  if (!r.has_solution || !r.solution_finite) return plan;
  // Residuals and violations at the returned point.
  std::vector<double> g(pb.num_rows), lo(pb.num_vars), hi(pb.num_vars), glo(pb.num_rows),
      ghi(pb.num_rows);
  pb.SetPoint(x_.data());
  pb.Constraints(x_.data(), g.data());
  pb.Bounds(lo.data(), hi.data(), glo.data(), ghi.data());
  for (int i = 0; i < pb.num_rows; ++i) {
    if (glo[i] == ghi[i]) {
      plan.max_defect = std::max(plan.max_defect, std::abs(g[i] - glo[i]));
    } else {
      plan.max_violation = std::max({plan.max_violation, glo[i] - g[i], g[i] - ghi[i]});
    }
  }
  for (int i = 0; i < pb.num_vars; ++i) {
    plan.max_violation = std::max({plan.max_violation, lo[i] - x_[i], x_[i] - hi[i]});
  }
  plan.accepted = optim::Succeeded(r.status) && plan.max_defect <= task_.max_defect &&
                  plan.max_violation <= task_.max_defect;
  if (plan.accepted) {
    have_solution_ = true;
  }
  plan.apex_height_m = model_.ApexHeight(x_.data() + kNzp * pb.liftoff, nullptr, nullptr);
  plan.apex_rise_m = plan.apex_height_m - pb.com_reference_z_m;
  for (int p = 0; p < kPhases; ++p) plan.durations_s[p] = x_[pb.Dur(p)];
  plan.states.resize(kNs, pb.num_nodes);
  plan.inputs.resize(kNi, pb.num_nodes);
  plan.min_normal_force_n = std::numeric_limits<double>::infinity();
  double t_offset = 0.0;
  for (int j = 0; j < pb.num_nodes; ++j) {
    const int p = pb.node_phase[j];
    if (j > 0 && p != pb.node_phase[j - 1]) t_offset += plan.durations_s[p - 1];
    plan.time_s.push_back(t_offset + plan.durations_s[p] * (j - pb.start[p]) / pb.n[p]);
    plan.phase.push_back(pb.Kind(j));
    plan.phase_index.push_back(p);
    for (int i = 0; i < kNs; ++i) plan.states(i, j) = x_[kNzp * j + i];
    for (int i = 0; i < kNi; ++i) plan.inputs(i, j) = x_[kNzp * j + kNs + i];
    plan.peak_leg_force_n = std::max(plan.peak_leg_force_n, std::abs(plan.inputs(2, j)));
    plan.peak_hip_torque_nm = std::max(plan.peak_hip_torque_nm, std::abs(plan.inputs(1, j)));
    if (pb.Kind(j) == Phase::kStance) {
      plan.min_normal_force_n = std::min(plan.min_normal_force_n, pb.out[j][10]);
    }
  }
  return plan;
}

PlanarState VerticalJumpPlanner::Rk4Errors(const JumpPlan& plan) const {
  PlanarState worst = PlanarState::Zero();
  const int nodes = static_cast<int>(plan.time_s.size());
  constexpr int kSub = 20;
  for (int j = 0; j + 1 < nodes; ++j) {
    if (plan.phase_index[j] != plan.phase_index[j + 1]) continue;
    const Phase ph = plan.phase[j];
    const double h = plan.time_s[j + 1] - plan.time_s[j], ds = h / kSub;
    const PlanarInput ua = plan.inputs.col(j), ub = plan.inputs.col(j + 1);
    auto u_at = [&](double tau) { return PlanarInput(ua + (ub - ua) * (tau / h)); };
    PlanarState s = plan.states.col(j);
    for (int i = 0; i < kSub; ++i) {
      const double t = i * ds;
      PlanarState k1, k2, k3, k4;
      model_.Dynamics(ph, s, u_at(t), &k1);
      model_.Dynamics(ph, s + 0.5 * ds * k1, u_at(t + 0.5 * ds), &k2);
      model_.Dynamics(ph, s + 0.5 * ds * k2, u_at(t + 0.5 * ds), &k3);
      model_.Dynamics(ph, s + ds * k3, u_at(t + ds), &k4);
      s += ds / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    worst = worst.cwiseMax((s - plan.states.col(j + 1)).cwiseAbs());
  }
  return worst;
}

}  // namespace wheelleg::planner
