#pragma once
/// @file mjcf_model.hpp
/// MJCF (MuJoCo XML) of a wheel-legged robot generated from its robot file, and the naming
/// convention an external MJCF must follow to be loaded by MujocoPlant::LoadExternal. The
/// mapping from the lumped model's parameters to the MuJoCo bodies: docs/sim.md.
///
/// Frames. World: x forward, y left, z up (MuJoCo's default gravity along -z), ground plane
/// z = 0. Body `base`: origin at the hip midpoint M (middle of A and E), x along A->E (forward),
/// z up, y to the robot's left. Every hinge axis is +y of the base, so a positive joint angle
/// turns +x towards -z: the five-bar angles of kinematics/five_bar.hpp (measured from +x
/// towards the five-bar +y = down) increase with the MuJoCo joint angle on BOTH legs, and a
/// positive wheel angle rolls the robot forward. A five-bar point (px, py) is (px - l5/2, y_side,
/// -py) in the base frame.
///
/// Names (`<side>` is `left` or `right`; MuJoCo names are unique per object type, so a joint, its
/// actuator and a body may share a name):
///   bodies     base, thigh_rear_<side> (A->B), shank_rear_<side> (B->C, carries the wheel),
///              thigh_front_<side> (E->D), shank_front_<side> (D->C), wheel_<side>
///   joints     root (free, on base), hip_rear_<side> (hinge at A: phi1),
///              hip_front_<side> (hinge at E: phi4), knee_rear_<side> (at B), knee_front_<side>
///              (at D), wheel_<side> (hinge at C on shank_rear)
///   actuators  hip_rear_<side>, hip_front_<side>, wheel_<side>: `motor` on the joint of the same
///              name, gear 1, ctrlrange = the torque limit
///   equality   loop_<side>: `connect` of shank_rear_<side> and shank_front_<side> at C
///   sites      imu (on base; x forward, y left, z up: ROS REP-103), c_rear_<side> (C on
///              shank_rear), c_front_<side> (C on shank_front)
///   sensors    imu_quat (framequat of imu), imu_gyro (gyro), imu_accel (accelerometer),
///              q_<joint> and dq_<joint> (jointpos, jointvel) for the six motor joints
///   camera     side (robot's right side, looking along +y, tracking the centre of mass)
///   geoms      the wheel tyre is a cylinder of the wheel body; ground plane `floor`
/// The hinge axes must be +y of the base at qpos0 and the joint anchors must reproduce the robot
/// file's link lengths (checked at load, see MujocoPlant::LoadExternal).

#include <array>
#include <string>
#include <string_view>

#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::sim {

/// Options of the generated model that the robot file does not contain. Defaults are documented
/// in docs/sim.md; 0 means "derived from the robot file" where stated.
struct SimModelOptions {
  double timestep_s = 0.001;            ///< MuJoCo step, (0, 0.01]
  double half_track_m = 0.0;            ///< wheel centre plane to the mid plane; 0: 3 R
  double wheel_width_m = 0.0;           ///< tyre width; 0: 0.5 R
  double reference_leg_length_m = 0.0;  ///< L0 of the pose written as qpos0; 0: mid-range
  double ground_friction = 1.0;         ///< sliding friction coefficient, (0, 10]
  double hip_armature_kgm2 = 0.0;       ///< rotor inertia added to each hip joint, >= 0
  double hip_damping_nms = 0.0;         ///< viscous damping of each hip joint, >= 0
  double knee_damping_nms = 0.0;        ///< of each passive knee, >= 0
  double wheel_damping_nms = 0.0;       ///< of each wheel joint, >= 0
  int offscreen_width_px = 640;         ///< offscreen buffer (caps the render size)
  int offscreen_height_px = 480;

  /// Throws common::ConfigError naming the field, its value and the allowed range.
  void Validate() const;
};

/// The MJCF text of `robot` (validated RobotConfig). Throws common::ConfigError if an option is
/// invalid or the reference leg length is not reachable with the leg vertical.
std::string GenerateMjcf(const robot::RobotConfig& robot, const SimModelOptions& options = {});

/// The two sides, in the order used by every per-side array of this module.
inline constexpr std::array<std::string_view, 2> kSideNames = {"left", "right"};
inline constexpr int kLeft = 0;
inline constexpr int kRight = 1;

}  // namespace wheelleg::sim
