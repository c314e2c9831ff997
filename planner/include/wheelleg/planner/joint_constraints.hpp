#pragma once
/// @file joint_constraints.hpp
/// The hip motors' limits as exact, differentiable NLP constraints at one node of a plan, for
/// ONE leg: the lumped model's leg force F and hip torque Tp (planar_model.hpp, sums over two
/// equal legs in a planar motion) are split equally, (F/2, Tp/2) per leg.
///
/// Mapping (the one the report planner::ComputeJointLoads uses too):
///   phi0  = theta + pi/2 + phi, dphi0 = dtheta + dphi   (kinematics/leg_state.hpp, its owner)
///   (phi1, phi4) = five-bar IK of (L0, phi0) in the assembly mode; J = d(L0, phi0)/d(phi1, phi4)
///   tau = (tau1, tau4) = J^T (F/2, Tp/2)   [N*m]   (virtual work, kinematics/five_bar.hpp)
///   w   = (w1, w4)     = J^-1 (dL0, dphi0) [rad/s] (the joint speeds, J dq = (dL0, dphi0))
/// Joint 1 is the rear hip motor A (phi1), joint 4 the front hip motor E (phi4); tau_i and w_i
/// are in the joint sense (five-bar frame), so tau_i w_i > 0 is the motor delivering power.
///
/// Rows (kRows = 6); rows 0-3 each within [-torque_max_nm, torque_max_nm]:
///   0 "hip torque 1"          tau1
///   1 "hip torque 4"          tau4
///   2 "torque-speed line 1"   tau1 + k w1
///   3 "torque-speed line 4"   tau4 + k w4,    k = torque_max_nm / no_load_speed_radps
/// rows 4-5 the joint angles of the IK within the five-bar's joint limits (the robot file's
/// five_bar.phi1_limits_rad / phi4_limits_rad, kinematics::JointLimits, five-bar frame):
///   4 "hip angle 1"           phi1 in [phi1_min_rad, phi1_max_rad]
///   5 "hip angle 4"           phi4 in [phi4_min_rad, phi4_max_rad]
/// phi_i is moved by whole turns into the window of its limits (as FiveBar::Inverse does; a
/// constant shift, so the derivatives are those of the closed form).
/// Rows 2-3 are the DC-motor voltage envelope: with winding resistance R, torque and back-EMF
/// constants Kt, Ke and a supply limit |V| <= Vmax, V = R tau / Kt + Ke w gives
/// tau + (Kt Ke / R) w = (Kt / R) V in [-T_stall, T_stall], T_stall = Kt Vmax / R, and
/// Kt Ke / R = T_stall / w_nl (w_nl = Vmax / Ke, the no-load speed). Using torque_max_nm in
/// place of T_stall puts the line through (0, torque_max) and (w_nl, 0): at or inside the true
/// one whenever torque_max <= T_stall (conservative). Source of the model:
/// shared/reference/jump-planning.md section 4 (the torque-speed line the literature uses) and
/// section 7 (tau(w) = tau_max max(0, 1 - w / w_nl)); docs/models/joint_constraints.md.
/// no_load_speed_radps = +infinity (not given in the robot file) makes k = 0: rows 2-3 then
/// repeat rows 0-1.
///
/// Derivatives are exact (forward-mode dual numbers of dynamics/dual.hpp through the one closed
/// form of kinematics/five_bar_generic.hpp; nested duals for the Hessian). Near the knee
/// singularity the five-bar's regularised J is used (five_bar.hpp): values and derivatives stay
/// bounded, the derivatives are those of the regularised J. Reachability is checked by
/// Evaluate (false), the joint limits by the bounds of rows 4-5.
/// Evaluation is const, noexcept, allocation-free.

#include <array>

#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/planner/planar_model.hpp"

namespace wheelleg::planner {

/// Per hip motor, from the robot file (five_bar.joint_torque_max_nm and
/// five_bar.joint_no_load_speed_radps; JointMotorLimitsOf).
struct JointMotorLimits {
  double torque_max_nm;        ///< |tau_i| bound [N*m], > 0
  double no_load_speed_radps;  ///< joint speed of the torque-speed line at zero torque, > 0
                               ///< (+infinity: no speed line)
};

/// The limits the robot file gives the five-bar.
[[nodiscard]] JointMotorLimits JointMotorLimitsOf(const kinematics::FiveBarParams& params);

class JointConstraints {
 public:
  static constexpr int kRows = 6;
  static constexpr int kTorqueRows = 4;  ///< rows 0-3: torques and torque-speed lines
  static constexpr int kAngleRow1 = 4;   ///< phi1 in [phi1_min_rad, phi1_max_rad]
  static constexpr int kAngleRow4 = 5;   ///< phi4 in [phi4_min_rad, phi4_max_rad]

  /// Throws common::ConfigError (source "parameters") when torque_max_nm is not finite and
  /// positive or no_load_speed_radps is not positive.
  JointConstraints(const kinematics::FiveBar& leg, const JointMotorLimits& limits);

  [[nodiscard]] const JointMotorLimits& limits() const { return limits_; }

  /// [-torque_max_nm, torque_max_nm] for rows 0-3, the five-bar's joint limits
  /// (leg.params().limits: five_bar.phi1_limits_rad, phi4_limits_rad) for rows 4-5 (kRows each).
  void Bounds(double* lower, double* upper) const;

  /// z = [s (10); u (3)] in planar_model.hpp order. g: kRows; jac: kRows x kNzp row-major (may
  /// be null). Returns false (outputs unspecified) if the pose is not reachable (IK fails, or a
  /// non-finite result); never throws, allocation-free.
  bool Evaluate(const double* z, double* g, double* jac) const noexcept;

  /// sum_r w_r d2 g_r / dz2, kNzp x kNzp row-major, symmetric. Returns false as Evaluate.
  bool WeightedHessian(const double* z, const double* w, double* hess) const noexcept;

  /// The joint torques tau (2: joint 1, joint 4) [N*m] and speeds w (2) [rad/s] of the mapping
  /// above, in double (what the rows are made of; planner::ComputeJointLoads reports these).
  bool JointTorqueAndSpeed(const double* z, double* torque_nm, double* speed_radps) const noexcept;

  /// Which of the kNzp entries of z any row depends on (theta, L0, phi, their rates, Tp, F).
  static std::array<bool, kNzp> DependsOn();

  /// "hip torque 1", "hip torque 4", "torque-speed line 1", "torque-speed line 4",
  /// "hip angle 1", "hip angle 4"; "" if out of range.
  static const char* RowName(int row);

 private:
  kinematics::FiveBarParams params_;
  JointMotorLimits limits_;
  double slope_nm_per_radps_;  ///< k = torque_max / no_load_speed
};

}  // namespace wheelleg::planner
