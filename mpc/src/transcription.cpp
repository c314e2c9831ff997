#include "wheelleg/mpc/transcription.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace wheelleg::mpc {
namespace {

/// One point's contribution to a block of 6 constraint rows: a * x_p + b * h * f_p.
struct Term {
  int point_offset;  ///< point index relative to the interval's first node
  double a;
  double b_per_h;
};

struct RowBlock {
  int num_terms;
  std::array<Term, 3> terms;
};

constexpr RowBlock kTrapezoidal = {2, {{{0, -1.0, -0.5}, {1, 1.0, -0.5}, {0, 0.0, 0.0}}}};
constexpr RowBlock kSimpsonCollocation = {
    3, {{{0, -1.0, -1.0 / 6.0}, {1, 0.0, -4.0 / 6.0}, {2, 1.0, -1.0 / 6.0}}}};
constexpr RowBlock kSimpsonInterpolation = {
    3, {{{0, -0.5, -1.0 / 8.0}, {1, 1.0, 0.0}, {2, -0.5, 1.0 / 8.0}}}};

/// Row blocks of one interval, in row order.
int Blocks(CollocationScheme scheme, const RowBlock** blocks) {
  if (scheme == CollocationScheme::kTrapezoidal) {
    blocks[0] = &kTrapezoidal;
    blocks[1] = &kTrapezoidal;  // not used (one block); set so that no slot is ever undefined
    return 1;
  }
  blocks[0] = &kSimpsonCollocation;
  blocks[1] = &kSimpsonInterpolation;
  return 2;
}

double BoundOrNone(double limit) {
  return (std::isfinite(limit) && limit < kNoBound) ? limit : kNoBound;
}

}  // namespace

const char* ToString(CollocationScheme scheme) {
  return scheme == CollocationScheme::kTrapezoidal ? "trapezoidal" : "hermite-simpson";
}

void NonlinearWheelLeg::Dynamics(const State& x, const Input& u, State* xdot) const {
  model_->Dynamics(x, u, leg_length_m_, xdot);
}
void NonlinearWheelLeg::Jacobians(const State& x, const Input& u, State* xdot, StateMatrix* fx,
                                  InputMatrix* fu) const {
  model_->Jacobians(x, u, leg_length_m_, xdot, fx, fu);
}
void NonlinearWheelLeg::WeightedHessian(const State& x, const Input& u, const State& weights,
                                        ZMatrix* hessian) const {
  model_->WeightedHessian(x, u, leg_length_m_, weights, hessian);
}

LinearWheelLeg LinearWheelLeg::Linearized(const dynamics::WheelLegModel& model,
                                          double leg_length_m) {
  StateMatrix a;
  InputMatrix b;
  model.Linearize(leg_length_m, &a, &b);
  return LinearWheelLeg(a, b);
}
void LinearWheelLeg::Dynamics(const State& x, const Input& u, State* xdot) const {
  xdot->noalias() = a_ * x;
  xdot->noalias() += b_ * u;
}
void LinearWheelLeg::Jacobians(const State& x, const Input& u, State* xdot, StateMatrix* fx,
                               InputMatrix* fu) const {
  Dynamics(x, u, xdot);
  *fx = a_;
  *fu = b_;
}
void LinearWheelLeg::WeightedHessian(const State&, const Input&, const State&,
                                     ZMatrix* hessian) const {
  hessian->setZero();
}

BoxLimits BoxLimits::From(const dynamics::WheelLegLimits& limits) {
  BoxLimits box;
  box.wheel_torque_max_nm = limits.wheel_torque_max_nm;
  box.hip_torque_max_nm = limits.hip_torque_max_nm;
  box.theta_max_rad = limits.theta_max_rad;
  box.phi_max_rad = limits.phi_max_rad;
  return box;
}

Transcription::Transcription(const TranscriptionOptions& options) : options_(options) {
  if (options.horizon_intervals < 1) {
    throw std::invalid_argument("mpc transcription: horizon_intervals = " +
                                std::to_string(options.horizon_intervals) + ", must be >= 1");
  }
  if (!(std::isfinite(options.interval_s) && options.interval_s > 0.0)) {
    throw std::invalid_argument(
        "mpc transcription: interval_s = " + std::to_string(options.interval_s) + ", must be > 0");
  }
  if (!(std::isfinite(options.first_interval_s) && options.first_interval_s >= 0.0 &&
        options.first_interval_s <= options.interval_s)) {
    throw std::invalid_argument(
        "mpc transcription: first_interval_s = " + std::to_string(options.first_interval_s) +
        ", must be in [0, interval_s]");
  }
  const int n = options.horizon_intervals;
  intervals_s_.assign(n, options.interval_s);
  if (options.first_interval_s > 0.0) {
    double h_k = options.first_interval_s;
    for (int k = 0; k < n; ++k, h_k *= 2.0) intervals_s_[k] = std::min(options.interval_s, h_k);
  }
  stride_ = options.scheme == CollocationScheme::kTrapezoidal ? 1 : 2;
  num_points_ = stride_ * n + 1;
  rows_per_interval_ = kNx * stride_;
  reference_.setZero(kNx, num_points_);
  quad_weights_.assign(num_points_, 0.0);
  point_times_s_.assign(num_points_, 0.0);
  for (int k = 0; k < n; ++k) {
    const double h = intervals_s_[k];
    const double t0 = point_times_s_[stride_ * k];
    if (stride_ == 2) point_times_s_[2 * k + 1] = t0 + 0.5 * h;
    point_times_s_[stride_ * (k + 1)] = t0 + h;
    if (stride_ == 1) {
      quad_weights_[k] += 0.5 * h;
      quad_weights_[k + 1] += 0.5 * h;
    } else {
      quad_weights_[2 * k] += h / 6.0;
      quad_weights_[2 * k + 1] += 4.0 * h / 6.0;
      quad_weights_[2 * k + 2] += h / 6.0;
    }
  }
  f_.assign(num_points_, State::Zero());
  fx_.assign(num_points_, StateMatrix::Zero());
  fu_.assign(num_points_, InputMatrix::Zero());
  prepared_w_.assign(static_cast<std::size_t>(num_variables()), 0.0);

  // Jacobian structure: per interval, per row block, per row, per term, 8 columns (dense blocks,
  // zeros kept so the pattern never changes).
  const RowBlock* blocks[2];
  const int num_blocks = Blocks(options.scheme, blocks);
  for (int k = 0; k < n; ++k) {
    for (int bl = 0; bl < num_blocks; ++bl) {
      for (int r = 0; r < kNx; ++r) {
        const int row = rows_per_interval_ * k + kNx * bl + r;
        for (int t = 0; t < blocks[bl]->num_terms; ++t) {
          const int point = stride_ * k + blocks[bl]->terms[t].point_offset;
          for (int c = 0; c < kNz; ++c) {
            jac_rows_.push_back(row);
            jac_cols_.push_back(Offset(point) + c);
          }
        }
      }
    }
  }
  for (int j = 0; j < num_points_; ++j) {
    for (int r = 0; r < kNz; ++r) {
      for (int c = 0; c <= r; ++c) {
        hess_rows_.push_back(Offset(j) + r);
        hess_cols_.push_back(Offset(j) + c);
      }
    }
  }
}

void Transcription::SetWeights(const StateMatrix& q, const Eigen::Matrix2d& r,
                               const StateMatrix& p_terminal) {
  q_ = 0.5 * (q + q.transpose());
  r_ = 0.5 * (r + r.transpose());
  p_ = 0.5 * (p_terminal + p_terminal.transpose());
}

void Transcription::Bounds(double* w_lo, double* w_hi) const {
  using Ix = dynamics::WheelLegIndex;
  const double th = BoundOrNone(limits_.theta_max_rad);
  const double ph = BoundOrNone(limits_.phi_max_rad);
  const double wt = BoundOrNone(limits_.wheel_torque_max_nm);
  const double hp = BoundOrNone(limits_.hip_torque_max_nm);
  for (int j = 0; j < num_points_; ++j) {
    double* lo = w_lo + Offset(j);
    double* hi = w_hi + Offset(j);
    for (int i = 0; i < kNz; ++i) {
      lo[i] = -kNoBound;
      hi[i] = kNoBound;
    }
    if (j == 0) {
      for (int i = 0; i < kNx; ++i) lo[i] = hi[i] = x0_(i);
    } else {
      lo[Ix::kTheta] = -th;
      hi[Ix::kTheta] = th;
      lo[Ix::kPhi] = -ph;
      hi[Ix::kPhi] = ph;
    }
    lo[kNx + Ix::kWheelTorque] = -wt;
    hi[kNx + Ix::kWheelTorque] = wt;
    lo[kNx + Ix::kHipTorque] = -hp;
    hi[kNx + Ix::kHipTorque] = hp;
  }
}

void Transcription::Prepare(const double* w) {
  for (int j = 0; j < num_points_; ++j) {
    const Eigen::Map<const State> x(w + Offset(j));
    const Eigen::Map<const Input> u(w + Offset(j) + kNx);
    model_->Jacobians(x, u, &f_[j], &fx_[j], &fu_[j]);
  }
  std::copy(w, w + num_variables(), prepared_w_.begin());
  prepared_valid_ = true;
}

void Transcription::EnsurePrepared(const double* w) {
  if (prepared_valid_ &&
      std::memcmp(w, prepared_w_.data(), sizeof(double) * prepared_w_.size()) == 0) {
    return;
  }
  Prepare(w);
}

double Transcription::Objective(const double* w) const {
  double total = 0.0;
  for (int j = 0; j < num_points_; ++j) {
    const State dx = Eigen::Map<const State>(w + Offset(j)) - reference_.col(j);
    const Eigen::Map<const Input> u(w + Offset(j) + kNx);
    total += quad_weights_[j] * (dx.dot(q_ * dx) + u.dot(r_ * u));
  }
  const int last = num_points_ - 1;
  const State dx = Eigen::Map<const State>(w + Offset(last)) - reference_.col(last);
  return total + dx.dot(p_ * dx);
}

void Transcription::ObjectiveGradient(const double* w, double* gradient) const {
  for (int j = 0; j < num_points_; ++j) {
    const State dx = Eigen::Map<const State>(w + Offset(j)) - reference_.col(j);
    const Eigen::Map<const Input> u(w + Offset(j) + kNx);
    Eigen::Map<State> gx(gradient + Offset(j));
    Eigen::Map<Input> gu(gradient + Offset(j) + kNx);
    gx.noalias() = (2.0 * quad_weights_[j]) * (q_ * dx);
    gu.noalias() = (2.0 * quad_weights_[j]) * (r_ * u);
    if (j == num_points_ - 1) gx.noalias() += 2.0 * (p_ * dx);
  }
}

void Transcription::DefectBlock(const double* w, int k, int block, State* defect) const {
  const RowBlock* blocks[2] = {nullptr, nullptr};
  const int num_blocks = Blocks(options_.scheme, blocks);
  defect->setZero();
  if (block < 0 || block >= num_blocks) return;
  const double h = intervals_s_[k];
  for (int t = 0; t < blocks[block]->num_terms; ++t) {
    const Term& term = blocks[block]->terms[t];
    const int point = stride_ * k + term.point_offset;
    *defect += term.a * Eigen::Map<const State>(w + Offset(point)) + (term.b_per_h * h) * f_[point];
  }
}

void Transcription::Constraints(const double* w, double* c) const {
  State defect;
  for (int k = 0; k < options_.horizon_intervals; ++k) {
    for (int bl = 0; bl < stride_; ++bl) {
      DefectBlock(w, k, bl, &defect);
      Eigen::Map<State>(c + rows_per_interval_ * k + kNx * bl) = defect;
    }
  }
}

void Transcription::JacobianStructure(int* rows, int* cols) const {
  for (std::size_t i = 0; i < jac_rows_.size(); ++i) {
    rows[i] = jac_rows_[i];
    cols[i] = jac_cols_[i];
  }
}

void Transcription::JacobianValues(double* values) const {
  const RowBlock* blocks[2];
  const int num_blocks = Blocks(options_.scheme, blocks);
  int idx = 0;
  for (int k = 0; k < options_.horizon_intervals; ++k) {
    const double h = intervals_s_[k];
    for (int bl = 0; bl < num_blocks; ++bl) {
      for (int r = 0; r < kNx; ++r) {
        for (int t = 0; t < blocks[bl]->num_terms; ++t) {
          const Term& term = blocks[bl]->terms[t];
          const int point = stride_ * k + term.point_offset;
          const double b = term.b_per_h * h;
          for (int c = 0; c < kNx; ++c) {
            values[idx++] = (r == c ? term.a : 0.0) + b * fx_[point](r, c);
          }
          for (int c = 0; c < kNu; ++c) values[idx++] = b * fu_[point](r, c);
        }
      }
    }
  }
}

void Transcription::HessianStructure(int* rows, int* cols) const {
  for (std::size_t i = 0; i < hess_rows_.size(); ++i) {
    rows[i] = hess_rows_[i];
    cols[i] = hess_cols_[i];
  }
}

void Transcription::HessianValues(const double* w, double objective_factor, const double* lambda,
                                  double* values) {
  for (int j = 0; j < num_points_; ++j) PointHessianValues(j, w, objective_factor, lambda, values);
}

void Transcription::PointHessianValues(int j, const double* w, double objective_factor,
                                       const double* lambda, double* values) const {
  const RowBlock* blocks[2];
  const int num_blocks = Blocks(options_.scheme, blocks);
  // Multiplier weights on f_j: sum over the row blocks that contain point j of b * lambda.
  State weights = State::Zero();
  const int k_min = j == 0 ? 0 : (j - 1) / stride_;
  const int k_max = std::min(options_.horizon_intervals - 1, j / stride_);
  for (int k = k_min; k <= k_max; ++k) {
    const int first = stride_ * k;
    const double h = intervals_s_[k];
    for (int bl = 0; bl < num_blocks; ++bl) {
      for (int t = 0; t < blocks[bl]->num_terms; ++t) {
        const Term& term = blocks[bl]->terms[t];
        if (first + term.point_offset != j || term.b_per_h == 0.0) continue;
        weights += (term.b_per_h * h) *
                   Eigen::Map<const State>(lambda + rows_per_interval_ * k + kNx * bl);
      }
    }
  }
  ZMatrix block;
  model_->WeightedHessian(Eigen::Map<const State>(w + Offset(j)),
                          Eigen::Map<const Input>(w + Offset(j) + kNx), weights, &block);
  const double s = 2.0 * objective_factor * quad_weights_[j];
  block.topLeftCorner<kNx, kNx>() += s * q_;
  block.bottomRightCorner<kNu, kNu>() += s * r_;
  if (j == num_points_ - 1) block.topLeftCorner<kNx, kNx>() += (2.0 * objective_factor) * p_;
  int idx = kPointHessianNonzeros * j;
  for (int r = 0; r < kNz; ++r) {
    for (int c = 0; c <= r; ++c) values[idx++] = block(r, c);
  }
}

double Transcription::MaxDefect(const double* w) {
  EnsurePrepared(w);
  double worst = 0.0;
  State defect;
  for (int k = 0; k < options_.horizon_intervals; ++k) {
    for (int bl = 0; bl < stride_; ++bl) {
      DefectBlock(w, k, bl, &defect);
      worst = std::max(worst, defect.cwiseAbs().maxCoeff());
    }
  }
  return worst;
}

}  // namespace wheelleg::mpc
