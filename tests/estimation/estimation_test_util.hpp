#pragma once
// Shared fixtures of the estimation tests: the DM-balanceV1 leg from config/dm_balance.yaml.
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"

namespace wheelleg::estimation::test {

inline kinematics::FiveBarParams DmLegParams() {
  const auto file = common::ConfigSection::LoadFile("config/dm_balance.yaml");
  return kinematics::FiveBarConfig::FromConfig(file.Section("five_bar")).params;
}

}  // namespace wheelleg::estimation::test
