#include "wheelleg/kinematics/leg_state.hpp"

namespace wheelleg::kinematics {

LegState LegStateFromPose(const FiveBarPose& pose, const Eigen::Vector2d& dq_radps,
                          double body_pitch_rad, double body_pitch_rate_radps) noexcept {
  LegState s;
  const Eigen::Vector2d rate = pose.jacobian * dq_radps;  // eq. 4.2.11
  s.leg_length_m = pose.leg_length_m;
  s.leg_length_rate_mps = rate[0];
  s.phi0_rad = pose.phi0_rad;
  s.phi0_rate_radps = rate[1];
  s.theta_rad = ThetaFromPhi0(pose.phi0_rad, body_pitch_rad);
  s.theta_rate_radps = rate[1] - body_pitch_rate_radps;
  return s;
}

LegMounting LegMounting::Mirrored() const noexcept {
  LegMounting m = *this;
  m.joint1.direction = -joint1.direction;
  m.joint4.direction = -joint4.direction;
  return m;
}

JointVector LegMounting::JointFromMotor(const Eigen::Vector2d& motor_angle_rad) const noexcept {
  return {joint1.zero_offset_rad + joint1.direction * motor_angle_rad[0],
          joint4.zero_offset_rad + joint4.direction * motor_angle_rad[1]};
}

Eigen::Vector2d LegMounting::MotorFromJoint(const JointVector& q_rad) const noexcept {
  // direction is +-1, so dividing by it is multiplying by it.
  return {joint1.direction * (q_rad[0] - joint1.zero_offset_rad),
          joint4.direction * (q_rad[1] - joint4.zero_offset_rad)};
}

Eigen::Vector2d LegMounting::JointRateFromMotor(
    const Eigen::Vector2d& motor_speed_radps) const noexcept {
  return {joint1.direction * motor_speed_radps[0], joint4.direction * motor_speed_radps[1]};
}

Eigen::Vector2d LegMounting::MotorTorqueFromJoint(
    const Eigen::Vector2d& joint_torque_nm) const noexcept {
  return {joint1.direction * joint_torque_nm[0], joint4.direction * joint_torque_nm[1]};
}

Eigen::Vector2d LegMounting::JointTorqueFromMotor(
    const Eigen::Vector2d& motor_torque_nm) const noexcept {
  return {joint1.direction * motor_torque_nm[0], joint4.direction * motor_torque_nm[1]};
}

}  // namespace wheelleg::kinematics
