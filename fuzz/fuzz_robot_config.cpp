// The robot-file loader (robot/include/wheelleg/robot/robot_config.hpp) on arbitrary text.
// common::ConfigError is the documented error path (what() names the problem); any other
// exception, a crash, a hang, a leak or a sanitizer report is a finding. An accepted file must
// describe a usable robot (finite positive masses and lengths, an ordered leg range).
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <typeinfo>

#include "fuzz_support.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace {

// Until robot/ offers LoadRobotConfig from a string, the text goes through a file in /dev/shm
// (RAM). Switch here: define WHEELLEG_FUZZ_ROBOT_FROM_STRING when robot::LoadRobotConfigFromString
// exists (it takes the text and a source name).
wheelleg::robot::RobotConfig Load(const std::string& text) {
#ifdef WHEELLEG_FUZZ_ROBOT_FROM_STRING
  return wheelleg::robot::LoadRobotConfigFromString(text, "fuzz.yaml");
#else
  static const std::string path =
      "/dev/shm/wheelleg_fuzz_robot_" + std::to_string(::getpid()) + ".yaml";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) wheelleg::fuzz::Fail("cannot write the /dev/shm temp file");
  std::fwrite(text.data(), 1, text.size(), f);
  std::fclose(f);
  return wheelleg::robot::LoadRobotConfig(path);
#endif
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using wheelleg::fuzz::Require;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const wheelleg::robot::RobotConfig cfg = Load(text);
    const auto& d = cfg.dynamics;
    Require(std::isfinite(d.leg_length_min_m) && std::isfinite(d.leg_length_max_m) &&
                d.leg_length_min_m > 0 && d.leg_length_min_m < d.leg_length_max_m,
            "accepted robot has an ordered positive leg range");
  } catch (const wheelleg::common::ConfigError& e) {
    Require(e.what()[0] != '\0', "ConfigError names the problem");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception %s: %s\n", typeid(e).name(), e.what());
    std::abort();
  }
  return 0;
}
