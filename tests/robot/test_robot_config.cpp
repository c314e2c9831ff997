#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>
#include <vector>

#include "text_file.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::robot {
namespace {

// A temp file name unique to this process, thread and call: tests (and ctest -j runs of the
// same test) never share a file.
std::string UniqueTempName(const std::string& stem) {
  static std::atomic<unsigned> counter{0};
  std::ostringstream name;
  name << stem << "_" << ::getpid() << "_" << std::this_thread::get_id() << "_" << counter++
       << ".yaml";
  return name.str();
}

// Writes `text` to a temp file, loads it and returns the loader's error with the temp file's
// name replaced by "bad.yaml".
std::string FileError(const std::string& text) {
  const std::string name = UniqueTempName("wheelleg_bad_robot");
  const std::filesystem::path path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  std::string result = "(no error)";
  try {
    (void)LoadRobotConfig(path.string());
  } catch (const common::ConfigError& e) {
    // Report relative to the file name so expectations do not depend on the temp directory.
    const std::string msg = e.what();
    const auto at = msg.find(name);
    result = at == std::string::npos ? msg : "bad.yaml" + msg.substr(at + name.size());
  }
  std::filesystem::remove(path);
  return result;
}

// The preset with one textual edit, loaded from a file.
std::string ErrorWithEdit(const std::string& from, const std::string& to,
                          const std::string& preset = "config/dm_balance.yaml") {
  std::string text = testing::ReplaceFirst(testing::ReadTextFile(preset), from, to);
  if (text.rfind("(edit target", 0) == 0) return text;
  return FileError(text);
}

// The same through LoadRobotConfigFromString.
std::string TextError(const std::string& text) {
  try {
    (void)LoadRobotConfigFromString(text, "t.yaml");
  } catch (const common::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}
std::string TextErrorWithEdit(const std::string& from, const std::string& to,
                              const std::string& preset = "config/dm_balance.yaml") {
  return TextError(testing::ReplaceFirst(testing::ReadTextFile(preset), from, to));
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
  EXPECT_NEAR(rm.dynamics.body_mass_kg + rm.dynamics.leg_mass_kg + rm.dynamics.wheel_mass_kg, 13.4,
              1e-12);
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
  EXPECT_EQ(
      ErrorWithEdit("  gravity_mps2: 9.8 ", "  gravity_mps2: 9.8\n  wheel_count: 2 "),
      "bad.yaml: dynamics.wheel_count: unknown key (misspelled, or not used by this section)");
  EXPECT_EQ(ErrorWithEdit("leg_length_range_m: [0.065, 0.18]", "leg_length_range_m: [0.18, 0.065]"),
            "bad.yaml: dynamics.leg_length_range_m = [0.18, 0.065]: the minimum must be below the "
            "maximum");
  EXPECT_EQ(ErrorWithEdit("r: [20, 1]", "r: [20, 0]"),
            "bad.yaml: lqr.r[1] = 0: out of range, allowed (0, 1e+09]");
  EXPECT_EQ(ErrorWithEdit("fit_degree: 3", "fit_degree: 3.5"),
            "bad.yaml: lqr.fit_degree = 3.5: must be an integer");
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
  const std::string e =
      ErrorWithEdit("leg_length_range_m: [0.065, 0.18]", "leg_length_range_m: [0.065, 0.25]");
  EXPECT_EQ(e.rfind("bad.yaml: dynamics.leg_length_range_m = [0.065, 0.25]: ", 0), 0u) << e;
  EXPECT_NE(e.find("reach"), std::string::npos) << e;
}

// The joint-angle limits must contain the leg-length range (docs/robots.md "Joint-angle limits"):
// with phi1 at most 3.20 rad the shortest vertical leg is L0(3.20) = 0.075 sin 3.2 +
// sqrt(0.14^2 - (0.04 - 0.075 cos 3.2)^2) = 0.0757 m (hand formula, docs/kinematics.md 8), so
// 0.065 m is out of reach; bad angle values are refused naming the key.
TEST(RobotConfig, JointAngleLimitsThatMissTheLegRangeOrTheAngleConventionAreRejected) {
  const std::string e =
      ErrorWithEdit("phi1_limits_rad: [1.40, 3.70]", "phi1_limits_rad: [1.40, 3.20]");
  EXPECT_EQ(e.rfind("bad.yaml: dynamics.leg_length_range_m = [0.065, 0.18]: ", 0), 0u) << e;
  EXPECT_NE(e.find("0.065"), std::string::npos) << e;
  const std::string high =
      ErrorWithEdit("phi1_limits_rad: [1.40, 3.70]", "phi1_limits_rad: [1.40, 7.00]");
  EXPECT_EQ(high.rfind("bad.yaml: five_bar.phi1_limits_rad", 0), 0u) << high;
  const std::string span =
      ErrorWithEdit("phi4_limits_rad: [-0.558407346, 1.741592654]", "phi4_limits_rad: [-3.0, 3.5]");
  EXPECT_EQ(span.rfind("bad.yaml: five_bar.phi4_limits_rad", 0), 0u) << span;
  EXPECT_NE(span.find("2*pi"), std::string::npos) << span;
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

// Finding of issue 8: the tests shared one fixed temp file and failed under concurrent runs.
// Many threads (standing in for concurrent ctest processes) each load their own edit.
TEST(RobotConfig, ConcurrentLoadsOfEditedFilesDoNotInterfere) {
  const std::vector<std::pair<std::string, std::string>> edits = {
      {"l5_m: 0.08 ", "l5_m: -0.08 "},
      {"r: [20, 1]", "r: [20, 0]"},
      {"fit_degree: 3", "fit_degree: 3.5"},
      {"  theta_max_rad: 0.8 ", "  theta_max_rad: 2.0 "}};
  const std::vector<std::string> expected = {
      "bad.yaml: five_bar.l5_m = -0.08: out of range, allowed (0, 2]",
      "bad.yaml: lqr.r[1] = 0: out of range, allowed (0, 1e+09]",
      "bad.yaml: lqr.fit_degree = 3.5: must be an integer",
      "bad.yaml: limits.theta_max_rad = 2.0: out of range, allowed (0, 1.5]"};
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  threads.reserve(8);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 6; ++i) {
        const std::size_t k = static_cast<std::size_t>(t + i) % edits.size();
        if (ErrorWithEdit(edits[k].first, edits[k].second) != expected[k]) ++wrong;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
}

// Finding of issue 8: `lqr`/`gains`/`mpc` loaded the file without validating `can:`.
TEST(RobotConfig, TheCanSectionIsValidatedByTheOneLoader) {
  EXPECT_EQ(ErrorWithEdit("left: {interface: can0, bitrate_bps: 1000000}",
                          "left: {interface: can0, bitrate_bps: 5000000}"),
            "bad.yaml: can.buses.left.bitrate_bps = 5000000: out of range, allowed [10000, "
            "1e+06]");
  EXPECT_EQ(ErrorWithEdit("bus: right, can_id: 0x06,", "bus: right, can_id: 0x05,"),
            "bad.yaml: can.motors.right_wheel.can_id = 0x5: CAN id 0x5 on bus 'right' already "
            "used by motor 'right_hip_back'");
  EXPECT_EQ(ErrorWithEdit("can:\n  loop_rate_hz: 500", "can:\n  loop_rate_hz: 500\n  loop_hz: 1"),
            "bad.yaml: can.loop_hz: unknown key (misspelled, or not used by this section)");
  // The bus-load limit is part of loading (1 kHz: 81 % worst case on the DM buses) unless the
  // caller reports the load itself (`can budget`).
  const std::string fast = testing::ReplaceFirst(testing::ReadTextFile("config/dm_balance.yaml"),
                                                 "loop_rate_hz: 500", "loop_rate_hz: 1000");
  EXPECT_NE(TextError(fast).find("81 % load"), std::string::npos) << TextError(fast);
  EXPECT_EQ(LoadRobotConfigFromString(fast, "t.yaml", {.check_bus_load = false}).can.loop_rate_hz,
            1000.0);
  EXPECT_NE(TextError("name: x\n").find("t.yaml: five_bar: missing required key"),
            std::string::npos);
}

// Finding of issue 8: duplicate keys were silently accepted, the first one winning.
TEST(RobotConfig, DuplicateKeysAnywhereAreRejected) {
  EXPECT_EQ(ErrorWithEdit("  radius_m: 0.0603 ", "  radius_m: 0.0603\n    radius_m: 0.07 "),
            "bad.yaml: dynamics.wheel.radius_m: duplicate key (lines 40 and 41): each key may "
            "appear once");
  EXPECT_NE(TextErrorWithEdit("name: dm_balance", "name: dm_balance\nname: other")
                .find("t.yaml: name: duplicate key"),
            std::string::npos);
  EXPECT_NE(TextErrorWithEdit("  motors:\n", "  motors:\n    left_wheel: {}\n")
                .find("t.yaml: can.motors.left_wheel: duplicate key"),
            std::string::npos);
}

TEST(RobotConfig, LoadFromStringEqualsLoadFromFile) {
  for (const char* file : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const RobotConfig a = LoadRobotConfig(file);
    const RobotConfig b = LoadRobotConfigFromString(testing::ReadTextFile(file), file);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.file, b.file);
    EXPECT_EQ(a.dynamics.wheel_inertia_kgm2, b.dynamics.wheel_inertia_kgm2);
    EXPECT_EQ(a.can.motors.size(), b.can.motors.size());
    EXPECT_EQ(a.legs[1].names, b.legs[1].names);
  }
}

// Malformed text of any kind is a ConfigError (never a crash, never a yaml-cpp exception):
// every truncation of a preset, and deterministic byte corruptions of it.
TEST(RobotConfig, MalformedTextIsAlwaysAConfigError) {
  const std::string good = testing::ReadTextFile("config/dm_balance.yaml");
  std::vector<std::string> docs;
  for (std::size_t n = 0; n < good.size(); n += 61) docs.push_back(good.substr(0, n));
  std::uint64_t state = 12345;
  const std::string noise = ":{}[],-?&*!|>'\"#% \n\t";
  for (int i = 0; i < 120; ++i) {
    std::string doc = good;
    for (int k = 0; k < 3; ++k) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const std::size_t at = (state >> 20) % doc.size();
      doc[at] = noise[(state >> 40) % noise.size()];
    }
    docs.push_back(doc);
  }
  int errors = 0;
  for (const auto& doc : docs) {
    try {
      (void)LoadRobotConfigFromString(doc, "fuzz.yaml");
    } catch (const common::ConfigError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("fuzz.yaml: ", 0), 0u) << e.what();
      ++errors;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a ConfigError: " << e.what() << "\n" << doc;
    }
  }
  EXPECT_GT(errors, static_cast<int>(docs.size()) / 2);
}

TEST(RobotConfig, LegsMapEveryJointToItsCanMotor) {
  for (const char* file : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const RobotConfig c = LoadRobotConfig(file);
    using kinematics::LegSide;
    const std::pair<LegSide, std::string> sides[] = {{LegSide::kLeft, "left"},
                                                     {LegSide::kRight, "right"}};
    for (const auto& [side, prefix] : sides) {
      // Joint 1 is the rear motor A, joint 4 the front motor E (docs/kinematics.md figure).
      EXPECT_EQ(c.leg(side).name(LegJoint::kJoint1), prefix + "_hip_back");
      EXPECT_EQ(c.leg(side).name(LegJoint::kJoint4), prefix + "_hip_front");
      EXPECT_EQ(c.leg(side).name(LegJoint::kWheel), prefix + "_wheel");
      for (LegJoint j : {LegJoint::kJoint1, LegJoint::kJoint4, LegJoint::kWheel}) {
        EXPECT_EQ(c.motor(side, j).name, c.leg(side).name(j));
      }
    }
    EXPECT_EQ(c.loop_period_s(), 0.002);  // 500 Hz in both presets
  }
}

TEST(RobotConfig, LegsErrorsNameTheKeyAndTheMotor) {
  EXPECT_EQ(ErrorWithEdit("joint4_motor: left_hip_front", "joint4_motor: left_hip_frnt"),
            "bad.yaml: legs.left.joint4_motor = left_hip_frnt: no such motor in can.motors "
            "(left_hip_front, left_hip_back, left_wheel, right_hip_front, right_hip_back, "
            "right_wheel)");
  // Used twice: the second use is named, and the motor left over drives nothing.
  EXPECT_EQ(ErrorWithEdit("wheel_motor: right_wheel", "wheel_motor: left_wheel"),
            "bad.yaml: legs.right.wheel_motor = left_wheel: motor already drives "
            "legs.left.wheel_motor (each motor drives one joint)");
  EXPECT_EQ(ErrorWithEdit("  left: {joint1_motor", "  left: {gear: 1, joint1_motor"),
            "bad.yaml: legs.left.gear: unknown key (misspelled, or not used by this section)");
  EXPECT_EQ(ErrorWithEdit("legs:", "legz:"), "bad.yaml: legs: missing required key");
}

TEST(RobotConfig, TorqueLimitsAreCheckedAcrossSections) {
  // Hip motor clamp below the five-bar's joint bound (3 N*m).
  EXPECT_EQ(ErrorWithEdit("bus: right, can_id: 0x05, master_id: 0x15,\n"
                          "                     direction: -1, torque_limit_nm: 3.0",
                          "bus: right, can_id: 0x05, master_id: 0x15,\n"
                          "                     direction: -1, torque_limit_nm: 2.5"),
            "bad.yaml: can.motors.right_hip_back.torque_limit_nm = 2.5: below "
            "five_bar.joint_torque_max_nm = 3: the driver would clip one joint of a VMC command "
            "the five-bar allows and turn the leg's force (raise torque_limit_nm or lower "
            "joint_torque_max_nm)");
  // Lumped wheel torque 2.2 N*m = 1.1 per wheel, above the wheels' 1 N*m clamp.
  EXPECT_EQ(ErrorWithEdit("wheel_torque_max_nm: 2.0", "wheel_torque_max_nm: 2.2"),
            "bad.yaml: limits.wheel_torque_max_nm = 2.2: the lumped wheel torque is shared "
            "equally by the two wheels, 1.1 N*m each, above can.motors.left_wheel.torque_limit_nm "
            "= 1");
  // Lumped hip torque: 40 N*m is 20 N*m per leg; through J^T (|dphi0/dphi_i| about 0.35-0.5
  // for the vertical leg, docs/robots.md) that is 7-10 N*m at a hip, far above the 3 N*m bound.
  // Support force: (1.44 + 0.045) kg * 9.8 m/s^2 / 2 = 7.2765 N.
  const std::string e = ErrorWithEdit("hip_torque_max_nm: 4.0", "hip_torque_max_nm: 40");
  EXPECT_EQ(e.rfind("bad.yaml: limits.hip_torque_max_nm = 40: half of it per leg (20 N*m) with "
                    "the static support force (body + legs) g / 2 = 7.276 N needs ",
                    0),
            0u)
      << e;
  EXPECT_NE(e.find("above five_bar.joint_torque_max_nm = 3"), std::string::npos) << e;
  // The preset itself: 2 N*m per leg and (1.44 + 0.045) * 9.8 / 2 = 7.28 N fit the 3 N*m bound.
  EXPECT_EQ(ErrorWithEdit("hip_torque_max_nm: 4.0", "hip_torque_max_nm: 4.0"), "(no error)");
}

TEST(RobotConfig, HipJointLimitsMustFitTheMotorsPositionRange) {
  // Direction 1, zero offset 0: phi1 in [1.4, 3.7] is the motor angle [1.4, 3.7] (motor =
  // (joint - offset) / direction), inside PMAX 12.5 but not inside a PMAX of 3.
  EXPECT_EQ(ErrorWithEdit("bus: left, can_id: 0x02, master_id: 0x12,\n"
                          "                    direction: 1, torque_limit_nm: 3.0, watchdog_s: "
                          "0.01, comm_timeout_s: 0.1,\n"
                          "                    position_max_rad: 12.5",
                          "bus: left, can_id: 0x02, master_id: 0x12,\n"
                          "                    direction: 1, torque_limit_nm: 3.0, watchdog_s: "
                          "0.01, comm_timeout_s: 0.1,\n"
                          "                    position_max_rad: 3.0"),
            "bad.yaml: can.motors.left_hip_back.position_max_rad = 3: the joint limits "
            "five_bar.phi1_limits_rad [1.4, 3.7] are motor angles [1.4, 3.7] rad (direction, "
            "zero_offset_rad), outside the MIT position range +-3 rad");
}

}  // namespace
}  // namespace wheelleg::robot
