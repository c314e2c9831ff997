#pragma once
/// @file leg_estimate.hpp
/// Per-leg state from the five-bar joint readings and the body attitude, and the wheel odometry
/// of that leg (docs/estimation.md sections 3 and 4).
///
/// Inputs are already in the five-bar joint sense of kinematics/five_bar.hpp (phi1 rear motor A,
/// phi4 front motor E, both legs seen from the robot's LEFT side); the motor -> joint mapping
/// (zero offsets, directions, mirroring) is owned by drivers/kinematics::LegMounting, not here.
/// The wheel speed is the wheel's rate RELATIVE TO ITS STATOR, > 0 when it turns the way that
/// rolls the robot forward (clockwise seen from the left), already in that sense.
///
/// Wheel odometry. The wheel motor's stator is fixed to one link of the leg (WheelStatorLink):
/// that link's angle psi in the five-bar frame (measured clockwise in the side view, like all
/// five-bar angles) turns in the world at dpsi - dphi (the five-bar frame turns with the body,
/// counter-clockwise by phi). The wheel's world (clockwise) rate is w_rel + dpsi - dphi, and
/// rolling without slip gives the axle speed (the model's dx, per side)
///     v_axle = R (w_rel + dpsi - dphi).                                       (E3.1)
/// For the virtual leg (psi = phi0) this is R (w_rel + dtheta). The hip (body) speed adds the
/// leg's motion, from x_hip = x + L0 sin(theta):
///     v_hip = v_axle + dL0 sin(theta) + L0 dtheta cos(theta).                 (E3.2)

#include <Eigen/Core>

#include "wheelleg/estimation/attitude.hpp"
#include "wheelleg/estimation/status.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/kinematics/leg_state.hpp"

namespace wheelleg::estimation {

/// Which link carries the wheel motor's stator.
enum class WheelStatorLink {
  kVirtualLeg,  ///< psi = phi0 (a motor on a rigid leg, or the usual approximation)
  kLink2,       ///< psi = phi2 (the rear shank BC ends at the axle)
  kLink3,       ///< psi = phi3 (the front shank DC)
};

/// One leg's readings (five-bar joint sense; see the file comment).
struct LegReading {
  Eigen::Vector2d joint_angle_rad{0.0, 0.0};   ///< (phi1, phi4)
  Eigen::Vector2d joint_rate_radps{0.0, 0.0};  ///< (dphi1, dphi4)
  Eigen::Vector2d joint_torque_nm{0.0, 0.0};   ///< measured (T1, T2), conjugate to (phi1, phi4)
  double wheel_rate_radps = 0.0;               ///< wheel relative to its stator, > 0 forward
  double wheel_torque_nm = 0.0;                ///< measured, model sense (> 0 drives forward)
};

/// One leg's estimate.
struct LegEstimate {
  kinematics::FiveBarPose pose;
  kinematics::LegState state;    ///< L0, dL0, phi0, dphi0, theta, dtheta
  double stator_rate_radps = 0;  ///< dpsi of the stator link in the five-bar frame
  double axle_speed_mps = 0.0;   ///< (E3.1), the model's dx for this side
  double hip_speed_mps = 0.0;    ///< (E3.2)
  kinematics::FiveBarStatus kinematics_status = kinematics::FiveBarStatus::kInvalidInput;
};

/// Rates (dphi2, dphi3) [rad/s] of the shanks from the joint rates, by differentiating the loop
/// closure B + l2 e(phi2) = D + l3 e(phi3) (docs/estimation.md eq. E3.3). Uses the regularised
/// knee sine of the pose (bounded near the singularity).
Eigen::Vector2d ShankRates(const kinematics::FiveBarGeometry& geometry,
                           const kinematics::FiveBarPose& pose,
                           const Eigen::Vector2d& joint_rate_radps,
                           double singular_sin_min) noexcept;

/// Leg state and odometry of one leg. kInvalidInput for non-finite input, a non-positive wheel
/// radius or a null output (out untouched); kSingular when Forward finds no pose (unreachable or
/// invalid joint angles; out untouched). kOk otherwise (out->kinematics_status tells
/// kNearSingular/kJointLimit apart). Allocation-free.
[[nodiscard]] EstimationStatus EstimateLeg(const kinematics::FiveBar& leg, WheelStatorLink stator,
                                           double wheel_radius_m, const LegReading& reading,
                                           const BodyAttitude& attitude, LegEstimate* out) noexcept;

/// Body (hip) speed measurement from the legs that are on the ground: the mean of their
/// hip_speed_mps. Returns false (and leaves *speed untouched) when no leg is on the ground.
bool BodySpeedFromWheels(const LegEstimate& left, bool left_on_ground, const LegEstimate& right,
                         bool right_on_ground, double* speed_mps) noexcept;

}  // namespace wheelleg::estimation
