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

}  // namespace wheelleg::kinematics
