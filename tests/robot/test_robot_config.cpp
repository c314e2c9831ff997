#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::robot {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Writes the dm_balance preset with one textual edit and returns the loader's error.
std::string ErrorWithEdit(const std::string& from, const std::string& to) {
  std::string text = ReadFile("config/dm_balance.yaml");
  const auto pos = text.find(from);
  if (pos == std::string::npos) return "(edit target '" + from + "' not found)";
  text.replace(pos, from.size(), to);
  const std::string path = (std::filesystem::temp_directory_path() / "wheelleg_bad_robot.yaml").string();
  std::ofstream(path) << text;
  try {
    (void)LoadRobotConfig(path);
  } catch (const common::ConfigError& e) {
    // Report relative to the file name so expectations do not depend on the temp directory.
    std::string msg = e.what();
    const std::string name = "wheelleg_bad_robot.yaml";
    const auto at = msg.find(name);
    return at == std::string::npos ? msg : "bad.yaml" + msg.substr(at + name.size());
  }
  return "(no error)";
}

TEST(RobotConfig, BothPresetsLoadWithTheSeedNumbers) {
  const RobotConfig dm = LoadRobotConfig("config/dm_balance.yaml");
  EXPECT_EQ(dm.name, "dm_balance");
  // Seed 001 section 4.1.3 get_k_length: R1 = 0.0603, mw1 = 0.6, Iw1 = 0.5 * 0.6 * 0.0603^2,
  // IM1 = 1.44 * (0.135^2 + 0.066^2) / 12 = 0.0027097...
  EXPECT_DOUBLE_EQ(dm.dynamics.wheel_radius_m, 0.0603);
  EXPECT_DOUBLE_EQ(dm.dynamics.wheel_inertia_kgm2, 0.5 * 0.6 * 0.0603 * 0.0603);
  EXPECT_NEAR(dm.dynamics.body_inertia_kgm2, 1.44 * (0.135 * 0.135 + 0.066 * 0.066) / 12.0, 1e-15);
  EXPECT_NEAR(dm.dynamics.body_inertia_kgm2, 0.00270972, 1e-8);
  EXPECT_DOUBLE_EQ(dm.lqr.q_diag[4], 300.0);
  EXPECT_DOUBLE_EQ(dm.lqr.r_diag[0], 20.0);
  const RobotConfig rm = LoadRobotConfig("config/rm_infantry.yaml");
  EXPECT_NEAR(rm.dynamics.body_mass_kg + rm.dynamics.leg_mass_kg + rm.dynamics.wheel_mass_kg, 13.4, 1e-12);
}

TEST(RobotConfig, EachBadValueGivesItsClearError) {
  EXPECT_EQ(ErrorWithEdit("    mass_kg: 0.6 ", "    mass_kg: -0.6 "),
            "bad.yaml: dynamics.wheel.mass_kg = -0.6: out of range, allowed (0, 200]");
  EXPECT_EQ(ErrorWithEdit("    mass_kg: 1.44 ", "    mass_kg: 0 "),
            "bad.yaml: dynamics.body.mass_kg = 0: out of range, allowed (0, 200]");
  EXPECT_EQ(ErrorWithEdit("radius_m: 0.0603", "radius_m: .nan"),
            "bad.yaml: dynamics.wheel.radius_m = .nan: must be finite, allowed range (0, 1]");
  EXPECT_EQ(ErrorWithEdit("    com_offset_m: 0.011 ", "    com_offst_m: 0.011 "),
            "bad.yaml: dynamics.body.com_offset_m: missing required key");
  EXPECT_EQ(ErrorWithEdit("  gravity_mps2: 9.8 ", "  gravity_mps2: 9.8\n  wheel_count: 2 "),
            "bad.yaml: dynamics.wheel_count: unknown key (misspelled, or not used by this section)");
  EXPECT_EQ(ErrorWithEdit("leg_length_range_m: [0.065, 0.18]", "leg_length_range_m: [0.18, 0.065]"),
            "bad.yaml: dynamics.leg_length_range_m = [0.18, 0.065]: the minimum must be below the maximum");
  EXPECT_EQ(ErrorWithEdit("r: [20, 1]", "r: [20, 0]"),
            "bad.yaml: lqr.r[1] = 0: out of range, allowed (0, 1e+09]");
  EXPECT_EQ(ErrorWithEdit("fit_degree: 3", "fit_degree: 3.5"), "bad.yaml: lqr.fit_degree = 3.5: must be an integer");
  EXPECT_EQ(ErrorWithEdit("inertia: {model: solid_disk}", "inertia: {model: hollow}"),
            "bad.yaml: dynamics.wheel.inertia.model = hollow: must be one of: solid_disk, given");
  EXPECT_EQ(ErrorWithEdit("name: dm_balance", "name: dm_balance\nlimitz: {}"),
            "bad.yaml: limitz: unknown key (misspelled, or not used by this section)");
  EXPECT_EQ(ErrorWithEdit("  l5_m: 0.08 ", "  l5_m: -0.08 "),
            "bad.yaml: five_bar.l5_m = -0.08: out of range, allowed (0, 2]");
  EXPECT_EQ(ErrorWithEdit("  theta_max_rad: 0.8 ", "  theta_max_rad: 2.0 "),
            "bad.yaml: limits.theta_max_rad = 2.0: out of range, allowed (0, 1.5]");
}

TEST(RobotConfig, LegRangeOutsideTheFiveBarReachIsRejected) {
  // With l1 = l4 = 0.075, l2 = l3 = 0.14, l5 = 0.08 the fully stretched vertical leg reaches at
  // most sqrt(0.215^2 - 0.04^2) = 0.2112 m (hand calculation: both link pairs in line, C above
  // the midpoint of AE), so 0.25 m cannot be reached.
  const std::string e = ErrorWithEdit("leg_length_range_m: [0.065, 0.18]", "leg_length_range_m: [0.065, 0.25]");
  EXPECT_EQ(e.rfind("bad.yaml: dynamics.leg_length_range_m = [0.065, 0.25]: ", 0), 0u) << e;
  EXPECT_NE(e.find("reach"), std::string::npos) << e;
}

TEST(RobotConfig, ParamsValidateRejectsBadValuesProgrammatically) {
  dynamics::WheelLegParams p = LoadRobotConfig("config/dm_balance.yaml").dynamics;
  p.leg_mass_kg = std::nan("");
  try {
    p.Validate();
    ADD_FAILURE() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_STREQ(e.what(), "parameters: leg_mass_kg = nan: out of range, allowed (0, 200]");
  }
}

}  // namespace
}  // namespace wheelleg::robot
