#pragma once
/// @file attitude.hpp
/// Body attitude and rates from the IMU: THE one place where the IMU's REP-103 frame meets the
/// dynamics model's pitch convention (docs/estimation.md section 2).
///
/// IMU frame (ROS REP-103 body frame, as the IMU driver reports it): x forward, y left, z up.
/// Euler angles are intrinsic Z-Y-X (yaw psi, then pitch, then roll), right-handed about each
/// axis, so a NOSE-UP tilt is a NEGATIVE pitch (a right-hand turn about +y tips +x down).
/// Gyro rates [rad/s] are body-frame angular velocity (omega_x, omega_y, omega_z); the
/// accelerometer gives the specific force f = a - g [m/s^2] in the body frame (reads +9.81 on z
/// when level and at rest).
///
/// Model convention (docs/models/wheel_leg.md): phi > 0 nose up, so
///     phi = -pitch_rep103,        dphi = -d(pitch_rep103)/dt,
/// with the Euler-angle rates from the body rates (Z-Y-X kinematics):
///     droll  = wx + tan(pitch) (sin(roll) wy + cos(roll) wz)
///     dpitch = cos(roll) wy - sin(roll) wz
///     dyaw   = (sin(roll) wy + cos(roll) wz) / cos(pitch)
/// roll [rad] > 0 right side down (REP-103), yaw [rad] > 0 turning left (REP-103); these are kept
/// in REP-103 because the planar model has no roll or yaw.

#include "wheelleg/estimation/status.hpp"

namespace wheelleg::estimation {

/// One IMU reading in the REP-103 body frame (see the file comment).
struct ImuSample {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;  ///< REP-103: < 0 nose up
  double yaw_rad = 0.0;
  double gyro_x_radps = 0.0;
  double gyro_y_radps = 0.0;
  double gyro_z_radps = 0.0;
  double accel_x_mps2 = 0.0;  ///< specific force, body x (forward)
  double accel_y_mps2 = 0.0;  ///< body y (left)
  double accel_z_mps2 = 0.0;  ///< body z (up)
};

/// Body attitude in the model convention plus roll/yaw (REP-103), and the body's acceleration
/// in the world (gravity removed).
struct BodyAttitude {
  double phi_rad = 0.0;              ///< model pitch, > 0 nose up (= -pitch_rep103)
  double phi_rate_radps = 0.0;       ///< dphi/dt
  double roll_rad = 0.0;             ///< REP-103
  double roll_rate_radps = 0.0;      ///< droll/dt
  double yaw_rad = 0.0;              ///< REP-103, > 0 left
  double yaw_rate_radps = 0.0;       ///< dyaw/dt
  double forward_accel_mps2 = 0.0;   ///< world horizontal acceleration along the heading [m/s^2]
  double vertical_accel_mps2 = 0.0;  ///< world vertical acceleration, > 0 up, gravity removed
};

/// Attitude, rates and world acceleration from one IMU sample. The world acceleration uses the
/// full rotation R = Rz(yaw) Ry(pitch) Rx(roll): a_W = R f_B + (0, 0, -g); forward is the
/// horizontal component along the heading (yaw), vertical is the z component.
/// kInvalidInput (out untouched) for a non-finite value, |pitch| >= 1.5 rad (Euler rates
/// singular) or a null output; kOk otherwise.
[[nodiscard]] EstimationStatus EstimateAttitude(const ImuSample& imu, double gravity_mps2,
                                                BodyAttitude* out) noexcept;

}  // namespace wheelleg::estimation
