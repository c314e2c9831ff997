#pragma once
/// @file leg_state.hpp
/// THE place that defines how the five-bar leg maps to the dynamics model's state
/// (dynamics/include/wheelleg/dynamics/wheel_leg_model.hpp), how motor readings map to the
/// five-bar joint angles, and the left/right mirroring. Figure and derivation: docs/kinematics.md.
///
/// Frames. World side view seen from the robot's left: x forward, z up. The five-bar frame of
/// five_bar.hpp is fixed to the body: x along A->E (forward), y down. With the body pitched by phi
/// (> 0 nose-up, counter-clockwise in this view), the virtual leg C - M = L0 (cos phi0, sin phi0)
/// in the five-bar frame is, in the world,
///     L0 (cos(phi0 - phi), -sin(phi0 - phi)),
/// and the dynamics model writes it as L0 (-sin theta, -cos theta). Hence
///     theta = phi0 - pi/2 - phi,      dtheta = dphi0 - dphi.
/// Checks: a vertical leg (phi0 = pi/2) on an upright body gives theta = 0; pitching the body
/// nose-up with the leg fixed in the body gives theta = -phi; the hip joint angle of the model,
/// alpha = theta + phi, is phi0 - pi/2.
///
/// Torque. The model's Tp acts on the leg in the theta-increasing sense and on the body in the
/// phi-increasing sense (reaction). Its power is Tp dtheta + Tp dphi = Tp (dtheta + dphi) =
/// Tp dphi0, so the five-bar's virtual torque conjugate to phi0 IS the model's Tp, sign +1, and
/// the hip motors deliver it through T = J^T (F, Tp). (The lumped model's Tp is the sum over both
/// legs; each leg gets its share.)
///
/// Motors. Each hip motor reports its own shaft angle q [rad] and speed [rad/s] in its own
/// positive sense. The five-bar joint angle is
///     phi = zero_offset_rad + direction * q,  dphi = direction * dq,  T_motor = direction * T_phi
/// (the last from power T_motor dq = T_phi dphi). Joint 1 is the rear motor A (phi1), joint 4 the
/// front motor E (phi4), on both sides.
///
/// Mirroring. Both legs use the five-bar frame seen from the robot's LEFT side. The right leg is
/// the mirror image of the left one: the same motor, mounted on the other side, turns the other
/// way when seen from the left, so a mirrored right joint has the left joint's zero_offset_rad
/// and the opposite direction. This assumes both sides' encoder zeros were set at the same
/// (mirror-image) pose; otherwise give the right side explicitly in the config.

#include <Eigen/Core>
#include <numbers>

#include "wheelleg/kinematics/five_bar.hpp"

namespace wheelleg::kinematics {

/// theta [rad] (dynamics convention) from the five-bar phi0 [rad] and the body pitch phi [rad].
constexpr double ThetaFromPhi0(double phi0_rad, double body_pitch_rad) noexcept {
  return phi0_rad - std::numbers::pi / 2.0 - body_pitch_rad;
}
/// phi0 [rad] that gives the leg angle theta [rad] at body pitch phi [rad] (for leg commands).
constexpr double Phi0FromTheta(double theta_rad, double body_pitch_rad) noexcept {
  return theta_rad + std::numbers::pi / 2.0 + body_pitch_rad;
}

/// The leg state the controller needs.
struct LegState {
  double leg_length_m = 0.0;         ///< L0
  double leg_length_rate_mps = 0.0;  ///< dL0/dt (J row 0 . dq)
  double phi0_rad = 0.0;             ///< five-bar virtual-leg angle
  double phi0_rate_radps = 0.0;      ///< dphi0/dt (J row 1 . dq)
  double theta_rad = 0.0;            ///< dynamics-model leg angle from vertical
  double theta_rate_radps = 0.0;     ///< its rate
};

/// Leg state from a pose, the joint speeds dq = (dphi1, dphi4) [rad/s] and the body pitch [rad]
/// and pitch rate [rad/s] (IMU, dynamics convention). Uses pose.jacobian (regularised near a
/// singularity; check the Forward status).
LegState LegStateFromPose(const FiveBarPose& pose, const Eigen::Vector2d& dq_radps,
                          double body_pitch_rad, double body_pitch_rate_radps) noexcept;

/// Which leg.
enum class LegSide { kLeft, kRight };

/// Mounting of one hip motor: phi = zero_offset_rad + direction * q.
struct JointMounting {
  double zero_offset_rad = 0.0;
  double direction = 1.0;  ///< +1 or -1
};

/// Mounting of the two hip motors of one leg.
struct LegMounting {
  JointMounting joint1;  ///< rear motor A -> phi1
  JointMounting joint4;  ///< front motor E -> phi4

  /// The mirror image (right from left): same offsets, opposite directions.
  [[nodiscard]] LegMounting Mirrored() const noexcept;
  /// Five-bar joint angles [rad] from motor angles (joint1, joint4) [rad].
  [[nodiscard]] JointVector JointFromMotor(const Eigen::Vector2d& motor_angle_rad) const noexcept;
  /// Motor angles [rad] that put the joints at q [rad].
  [[nodiscard]] Eigen::Vector2d MotorFromJoint(const JointVector& q_rad) const noexcept;
  /// Joint speeds [rad/s] from motor speeds [rad/s].
  [[nodiscard]] Eigen::Vector2d JointRateFromMotor(
      const Eigen::Vector2d& motor_speed_radps) const noexcept;
  /// Motor torques [N*m] that produce the five-bar joint torques (T1, T2) [N*m].
  [[nodiscard]] Eigen::Vector2d MotorTorqueFromJoint(
      const Eigen::Vector2d& joint_torque_nm) const noexcept;
  /// Five-bar joint torques [N*m] from measured motor torques [N*m].
  [[nodiscard]] Eigen::Vector2d JointTorqueFromMotor(
      const Eigen::Vector2d& motor_torque_nm) const noexcept;
};

}  // namespace wheelleg::kinematics
