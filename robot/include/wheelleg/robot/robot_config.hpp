#pragma once
/// @file robot_config.hpp
/// A robot description file (config/*.yaml) loaded and validated as a whole: the model
/// parameters (`dynamics:`), the actuator/state limits (`limits:`), the LQR design (`lqr:`).
/// Sections owned by other modules (`five_bar:` kinematics, `can:` drivers) are parsed by them;
/// this loader checks that no unknown top-level key is present, so a typo is an error.

#include <string>

#include "wheelleg/dynamics/wheel_leg_model.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"

namespace wheelleg::robot {

struct RobotConfig {
  std::string name;  ///< the file's `name:`
  std::string file;  ///< path it was loaded from
  dynamics::WheelLegParams dynamics;
  dynamics::WheelLegLimits limits;
  lqr::LqrDesign lqr;
};

/// Loads and validates a robot file. Throws common::ConfigError naming file, key, value, range.
RobotConfig LoadRobotConfig(const std::string& path);

}  // namespace wheelleg::robot
