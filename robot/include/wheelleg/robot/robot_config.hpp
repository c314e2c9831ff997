#pragma once
/// @file robot_config.hpp
/// A robot description file (config/*.yaml), loaded and validated as a WHOLE by one loader that
/// every command uses: the five-bar legs (`five_bar:`), which motor drives which joint (`legs:`),
/// the model parameters (`dynamics:`), the actuator/state limits (`limits:`), the LQR design
/// (`lqr:`) and the CAN buses and motors (`can:`, parsed by drivers::CanConfig). Nothing in the
/// file is left unchecked because a command does not need it: a duplicate key anywhere, an
/// unknown key, a bad value in any section, or an inconsistency between sections is an error.
///
/// Cross-section checks (each a ConfigError naming both keys):
///   - the model's leg-length range is reachable by the five-bar with the leg vertical;
///   - every motor named in `legs:` exists in can.motors, drives one joint only, and every
///     can.motors entry drives a joint;
///   - each hip motor's torque_limit_nm covers five_bar.joint_torque_max_nm (else the driver
///     would clip one joint of a VMC command and turn the leg's force);
///   - the lumped limits.wheel_torque_max_nm, split equally over the two wheels, is within each
///     wheel motor's torque_limit_nm;
///   - the lumped limits.hip_torque_max_nm, half per leg, plus the static support force of the
///     body, fits the five-bar joint torque bound through J^T at every leg length of the range;
///   - a DM hip motor's MIT position range covers its joint's limits in motor angle.
///
/// Sign convention (one owner). drivers::MotorConfig `direction` and `zero_offset_rad` map each
/// motor's own sense to the joint's: joint = direction * motor + zero_offset_rad (the same sign
/// for velocity and torque). For a hip motor the joint is the five-bar angle phi1 (joint1, rear
/// motor A) or phi4 (joint4, front motor E) of kinematics/leg_state.hpp, in the same five-bar
/// frame for both legs; for a wheel motor positive is rolling the robot forward (the model's x
/// increasing, its wheel torque T > 0). So the runtime reads phi1 = joint1 motor's position_rad,
/// commands joint torque T1 as that motor's torque, and a wheel's share of T (T / 2) as the wheel
/// motor's torque, with no further sign anywhere. docs/robots.md has the bring-up check.

#include <array>
#include <cstddef>
#include <string>
#include <string_view>

#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/dynamics/wheel_leg_model.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"
#include "wheelleg/kinematics/leg_state.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/control_config.hpp"

namespace wheelleg::robot {

/// The three motors of one leg.
enum class LegJoint { kJoint1, kJoint4, kWheel };

/// "joint1_motor", "joint4_motor", "wheel_motor" (the `legs:` keys).
[[nodiscard]] std::string_view KeyOf(LegJoint joint) noexcept;

/// The motors of one leg (`legs.left` / `legs.right`), resolved against can.motors.
struct LegMotors {
  std::array<std::string, 3> names;      ///< indexed by LegJoint
  std::array<std::size_t, 3> indices{};  ///< into RobotConfig::can.motors, indexed by LegJoint

  [[nodiscard]] const std::string& name(LegJoint j) const {
    return names[static_cast<std::size_t>(j)];
  }
  [[nodiscard]] std::size_t index(LegJoint j) const { return indices[static_cast<std::size_t>(j)]; }
};

struct RobotConfig {
  std::string name;  ///< the file's `name:`
  std::string file;  ///< path (or source name) it was loaded from
  kinematics::FiveBarConfig five_bar;
  dynamics::WheelLegParams dynamics;
  dynamics::WheelLegLimits limits;
  lqr::LqrDesign lqr;
  drivers::CanConfig can;
  std::array<LegMotors, 2> legs;  ///< [0] left, [1] right
  /// The optional `control:` section (control_config.hpp), robot-dependent defaults resolved.
  ControlConfig control;

  [[nodiscard]] const LegMotors& leg(kinematics::LegSide side) const {
    return legs[side == kinematics::LegSide::kLeft ? 0 : 1];
  }
  /// The CAN motor driving one joint of one leg.
  [[nodiscard]] const drivers::MotorConfig& motor(kinematics::LegSide side, LegJoint j) const {
    return can.motors[leg(side).index(j)];
  }
  /// The control loop period [s]: 1 / can.loop_rate_hz.
  [[nodiscard]] double loop_period_s() const { return 1.0 / can.loop_rate_hz; }
};

/// One motor's own-sense output-shaft angle [rad] -> joint sense, through the drivers' mapping
/// (drivers::DmToJoint, which every protocol uses after its unit conversion).
[[nodiscard]] double JointAngleFromMotor(const drivers::MotorConfig& m, double motor_rad) noexcept;
/// Its inverse: the motor's own-sense angle [rad] that puts the joint at `joint_rad`.
[[nodiscard]] double MotorAngleFromJoint(const drivers::MotorConfig& m, double joint_rad) noexcept;
/// The motor's own-sense torque [N*m] that gives the joint torque `joint_nm`.
[[nodiscard]] double MotorTorqueFromJoint(const drivers::MotorConfig& m, double joint_nm) noexcept;

struct LoadOptions {
  /// Reject a bus above can.max_bus_load (false: for `wheelleg can budget`, which reports it).
  bool check_bus_load = true;
};

/// Loads and validates a robot file. Throws common::ConfigError naming file, key, value, range
/// (the first problem found; `wheelleg check` lists all of them, see robot_check.hpp).
RobotConfig LoadRobotConfig(const std::string& path, const LoadOptions& options = {});

/// The same from YAML text (`source_name` stands for the file in messages). Malformed YAML of
/// any kind is a common::ConfigError, never another exception.
RobotConfig LoadRobotConfigFromString(const std::string& yaml_text, const std::string& source_name,
                                      const LoadOptions& options = {});

}  // namespace wheelleg::robot
