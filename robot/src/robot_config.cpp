#include "wheelleg/robot/robot_config.hpp"

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::robot {

RobotConfig LoadRobotConfig(const std::string& path) {
  const common::ConfigSection root = common::ConfigSection::LoadFile(path);
  RobotConfig c;
  c.file = path;
  c.name = root.String("name");
  if (c.name.empty()) root.Fail("name", "(empty)", "must be a non-empty robot name");
  c.five_bar = kinematics::FiveBarConfig::FromConfig(root.Section("five_bar"));
  const common::ConfigSection dynamics_section = root.Section("dynamics");
  c.dynamics = dynamics::WheelLegParams::FromConfig(dynamics_section);
  // The range is valid by itself here; now it must also be reachable by the legs.
  kinematics::CheckLegRangeReachable(c.five_bar, dynamics_section);
  c.limits = dynamics::WheelLegLimits::FromConfig(root.Section("limits"));
  c.lqr = lqr::LqrDesign::FromConfig(root.Section("lqr"));
  root.MarkRead("can");  // parsed by drivers::CanConfig
  root.Finish();
  return c;
}

}  // namespace wheelleg::robot
