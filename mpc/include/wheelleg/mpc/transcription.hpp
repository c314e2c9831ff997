#pragma once
/// @file transcription.hpp
/// Direct collocation of the wheel-leg model over a horizon of N intervals of length h: the NLP
/// the MPC hands to Ipopt, written without any Ipopt type so it can be tested on its own. The
/// Ipopt adapter (CollocationTnlp in mpc/src/mpc_controller.cpp) forwards every TNLP callback to
/// these functions. Derivation and layout: docs/mpc.md.
///
/// Decision variables w: points j = 0..P-1, each z_j = [x_j (6); u_j (2)] at w[8j .. 8j+7],
/// state and input order and units of dynamics/wheel_leg_model.hpp (rad, rad/s, m, m/s, rad,
/// rad/s; N*m, N*m).
///   trapezoidal:      P = N + 1, point j is node k = j.
///   Hermite-Simpson:  P = 2N + 1, node k is point 2k, the midpoint of interval k is point 2k+1
///                     (separated form: midpoint state and input are free variables).
/// Constraints c(w) = 0:
///   trapezoidal, rows 6k..6k+5:  x_{k+1} - x_k - h/2 (f_k + f_{k+1})
///   Hermite-Simpson, rows 12k..12k+5:   x_{k+1} - x_k - h/6 (f_k + 4 f_m + f_{k+1})
///                    rows 12k+6..12k+11: x_m - (x_k + x_{k+1})/2 - h/8 (f_k - f_{k+1})
/// Intervals h_k (uniform or graded, see TranscriptionOptions), h = h_k in the defects above.
/// Objective: sum_j q_j [(x_j - r_j)' Q (x_j - r_j) + u_j' R u_j] + (x_N - r_N)' P (x_N - r_N),
/// q_j the trapezoidal (h/2, h, ..., h, h/2) or Simpson (h/6, 4h/6, h/3, ..., h/6) weights
/// (summed per interval with its own h_k), so the
/// sum approximates the integral of the LQR's running cost over the horizon T = N h.
/// Bounds: x_0 fixed to the measured state (lb = ub); |theta|, |phi| and |T|, |Tp| bounded at the
/// other points (a non-finite limit means "no bound", passed to Ipopt as +-1e20).

#include <Eigen/Core>
#include <vector>

#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::mpc {

using State = dynamics::WheelLegState;
using Input = dynamics::WheelLegInput;
using StateMatrix = dynamics::WheelLegStateMatrix;
using InputMatrix = dynamics::WheelLegInputMatrix;
using ZMatrix = dynamics::WheelLegZMatrix;

inline constexpr int kNx = dynamics::kWheelLegNx;
inline constexpr int kNu = dynamics::kWheelLegNu;
inline constexpr int kNz = kNx + kNu;
/// Ipopt's "infinite" bound.
inline constexpr double kNoBound = 1e20;

enum class CollocationScheme { kTrapezoidal, kHermiteSimpson };
const char* ToString(CollocationScheme scheme);

/// The model behind the transcription: dx/dt = f(x, u) with exact derivatives. Implementations
/// are const, allocate nothing and never throw.
class CollocationModel {
 public:
  virtual ~CollocationModel() = default;
  virtual void Dynamics(const State& x, const Input& u, State* xdot) const = 0;
  virtual void Jacobians(const State& x, const Input& u, State* xdot, StateMatrix* fx,
                         InputMatrix* fu) const = 0;
  /// sum_r weights_r d2 f_r / dz2, z = [x; u].
  virtual void WeightedHessian(const State& x, const Input& u, const State& weights,
                               ZMatrix* hessian) const = 0;
};

/// The nonlinear wheel-leg model at a settable leg length (metres).
class NonlinearWheelLeg final : public CollocationModel {
 public:
  NonlinearWheelLeg(const dynamics::WheelLegModel& model, double leg_length_m)
      : model_(&model), leg_length_m_(leg_length_m) {}
  void set_leg_length_m(double leg_length_m) { leg_length_m_ = leg_length_m; }
  [[nodiscard]] double leg_length_m() const { return leg_length_m_; }
  void Dynamics(const State& x, const Input& u, State* xdot) const override;
  void Jacobians(const State& x, const Input& u, State* xdot, StateMatrix* fx,
                 InputMatrix* fu) const override;
  void WeightedHessian(const State& x, const Input& u, const State& weights,
                       ZMatrix* hessian) const override;

 private:
  const dynamics::WheelLegModel* model_;
  double leg_length_m_;
};

/// The linear model dx/dt = A x + B u (e.g. the wheel-leg model linearized upright).
class LinearWheelLeg final : public CollocationModel {
 public:
  LinearWheelLeg(const StateMatrix& a, const InputMatrix& b) : a_(a), b_(b) {}
  /// The wheel-leg model linearized at X = 0, u = 0 at leg length L0.
  static LinearWheelLeg Linearized(const dynamics::WheelLegModel& model, double leg_length_m);
  void Dynamics(const State& x, const Input& u, State* xdot) const override;
  void Jacobians(const State& x, const Input& u, State* xdot, StateMatrix* fx,
                 InputMatrix* fu) const override;
  void WeightedHessian(const State& x, const Input& u, const State& weights,
                       ZMatrix* hessian) const override;
  [[nodiscard]] const StateMatrix& a() const { return a_; }
  [[nodiscard]] const InputMatrix& b() const { return b_; }

 private:
  StateMatrix a_;
  InputMatrix b_;
};

/// Interval lengths: uniform h = interval_s, or (first_interval_s > 0) graded
/// h_k = min(interval_s, first_interval_s * 2^k): short intervals first, where the first input
/// is decided and the fast closed-loop modes live, long ones later (docs/mpc.md, "grid").
struct TranscriptionOptions {
  int horizon_intervals = 20;  ///< N
  double interval_s = 0.02;    ///< h (the longest interval)
  CollocationScheme scheme = CollocationScheme::kTrapezoidal;
  double first_interval_s = 0.0005;  ///< 0: uniform grid
};

/// Box limits used as NLP bounds (non-finite: unbounded).
struct BoxLimits {
  double wheel_torque_max_nm = kNoBound;
  double hip_torque_max_nm = kNoBound;
  double theta_max_rad = kNoBound;
  double phi_max_rad = kNoBound;
  static BoxLimits From(const dynamics::WheelLegLimits& limits);
};

/// The collocation NLP. Sizes and sparsity are fixed at construction; SetProblem changes only
/// numbers (initial state, reference, weights, bounds), so Ipopt sees one structure forever.
/// Evaluation functions allocate nothing (all buffers are members).
class Transcription {
 public:
  /// Throws std::invalid_argument if N < 1 or h is not positive and finite.
  explicit Transcription(const TranscriptionOptions& options);

  [[nodiscard]] const TranscriptionOptions& options() const { return options_; }
  [[nodiscard]] int num_points() const { return num_points_; }
  [[nodiscard]] int num_variables() const { return kNz * num_points_; }
  [[nodiscard]] int num_constraints() const {
    return rows_per_interval_ * options_.horizon_intervals;
  }
  [[nodiscard]] int jacobian_nonzeros() const { return static_cast<int>(jac_rows_.size()); }
  [[nodiscard]] int hessian_nonzeros() const { return static_cast<int>(hess_rows_.size()); }
  /// Points per interval (1 trapezoidal, 2 Hermite-Simpson): node k is point k * stride.
  [[nodiscard]] int stride() const { return stride_; }
  /// Time of point j from the first node, seconds.
  [[nodiscard]] double PointTime(int j) const { return point_times_s_[j]; }
  /// Length of interval k, seconds.
  [[nodiscard]] double IntervalLength(int k) const { return intervals_s_[k]; }
  /// Horizon T = sum of the intervals, seconds.
  [[nodiscard]] double horizon_s() const { return point_times_s_.back(); }
  /// Quadrature weight q_j of point j (seconds).
  [[nodiscard]] double QuadratureWeight(int j) const { return quad_weights_[j]; }

  /// Everything that changes between solves. The model must outlive the transcription's use.
  /// Also forgets the point cached by Prepare (call it again after changing the model object).
  void SetModel(const CollocationModel* model) {
    model_ = model;
    prepared_valid_ = false;
  }
  void SetWeights(const StateMatrix& q, const Eigen::Matrix2d& r, const StateMatrix& p_terminal);
  void SetInitialState(const State& x0) { x0_ = x0; }
  void SetLimits(const BoxLimits& limits) { limits_ = limits; }
  /// Reference state at point j (all points): r_j.
  void SetReference(int j, const State& r) { reference_.col(j) = r; }
  [[nodiscard]] State Reference(int j) const { return reference_.col(j); }

  /// Variable bounds (w_lo, w_hi of length num_variables()).
  void Bounds(double* w_lo, double* w_hi) const;
  /// Evaluates and caches f, df/dx, df/du at every point of w (call before the functions below
  /// when w changed; the `new_x` flag of Ipopt).
  void Prepare(const double* w);
  /// Prepare(w) unless the cache already holds exactly this w (bitwise) from a Prepare since the
  /// last SetModel: the same cache either way, without re-evaluating the model at the same point
  /// (the MPC checks the defects and builds K_mpc at Ipopt's last point). Assumes the model
  /// object did not change since that Prepare (SetModel after changing it).
  void EnsurePrepared(const double* w);
  [[nodiscard]] double Objective(const double* w) const;
  void ObjectiveGradient(const double* w, double* gradient) const;
  /// Defects (needs Prepare(w)).
  void Constraints(const double* w, double* c) const;
  void JacobianStructure(int* rows, int* cols) const;
  /// Jacobian values in the order of JacobianStructure (needs Prepare(w)).
  void JacobianValues(double* values) const;
  /// Lower triangle (row >= col) of each point's 8 x 8 block.
  void HessianStructure(int* rows, int* cols) const;
  /// Values of the Lagrangian Hessian sigma * d2 J + sum_i lambda_i d2 c_i (lower triangle).
  void HessianValues(const double* w, double objective_factor, const double* lambda,
                     double* values);
  /// The entries of point j's block alone (kPointHessianNonzeros values, written to
  /// values[kPointHessianNonzeros * j ...]; the other entries untouched): the same numbers
  /// HessianValues writes there.
  void PointHessianValues(int j, const double* w, double objective_factor, const double* lambda,
                          double* values) const;
  /// Hessian entries per point (the lower triangle of an 8 x 8 block).
  static constexpr int kPointHessianNonzeros = kNz * (kNz + 1) / 2;
  /// max |c_i(w)| (EnsurePrepared(w)).
  double MaxDefect(const double* w);

  /// Offset of point j's block in w.
  static int Offset(int j) { return kNz * j; }

 private:
  /// Row block `block` (0 or, Hermite-Simpson, 1) of interval k's defect (needs Prepare(w)).
  void DefectBlock(const double* w, int k, int block, State* defect) const;
  TranscriptionOptions options_;
  int stride_ = 1;
  int num_points_ = 0;
  int rows_per_interval_ = 0;
  const CollocationModel* model_ = nullptr;
  StateMatrix q_ = StateMatrix::Zero();
  Eigen::Matrix2d r_ = Eigen::Matrix2d::Zero();
  StateMatrix p_ = StateMatrix::Zero();
  State x0_ = State::Zero();
  BoxLimits limits_;
  Eigen::Matrix<double, kNx, Eigen::Dynamic> reference_;
  std::vector<double> quad_weights_;
  std::vector<double> intervals_s_;
  std::vector<double> point_times_s_;
  // Per-point cache.
  std::vector<State> f_;
  std::vector<StateMatrix> fx_;
  std::vector<InputMatrix> fu_;
  std::vector<double> prepared_w_;  // the w of the last Prepare (valid: since the last SetModel)
  bool prepared_valid_ = false;
  // Structures (built once).
  std::vector<int> jac_rows_, jac_cols_;
  std::vector<int> hess_rows_, hess_cols_;
};

}  // namespace wheelleg::mpc
