#pragma once
/// @file balance_controller.hpp
/// The test's stand-in controller on the MuJoCo plant (not the product runtime): the lumped LQR
/// u = -K(L0) X of lqr/ at one leg length, its torques split half per side, and a PD on each
/// leg's length through the VMC of kinematics/ (F = F_gravity + kp (L_ref - L0) - kd dL0,
/// T_joint = J^T (F, Tp / 2 +- T_split)), an anti-split PD on theta_left - theta_right (the
/// lumped model has one leg; on the robot the difference mode is an unstable inverted pendulum
/// that the equal torques of a lumped LQR do not see) and a yaw-rate damping through the wheels.
/// Both vanish in a symmetric motion. X comes from the plant's SENSORS through kinematics/ (joint
/// angles
/// -> five-bar FK -> L0, phi0; IMU quaternion and gyro -> phi, dphi; theta = phi0 - pi/2 - phi),
/// except x and dx, which come from the ground truth (no odometry here). Used by tests/sim and
/// bench/sim_bench.cpp.

#include <Eigen/Geometry>
#include <cmath>

#include "wheelleg/kinematics/leg_state.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim::testing {

/// phi (dynamics convention, > 0 nose up) and dphi from the REP-103 IMU: nose-up is a negative
/// rotation about the IMU's y axis, so phi = -pitch and dphi = -gyro_y (level roll assumed).
inline void PitchFromImu(const SensorReadings& s, double* phi_rad, double* dphi_radps) {
  const Eigen::Vector3d x_axis = s.imu_orientation_WI * Eigen::Vector3d::UnitX();
  *phi_rad = std::atan2(x_axis.z(), std::hypot(x_axis.x(), x_axis.y()));
  *dphi_radps = -s.imu_gyro_radps_I.y();
}

/// Leg states of both legs from the sensors (kinematics/ conventions).
struct SensedState {
  dynamics::WheelLegState x = dynamics::WheelLegState::Zero();  ///< theta/dtheta: mean of legs
  std::array<kinematics::LegState, 2> legs{};
  std::array<kinematics::FiveBarPose, 2> poses{};
  bool ok = true;
};

inline SensedState SenseState(const MujocoPlant& plant, const SensorReadings& s,
                              const GroundTruth& truth) {
  SensedState out;
  double phi = 0.0, dphi = 0.0;
  PitchFromImu(s, &phi, &dphi);
  using I = dynamics::WheelLegIndex;
  for (int i = 0; i < 2; ++i) {
    const kinematics::JointVector q(s.legs[i].phi1_rad, s.legs[i].phi4_rad);
    const kinematics::FiveBarStatus st = plant.five_bar().Forward(q, &out.poses[i]);
    if (!kinematics::HasResult(st)) out.ok = false;
    out.legs[i] = kinematics::LegStateFromPose(
        out.poses[i], Eigen::Vector2d(s.legs[i].phi1_rate_radps, s.legs[i].phi4_rate_radps), phi,
        dphi);
    out.x[I::kTheta] += 0.5 * out.legs[i].theta_rad;
    out.x[I::kThetaDot] += 0.5 * out.legs[i].theta_rate_radps;
  }
  out.x[I::kX] = truth.state[I::kX];
  out.x[I::kXDot] = truth.state[I::kXDot];
  out.x[I::kPhi] = phi;
  out.x[I::kPhiDot] = dphi;
  return out;
}

/// The controller. `lqr_on` false: u = 0 (only the leg-length PD, "motors off" for balance).
class BalanceController {
 public:
  BalanceController(const MujocoPlant& plant, const lqr::WheelLegGain& gain, double leg_length_m,
                    bool lqr_on)
      : robot_(&plant.robot()), lqr_on_(lqr_on) {
    SetLegLength(leg_length_m, gain);
  }

  /// New leg-length reference [m] and the gain for it (the gains below follow L0).
  void SetLegLength(double leg_length_m, const lqr::WheelLegGain& gain) {
    gain_ = gain;
    leg_length_m_ = leg_length_m;
    const auto& dyn = robot_->dynamics;
    // Each leg carries half the body and half of its own mass above the axle; PD at 30 rad/s,
    // critically damped, on that mass.
    const double m_leg = 0.5 * dyn.body_mass_kg + 0.25 * dyn.leg_mass_kg;
    gravity_force_n_ = m_leg * dyn.gravity_mps2;
    kp_ = m_leg * 30.0 * 30.0;
    kd_ = m_leg * 2.0 * 30.0;
    // Split mode: each side's half body toppling on its leg (stiffness m g L0), inertia m L0^2;
    // the PD makes it 5 times stiffer than gravity and damps it at 0.7.
    const double m_half = 0.5 * dyn.body_mass_kg;
    const double topple = m_half * dyn.gravity_mps2 * leg_length_m;
    split_kp_ = 5.0 * topple;
    split_kd_ = 2.0 * 0.7 * std::sqrt(4.0 * topple * m_half * leg_length_m * leg_length_m);
    yaw_kd_ = 0.05 * split_kd_ / leg_length_m * dyn.wheel_radius_m;
  }

  /// One control step between Step1 and Step2. Returns false if the state could not be sensed.
  bool Update(MujocoPlant* plant, dynamics::WheelLegInput* u_out = nullptr) {
    plant->ReadSensors(&sensors_);
    plant->GetGroundTruth(&truth_);
    JointTorques t{};
    if (!Compute(*plant, sensors_, truth_, &t, u_out)) return false;
    return plant->SetJointTorques(t) == SimStatus::kOk;
  }

  /// The control law on given readings (the SIL test feeds it MotorBus + SimImu values; only
  /// x and dx are taken from `truth`: the ground truth, or odometry). Returns false if the state
  /// could not be sensed.
  bool Compute(const MujocoPlant& plant, const SensorReadings& sensors, const GroundTruth& truth,
               JointTorques* torques, dynamics::WheelLegInput* u_out = nullptr) const {
    const SensedState st = SenseState(plant, sensors, truth);
    if (!st.ok) return false;
    dynamics::WheelLegInput u = dynamics::WheelLegInput::Zero();
    if (lqr_on_) u = -gain_ * st.x;
    if (u_out != nullptr) *u_out = u;
    JointTorques& t = *torques;
    const double split = -split_kp_ * (st.legs[0].theta_rad - st.legs[1].theta_rad) -
                         split_kd_ * (st.legs[0].theta_rate_radps - st.legs[1].theta_rate_radps);
    const double yaw_rate = sensors.imu_gyro_radps_I.z();  // > 0 turning left
    for (int i = 0; i < 2; ++i) {
      const double sign = i == 0 ? 1.0 : -1.0;  // left +, right -
      const double f = gravity_force_n_ + kp_ * (leg_length_m_ - st.legs[i].leg_length_m) -
                       kd_ * st.legs[i].leg_length_rate_mps;
      Eigen::Vector2d joint = Eigen::Vector2d::Zero();
      const kinematics::FiveBarStatus vs =
          plant.five_bar().VirtualToJoint(st.poses[i], f, 0.5 * u[1] + sign * split, &joint);
      if (!kinematics::HasResult(vs)) return false;
      t[i].hip_rear_nm = joint[0];
      t[i].hip_front_nm = joint[1];
      t[i].wheel_nm = 0.5 * u[0] + sign * yaw_kd_ * yaw_rate;  // left forward stops a left turn
    }
    return true;
  }

  [[nodiscard]] const SensorReadings& sensors() const { return sensors_; }
  [[nodiscard]] const GroundTruth& truth() const { return truth_; }

 private:
  const robot::RobotConfig* robot_;
  lqr::WheelLegGain gain_ = lqr::WheelLegGain::Zero();
  double leg_length_m_ = 0.0;
  bool lqr_on_;
  double gravity_force_n_ = 0.0, kp_ = 0.0, kd_ = 0.0;
  double split_kp_ = 0.0, split_kd_ = 0.0, yaw_kd_ = 0.0;
  SensorReadings sensors_;
  GroundTruth truth_;
};

}  // namespace wheelleg::sim::testing
