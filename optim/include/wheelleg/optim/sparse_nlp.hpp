#pragma once
/// @file sparse_nlp.hpp
/// The sparse nonlinear program every optimisation client of wheelleg hands to the solver
/// (ipopt_solver.hpp): the MPC's collocation problem (mpc/) and the planner's (planner/).
///
///   minimise f(x)  subject to  g_lo <= g(x) <= g_hi,  x_lo <= x <= x_hi,
///   x in R^n, g: R^n -> R^m.
///
/// Structure is declared once: dimensions() and the sparsity patterns of the constraint
/// Jacobian and of the Lagrangian Hessian must not change over the object's lifetime. The solver
/// reads the patterns ONCE, when it is constructed, checks them and keeps them; afterwards only
/// values are asked for (in the order of the pattern). Bounds are values too: they are read at
/// the start of every solve (e.g. the MPC's fixed initial state), their count is fixed.
///
/// Conventions:
///   - indices are 0-based (C style); Jacobian entry e is d g_{rows[e]} / d x_{cols[e]};
///   - the Hessian pattern is the LOWER triangle (rows[e] >= cols[e]) of
///     sigma * d2f/dx2 + sum_i lambda_i d2 g_i/dx2; duplicate entries are summed;
///   - an infinite bound is +-kInfinity (Ipopt's 1e20), equality: lo == hi;
///   - SetPoint(x) is called whenever x changed, before any evaluation at that x (the `new_x`
///     of Ipopt); evaluations may use what it cached;
///   - evaluations return false on an evaluation error (the solver then shortens its step or
///     stops); they allocate nothing and never throw (the solver treats a throw as an internal
///     error, but a real-time client must not rely on that).
/// Units are the client's: the solver is unit-agnostic.

namespace wheelleg::optim {

/// The solver's "infinite" bound (|bound| >= kInfinity means none).
inline constexpr double kInfinity = 1e20;

struct NlpDimensions {
  int num_variables = 0;      ///< n
  int num_constraints = 0;    ///< m
  int jacobian_nonzeros = 0;  ///< entries of the Jacobian pattern
  int hessian_nonzeros = 0;   ///< entries of the Hessian pattern (lower triangle)
};

class SparseNlp {
 public:
  virtual ~SparseNlp() = default;

  /// Fixed for the object's lifetime.
  [[nodiscard]] virtual NlpDimensions dimensions() const = 0;
  /// Jacobian pattern (jacobian_nonzeros entries each); read once by the solver.
  virtual void JacobianStructure(int* rows, int* cols) const = 0;
  /// Hessian pattern, lower triangle (hessian_nonzeros entries each); read once by the solver.
  virtual void HessianStructure(int* rows, int* cols) const = 0;
  /// Variable bounds (n each) and constraint bounds (m each); read at the start of each solve.
  virtual void Bounds(double* x_lo, double* x_hi, double* g_lo, double* g_hi) const = 0;

  /// x changed: evaluate and cache what the evaluations below share.
  virtual void SetPoint(const double* x) = 0;
  virtual bool Objective(const double* x, double* f) = 0;
  virtual bool ObjectiveGradient(const double* x, double* gradient) = 0;
  virtual bool Constraints(const double* x, double* g) = 0;
  /// Values in the order of JacobianStructure.
  virtual bool JacobianValues(const double* x, double* values) = 0;
  /// Values in the order of HessianStructure: sigma d2f + sum_i lambda_i d2g_i (lower triangle).
  virtual bool HessianValues(const double* x, double sigma, const double* lambda,
                             double* values) = 0;
};

/// Primal-dual iterate buffers of one problem, owned by the caller: the starting point on entry
/// to a solve, the solver's last iterate on return (x and z_lower / z_upper n each, lambda m).
/// Bound multipliers are >= 0 (z_lower for x >= x_lo, z_upper for x <= x_hi); lambda is the
/// multiplier of g in the Lagrangian f + lambda' g (Ipopt's sign).
struct NlpIterate {
  double* x = nullptr;
  double* z_lower = nullptr;
  double* z_upper = nullptr;
  double* lambda = nullptr;
};

}  // namespace wheelleg::optim
