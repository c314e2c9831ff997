#include "wheelleg/robot/robot_config.hpp"

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::robot {

RobotConfig LoadRobotConfig(const std::string& path) {
  const common::ConfigSection root = common::ConfigSection::LoadFile(path);
  RobotConfig c;
  c.file = path;
  c.name = root.String("name");
  if (c.name.empty()) root.Fail("name", "(empty)", "must be a non-empty robot name");
  c.dynamics = dynamics::WheelLegParams::FromConfig(root.Section("dynamics"));
  c.limits = dynamics::WheelLegLimits::FromConfig(root.Section("limits"));
  c.lqr = lqr::LqrDesign::FromConfig(root.Section("lqr"));
  // Sections read by other modules' loaders.
  root.MarkRead("five_bar");
  root.MarkRead("can");
  root.Finish();
  return c;
}

}  // namespace wheelleg::robot
