#pragma once
/// @file vertical_jump.hpp
/// The vertical-jump task of issue 11: stance (push) -> flight -> stance (landing), a fixed
/// contact sequence with the three phase durations as decision variables, transcribed by
/// trapezoidal collocation of planar_model.hpp and solved by the optimisation layer
/// (optim::IpoptSolver). Derivation and layout: docs/models/planar_jump.md.
///
/// Decision variables: nodes j = 0..P-1 (each phase p has its own N_p + 1 nodes), each
/// z_j = [s_j (10); u_j (3)] (planar_model.hpp order and units), then the durations T_push,
/// T_flight, T_landing (s). Interval length of phase p: h_p = T_p / N_p.
/// Constraints:
///   defects      s_{k+1} - s_k - h_p/2 (f_k + f_{k+1}) = 0 (10 per interval; stance f for the push
///                and landing phases, flight f for the flight phase)
///   continuity   the last node of a phase = the first node of the next (states, 10 each)
///   wheel spin   dx at touch-down = dx at lift-off (the free wheel keeps its spin in flight, T =
///   0) contact      at every stance node: Fn >= min_normal_force_n, |Ft| <= mu Fn (two rows) apex
///   z_com(lift-off) + dz_com(lift-off)^2 / (2 g) = z_ref + apex_rise_m, z_ref the
///                CoM standing upright at the longest leg (jump-planning.md section 7's "CoM rise")
///                (exact for the ballistic flight of the CoM)
///   descent      dz_com(touch-down) <= 0: the apex lies inside the flight (without it the flight
///                shrinks to its minimum and the "apex" is never reached)
/// Bounds: start node at rest upright at start_leg_length_m; stance nodes z = R, dz = 0 (so the
/// wheel leaves and meets the ground with zero vertical speed: touch-down without impact, the
/// legs retract in flight to match the ground); flight nodes z >= R, T = 0; all nodes |theta|,
/// |phi| within the robot's limits, L0 within the leg range, |T|, |Tp| within the robot's
/// torque limits, |F| <= leg_force_max_n; final node at rest upright at end_leg_length_m.
/// Cost: sum_p sum_k q_k h_p u_k' W u_k + rate_weight sum (u_{k+1} - u_k)' W (u_{k+1} - u_k),
/// W = effort_weight diag(1/T_max^2, 1/Tp_max^2, 1/F_max^2), q_k trapezoidal (1/2 at the ends).
///
/// NOT in this problem yet (issue 11 asks for them): the joint torques through the five-bar VMC
/// within the motor limits and the torque-speed line; leg_force_max_n is a stand-in bound on the
/// virtual-leg force. Obstacles, steps and the other tasks are not modelled.

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "wheelleg/dynamics/wheel_leg_model.hpp"
#include "wheelleg/optim/ipopt_solver.hpp"
#include "wheelleg/planner/planar_model.hpp"

namespace wheelleg::planner {

/// A task file (strict YAML, unknown keys rejected): see config/tasks/vertical_jump_*.yaml.
struct VerticalJumpTask {
  double apex_rise_m = 0.1;          ///< CoM apex above the CoM standing upright at the longest leg
  double start_leg_length_m = 0.15;  ///< at rest at the start
  double end_leg_length_m = 0.15;    ///< at rest at the end
  std::array<int, 3> intervals = {20, 20, 20};  ///< push, flight, landing
  std::array<double, 3> duration_min_s = {0.05, 0.05, 0.05};
  std::array<double, 3> duration_max_s = {0.6, 1.0, 1.0};
  double friction_coefficient = 0.6;  ///< mu
  double min_normal_force_n = 0.0;
  double leg_force_max_n = 200.0;  ///< |F| (both legs together); stand-in for the VMC limits
  double effort_weight = 1.0;
  double rate_weight = 1e-3;
  int max_iterations = 500;
  double tolerance = 1e-8;
  double max_defect = 1e-6;    ///< acceptance: max |defect| and max constraint violation
  double time_limit_s = 10.0;  ///< wall clock of one solve (optim deadline: status kDeadline)

  /// Reads a task file; throws common::ConfigError naming the file, key, value and range.
  static VerticalJumpTask FromFile(const std::string& path);
  static VerticalJumpTask FromString(const std::string& yaml, const std::string& source);
};

struct JumpPlan {
  optim::SolveStatus status = optim::SolveStatus::kNotConverged;
  bool accepted = false;  ///< solver succeeded and max_defect, max_violation <= task.max_defect
  int iterations = 0;
  double solve_time_s = 0.0;
  int variables = 0, constraints = 0;
  double max_defect = 0.0;     ///< max |equality residual| (defects, continuity, spin, apex)
  double max_violation = 0.0;  ///< max violation of the inequalities (contact) and bounds
  double apex_height_m = 0.0;  ///< CoM apex (ballistic from lift-off), absolute
  double apex_rise_m = 0.0;    ///< apex minus the CoM standing upright at the longest leg
  std::array<double, 3> durations_s{};
  double min_normal_force_n = 0.0, peak_leg_force_n = 0.0, peak_hip_torque_nm = 0.0;
  std::vector<double> time_s;    ///< per node
  std::vector<Phase> phase;      ///< per node
  std::vector<int> phase_index;  ///< per node: 0 push, 1 flight, 2 landing
  Eigen::MatrixXd states;        ///< 10 x P
  Eigen::MatrixXd inputs;        ///< 3 x P
};

class VerticalJumpPlanner {
 public:
  /// Throws std::invalid_argument / common::ConfigError for a task the robot cannot take
  /// (a leg length outside its range, ...).
  VerticalJumpPlanner(const dynamics::WheelLegParams& params,
                      const dynamics::WheelLegLimits& limits, const VerticalJumpTask& task);
  ~VerticalJumpPlanner();
  VerticalJumpPlanner(const VerticalJumpPlanner&) = delete;
  VerticalJumpPlanner& operator=(const VerticalJumpPlanner&) = delete;

  /// Cold solve from the built-in initial guess (see docs). Never throws.
  [[nodiscard]] JumpPlan Solve();
  /// Warm solve from the previous solution (primal and dual), e.g. after a task change of
  /// apex_rise_m (SetApexRise). Falls back to a cold start if there is none.
  [[nodiscard]] JumpPlan SolveWarm();
  void SetApexRise(double apex_rise_m);

  /// RK4 re-integration of the plan's own model: from every node, 20 RK4 sub-steps with the
  /// inputs interpolated linearly (the trapezoid's input interpolant) to the next node of the
  /// phase; the largest |difference| per state entry over all intervals.
  [[nodiscard]] PlanarState Rk4Errors(const JumpPlan& plan) const;

  [[nodiscard]] const PlanarModel& model() const { return model_; }
  struct Problem;  // the SparseNlp (planner/src)

 private:
  PlanarModel model_;
  VerticalJumpTask task_;
  std::unique_ptr<Problem> problem_;
  std::unique_ptr<optim::IpoptSolver> solver_;
  std::vector<double> x_, zl_, zu_, lambda_;
  bool have_solution_ = false;
  JumpPlan Run(bool warm);
};

}  // namespace wheelleg::planner
