#include "wheelleg/planner/joint_loads.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "wheelleg/kinematics/leg_state.hpp"

namespace wheelleg::planner {

JointLoads ComputeJointLoads(const kinematics::FiveBar& leg, const JumpPlan& plan) {
  using I = PlanarIndex;
  JointLoads r;
  const int nodes = static_cast<int>(plan.states.cols());
  r.torque_nm.setZero(2, nodes);
  r.speed_radps.setZero(2, nodes);
  r.angle_rad.setZero(2, nodes);
  const double limit = leg.params().joint_torque_max_nm;
  for (int j = 0; j < nodes; ++j) {
    const double l0 = plan.states(I::kLegLength, j);
    const double phi0 =
        kinematics::Phi0FromTheta(plan.states(I::kTheta, j), plan.states(I::kPhi, j));
    kinematics::JointVector q;
    kinematics::FiveBarPose pose;
    if (leg.Inverse(l0, phi0, &q) != kinematics::FiveBarStatus::kOk ||
        leg.Forward(q, &pose) != kinematics::FiveBarStatus::kOk) {
      r.ok = false;
      continue;
    }
    const Eigen::Vector2d virtual_force(0.5 * plan.inputs(I::kLegForce, j),
                                        0.5 * plan.inputs(I::kHipTorque, j));
    const Eigen::Vector2d virtual_rate(plan.states(I::kLegLengthDot, j),
                                       plan.states(I::kThetaDot, j) + plan.states(I::kPhiDot, j));
    r.angle_rad.col(j) = q;
    r.torque_nm.col(j) = pose.jacobian.transpose() * virtual_force;
    r.speed_radps.col(j) = pose.jacobian.partialPivLu().solve(virtual_rate);
    const double peak = r.torque_nm.col(j).cwiseAbs().maxCoeff();
    r.peak_joint_torque_nm = std::max(r.peak_joint_torque_nm, peak);
    r.peak_joint_speed_radps =
        std::max(r.peak_joint_speed_radps, r.speed_radps.col(j).cwiseAbs().maxCoeff());
    if (peak > limit) ++r.nodes_over_torque_limit;
  }
  return r;
}

}  // namespace wheelleg::planner
