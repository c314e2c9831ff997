#pragma once
// Shared fixtures of the kinematics tests: the two presets read from config/ and a dense grid of
// their workspaces.
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"

namespace wheelleg::kinematics::test {

inline FiveBarConfig LoadPreset(const std::string& path) {
  const auto file = common::ConfigSection::LoadFile(path);
  return FiveBarConfig::FromConfig(file.Section("five_bar"));
}

inline const std::vector<std::string>& PresetFiles() {
  static const std::vector<std::string> files{"config/dm_balance.yaml", "config/rm_infantry.yaml"};
  return files;
}

/// n x n grid over the joint-limit box.
inline std::vector<JointVector> JointGrid(const FiveBarParams& p, int n) {
  std::vector<JointVector> q;
  const auto& l = p.limits;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < n; ++k) {
      q.emplace_back(l.phi1_min_rad + (l.phi1_max_rad - l.phi1_min_rad) * i / (n - 1),
                     l.phi4_min_rad + (l.phi4_max_rad - l.phi4_min_rad) * k / (n - 1));
    }
  }
  return q;
}

}  // namespace wheelleg::kinematics::test
