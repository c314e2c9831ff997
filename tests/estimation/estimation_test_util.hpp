#pragma once
// Shared fixtures of the estimation tests: the DM-balanceV1 leg from config/dm_balance.yaml.
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"

namespace wheelleg::estimation::test {

/// Loaded once per test binary (the tests run from the source directory).
inline kinematics::FiveBarParams DmLegParams() {
  static const kinematics::FiveBarParams params = [] {
    const auto file = common::ConfigSection::LoadFile("config/dm_balance.yaml");
    return kinematics::FiveBarConfig::FromConfig(file.Section("five_bar")).params;
  }();
  return params;
}

}  // namespace wheelleg::estimation::test
