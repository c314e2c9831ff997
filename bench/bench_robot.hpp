#pragma once
// The robot every benchmark runs on: the seed's DM-balance preset, loaded once.
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::bench {

inline const robot::RobotConfig& DmBalance() {
  static const robot::RobotConfig cfg =
      robot::LoadRobotConfig(WHEELLEG_SOURCE_DIR "/config/dm_balance.yaml");
  return cfg;
}

}  // namespace wheelleg::bench
