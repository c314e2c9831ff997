#pragma once
/// @file robot_config.hpp
/// A robot description file (config/*.yaml) loaded and validated as a whole: the five-bar legs
/// (`five_bar:`), the model parameters (`dynamics:`), the actuator/state limits (`limits:`), the
/// LQR design (`lqr:`). The model's leg-length range must be reachable by the five-bar with the
/// leg vertical. The `can:` section belongs to the drivers and is parsed by them (the robot
/// module knows no driver code); this loader still rejects any unknown top-level key.

#include <string>

#include "wheelleg/dynamics/wheel_leg_model.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"

namespace wheelleg::robot {

struct RobotConfig {
  std::string name;  ///< the file's `name:`
  std::string file;  ///< path it was loaded from
  kinematics::FiveBarConfig five_bar;
  dynamics::WheelLegParams dynamics;
  dynamics::WheelLegLimits limits;
  lqr::LqrDesign lqr;
};

/// Loads and validates a robot file. Throws common::ConfigError naming file, key, value, range.
RobotConfig LoadRobotConfig(const std::string& path);

}  // namespace wheelleg::robot
