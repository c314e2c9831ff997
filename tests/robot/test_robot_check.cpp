// `wheelleg check` as a library: every problem of a file, the bus loads, and the gain schedule
// at the loop rate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "text_file.hpp"
#include "wheelleg/robot/robot_check.hpp"

namespace wheelleg::robot {
namespace {

std::string AllProblems(const RobotCheckReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += p + "\n";
  return s;
}

bool HasProblem(const RobotCheckReport& r, const std::string& part) {
  for (const auto& p : r.problems) {
    if (p.find(part) != std::string::npos) return true;
  }
  return false;
}

TEST(RobotCheck, BothPresetsPassWithGainsDesignedAtTheLoopRate) {
  for (const char* file : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const RobotCheckReport r = CheckRobotFile(file);
    EXPECT_TRUE(r.ok()) << AllProblems(r);
    EXPECT_EQ(r.loop_period_s, 0.002);
    ASSERT_FALSE(r.gain_margins.empty());
    for (const auto& g : r.gain_margins) {
      EXPECT_LT(g.spectral_radius, 1.0) << file << " L0 = " << g.leg_length_m;
      // At least one more loop period of transport delay is tolerated everywhere.
      EXPECT_GT(g.delay_margin_s, 0.002) << file << " L0 = " << g.leg_length_m;
    }
    EXPECT_EQ(r.bus_loads.size(), 2u);
  }
}

// Finding of issue 8: rm_infantry's default gains were designed in continuous time; held over
// the 2 ms loop period the loop is unstable for L0 in 0.11..0.135 m with spectral radius 1.90
// at 0.11 m (the independent analysis), while DARE at 2 ms gives 0.9975.
TEST(RobotCheck, ContinuousTimeGainsAreUnstableAtTheLoopRateOfRmInfantry) {
  const RobotCheckReport r = CheckRobotFile("config/rm_infantry.yaml", GainDesign::kContinuous);
  ASSERT_FALSE(r.ok());
  ASSERT_FALSE(r.gain_margins.empty());
  EXPECT_NEAR(r.gain_margins.front().leg_length_m, 0.11, 1e-12);
  EXPECT_NEAR(r.gain_margins.front().spectral_radius, 1.90, 0.01);
  EXPECT_TRUE(HasProblem(r, "is UNSTABLE at the loop rate 500 Hz")) << AllProblems(r);
  for (const auto& g : r.gain_margins) {
    if (g.leg_length_m >= 0.14) {
      EXPECT_LT(g.spectral_radius, 1.0) << g.leg_length_m;
    }
    if (g.leg_length_m <= 0.13) {
      EXPECT_GT(g.spectral_radius, 1.0) << g.leg_length_m;
    }
  }
  const RobotCheckReport fixed = CheckRobotFile("config/rm_infantry.yaml");
  EXPECT_NEAR(fixed.gain_margins.front().spectral_radius, 0.9975, 5e-4);
}

TEST(RobotCheck, ListsEveryProblemNotOnlyTheFirst) {
  std::string text = testing::ReadTextFile("config/dm_balance.yaml");
  text = testing::ReplaceFirst(text, "  l5_m: 0.08 ", "  l5_m: -0.08 ");          // five_bar
  text = testing::ReplaceFirst(text, "    mass_kg: 0.6 ", "    mass_kg: -0.6 ");  // dynamics
  text = testing::ReplaceFirst(text, "name: dm_balance",
                               "name: dm_balance\nextra: 1\nextra: 2");  // dup + unknown
  text = testing::ReplaceFirst(text, "bus: right, can_id: 0x06,",
                               "bus: right, can_id: 0x05,");  // CAN id
  text =
      testing::ReplaceFirst(text, "joint4_motor: left_hip_front", "joint4_motor: nothing");  // legs
  const RobotCheckReport r = CheckRobotText(text, "bad.yaml");
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(HasProblem(r, "bad.yaml: extra: duplicate key (lines 5 and 6)")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "bad.yaml: extra: unknown key")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "bad.yaml: five_bar.l5_m = -0.08")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "bad.yaml: dynamics.wheel.mass_kg = -0.6")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "bad.yaml: can.motors.right_wheel.can_id = 0x5")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "bad.yaml: legs.left.joint4_motor = nothing")) << AllProblems(r);
  // ... and the motor the misspelt reference left without a joint.
  EXPECT_TRUE(HasProblem(r, "bad.yaml: can.motors.left_hip_front: drives no joint"))
      << AllProblems(r);
  EXPECT_EQ(r.problems.size(), 7u) << AllProblems(r);  // each once
  EXPECT_FALSE(r.config.has_value());
}

TEST(RobotCheck, ReportsEveryOverloadedBusAndCrossSectionProblem) {
  std::string text = testing::ReadTextFile("config/dm_balance.yaml");
  text = testing::ReplaceFirst(text, "loop_rate_hz: 500", "loop_rate_hz: 1000");
  text = testing::ReplaceFirst(text, "wheel_torque_max_nm: 2.0", "wheel_torque_max_nm: 2.2");
  const RobotCheckReport r = CheckRobotText(text, "bad.yaml");
  // Hand: 1000 Hz x 6 frames per bus = 6000 frames/s x 135 bits / 1 Mbit/s = 81 % worst case.
  ASSERT_EQ(r.bus_loads.size(), 2u);
  for (const auto& l : r.bus_loads) EXPECT_NEAR(l.load_worst_case, 0.81, 1e-12);
  EXPECT_TRUE(HasProblem(r, "bus 'left' would carry 6000 frames/s = 81 %")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "bus 'right' would carry 6000 frames/s = 81 %")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "1.1 N*m each, above can.motors.left_wheel")) << AllProblems(r);
  EXPECT_TRUE(HasProblem(r, "1.1 N*m each, above can.motors.right_wheel")) << AllProblems(r);
  EXPECT_EQ(r.problems.size(), 4u) << AllProblems(r);
  EXPECT_EQ(r.loop_period_s, 0.001);  // the gains are checked at the new rate
}

// The strict loader on the same file: its (first) error.
std::string LoadError(const std::string& path) {
  try {
    (void)LoadRobotConfig(path);
  } catch (const common::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

// Several problems in ONE section, of every kind of can: check: each is listed, in file order,
// and the strict loader still throws the first of them, with the same message.
TEST(RobotCheck, ListsEveryProblemWithinTheCanSection) {
  const std::string f = "tests/robot/data/dm_can_problems.yaml";
  const RobotCheckReport r = CheckRobotFile(f);
  // Expected messages written from the file's edits (its header) and the allowed ranges of
  // drivers/can_config.hpp; the ID owners are the unedited motors of the preset.
  const std::vector<std::string> expected = {
      f + ": can.max_bus_load = 2: out of range, allowed [0.1, 1]",
      f + ": can.motors.left_hip_back.watchdog_s = 5: out of range, allowed [0.001, 1]",
      f + ": can.motors.left_hip_back.velocity_max_radps = -30: out of range, allowed (0, 1000]",
      f + ": can.motors.left_wheel.gear: unknown key (misspelled, or not used by this section)",
      f + ": can.motors.left_wheel.can_id = 0x1: CAN id 0x1 on bus 'left' already used by motor "
          "'left_hip_front'",
      f + ": can.motors.right_hip_back.can_id = 0x4: CAN id 0x4 on bus 'right' already used by "
          "motor 'right_hip_front'",
      f + ": can.motors.right_wheel.master_id = 0x14: CAN id 0x14 on bus 'right' already used by "
          "motor 'right_hip_front'",
  };
  EXPECT_EQ(r.problems, expected) << AllProblems(r);
  EXPECT_FALSE(r.config.has_value());  // placeholders never leave the checker
  EXPECT_TRUE(r.gain_margins.empty());
  EXPECT_EQ(LoadError(f), expected[0]);
}

TEST(RobotCheck, ListsEveryProblemWithinEachModelSection) {
  const std::string f = "tests/robot/data/dm_section_problems.yaml";
  const RobotCheckReport r = CheckRobotFile(f);
  // Ranges: kinematics/five_bar_config.cpp, dynamics/wheel_leg_model.cpp, lqr/wheel_leg_lqr.cpp.
  const std::vector<std::string> expected = {
      f + ": five_bar.l1_m = -0.075: out of range, allowed (0, 2]",
      f + ": five_bar.phi1_limits_rad = [3.7, 1.4]: min must be below max",
      f + ": five_bar.joint_torque_max_nm = 0: out of range, allowed (0, 500]",
      f + ": dynamics.gravity_mps2 = 9.0: out of range, allowed [9.7, 9.9]",
      f + ": dynamics.leg.com_ratio = 1.5: out of range, allowed [0, 1]",
      f + ": dynamics.body.mass_kg = 500: out of range, allowed (0, 200]",
      f + ": limits.theta_max_rad = 2: out of range, allowed (0, 1.5]",
      f + ": limits.phi_max_rad = 0: out of range, allowed (0, 1.5]",
      f + ": lqr.q[4] = -300: out of range, allowed [0, 1e+09]",
      f + ": lqr.r[1] = -1: out of range, allowed (0, 1e+09]",
      f + ": lqr.fit_degree = 9: out of range, allowed [1, 6]",
      f + ": legs.left.wheel_motor = (empty): must name a motor of can.motors",
      f + ": legs.right.typo: unknown key (misspelled, or not used by this section)",
  };
  EXPECT_EQ(r.problems, expected) << AllProblems(r);
  EXPECT_FALSE(r.config.has_value());
  EXPECT_EQ(LoadError(f), expected[0]);
}

// A problem is listed once, with no consequences of the placeholder that stands for the bad
// value: a value checked against a bad one, keys selected by a bad one, IDs that are bad.
TEST(RobotCheck, ABadValueCausesNoFollowOnProblems) {
  const std::string preset = testing::ReadTextFile("config/dm_balance.yaml");
  struct Case {
    std::string from, to;
    std::vector<std::string> problems;
    std::string from2 = "", to2 = "";  // a second edit
  };
  const std::vector<Case> cases = {
      // torque_limit_nm is bounded by torque_max_nm: with that one bad, only by its own range.
      {"direction: 1, torque_limit_nm: 3.0, watchdog_s: 0.01, comm_timeout_s: 0.1,\n"
       "                     position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}",
       "direction: 1, torque_limit_nm: 400, watchdog_s: 0.01, comm_timeout_s: 0.1,\n"
       "                     position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: -10}",
       {"t.yaml: can.motors.left_hip_front.torque_max_nm = -10: out of range, allowed (0, 500]"}},
      {"direction: 1, torque_limit_nm: 3.0, watchdog_s: 0.01, comm_timeout_s: 0.1,\n"
       "                     position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: 10}",
       "direction: 1, torque_limit_nm: 600, watchdog_s: 0.01, comm_timeout_s: 0.1,\n"
       "                     position_max_rad: 12.5, velocity_max_radps: 30, torque_max_nm: -10}",
       {"t.yaml: can.motors.left_hip_front.torque_max_nm = -10: out of range, allowed (0, 500]",
        "t.yaml: can.motors.left_hip_front.torque_limit_nm = 600: out of range, allowed (0, 500]"}},
      // An unknown protocol: not a cascade of "missing" / "unknown" keys of another protocol.
      {"left_hip_front: {protocol: dm_mit,",
       "left_hip_front: {protocol: dm_mitt,",
       {"t.yaml: can.motors.left_hip_front.protocol = dm_mitt: must be one of: dm_mit, "
        "dji_c620, lk_tech"}},
      // Watchdogs are checked against the loop rate only when the rate itself is valid.
      {"loop_rate_hz: 500",
       "loop_rate_hz: 5",
       {"t.yaml: can.loop_rate_hz = 5: out of range, allowed [10, 4000]"}},
      // Two bad IDs are two problems, not also a duplicate of each other's placeholder.
      {"bus: left, can_id: 0x01,",
       "bus: left, can_id: 0,",
       {"t.yaml: can.motors.left_hip_front.can_id = 0: out of range, allowed [1, 2046]",
        "t.yaml: can.motors.left_hip_back.can_id = 0x800: out of range, allowed [1, 2046]"},
       "bus: left, can_id: 0x02,",
       "bus: left, can_id: 0x800,"},
      // Two motors with a bad bus: their IDs are on no known bus, so no duplicate either.
      {"bus: left, can_id: 0x01,",
       "bus: [x], can_id: 0x01,",
       {"t.yaml: can.motors.left_hip_front.bus = (a list): must be a string",
        "t.yaml: can.motors.right_hip_front.bus = (a list): must be a string"},
       "bus: right, can_id: 0x04,",
       "bus: [y], can_id: 0x01,"},
      // An unknown inertia model: its kgm2 / width keys are not also "unknown keys".
      {"inertia: {model: rod_with_width, width_m: 0.048}",
       "inertia: {model: rod_with_widht, width_m: 0.048}",
       {"t.yaml: dynamics.leg.inertia.model = rod_with_widht: must be one of: rod_with_width, "
        "given"}},
      // A missing sub-section is one problem, not one per key inside it.
      {"  wheel:\n    radius_m: 0.0603                # R1\n    mass_kg: 0.6                    # "
       "mw1\n    inertia: {model: solid_disk}    # Iw1 = 0.5 mw1 R1^2\n",
       "",
       {"t.yaml: dynamics.wheel: missing required key"}},
      // Linkage lengths that are bad are not also "no configuration closes the linkage".
      {"  l2_m: 0.14 ",
       "  l2_m: 14   ",
       {"t.yaml: five_bar.l2_m = 14: out of range, allowed (0, 2]"}},
  };
  // A DJI wheel: torque_limit_nm is bounded by 20 A x torque_constant_nm_per_a; with the
  // constant bad, by 20 A x its largest allowed value 10 N*m/A = 200 N*m only.
  const std::string dji = testing::ReplaceFirst(
      testing::ReadTextFile("tests/drivers/data/rm_infantry_c620.yaml"),
      "torque_constant_nm_per_a: 0.3,\n                 torque_limit_nm: 5.0,",
      "torque_constant_nm_per_a: -0.3,\n                 torque_limit_nm: 150,");
  EXPECT_EQ(CheckRobotText(dji, "t.yaml").problems,
            (std::vector<std::string>{"t.yaml: can.motors.left_wheel.torque_constant_nm_per_a = "
                                      "-0.3: out of range, allowed (0, 10]"}));
  for (const auto& c : cases) {
    std::string text = testing::ReplaceFirst(preset, c.from, c.to);
    if (!c.from2.empty()) text = testing::ReplaceFirst(text, c.from2, c.to2);
    const RobotCheckReport r = CheckRobotText(text, "t.yaml");
    EXPECT_EQ(r.problems, c.problems) << c.to << "\n" << AllProblems(r);
  }
}

// The checker against the loader on many broken files (a deterministic mutation of the preset:
// 1..3 numbers or words replaced by bad values): nothing escapes or crashes, the first problem
// listed is the loader's error (the loader stays exactly as strict), and a file the loader
// accepts has no section problem in the checker (so it yields a config).
TEST(RobotCheck, FirstProblemIsTheLoadersErrorOnMutatedFiles) {
  const std::string preset = testing::ReadTextFile("config/dm_balance.yaml");
  std::vector<std::pair<std::size_t, std::size_t>> tokens;  // [begin, end) of numbers and words
  for (std::size_t i = 0; i < preset.size();) {
    const auto is_token = [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-';
    };
    if (preset[i] == '#') {  // comments are no test of the parser
      while (i < preset.size() && preset[i] != '\n') ++i;
      continue;
    }
    if (!is_token(preset[i])) {
      ++i;
      continue;
    }
    std::size_t end = i;
    while (end < preset.size() && is_token(preset[end])) ++end;
    tokens.emplace_back(i, end);
    i = end;
  }
  ASSERT_GT(tokens.size(), 200u);
  const std::vector<std::string> bad = {"-1",   "0",     "1e9", ".nan",  "x",    "[1, 2]", "{a: 1}",
                                        "\"\"", "0x7FF", "2",   "0.001", "true", "5000"};
  std::uint64_t state = 12345;
  auto next = [&](std::size_t n) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<std::size_t>((state >> 33) % n);
  };
  int rejected = 0;
  for (int n = 0; n < 60; ++n) {
    std::vector<std::size_t> picks;
    for (std::size_t k = 0, count = 1 + next(3); k < count; ++k)
      picks.push_back(next(tokens.size()));
    std::sort(picks.rbegin(), picks.rend());  // replace from the back: offsets stay valid
    picks.erase(std::unique(picks.begin(), picks.end()), picks.end());
    std::string text = preset;
    for (std::size_t p : picks) {
      text.replace(tokens[p].first, tokens[p].second - tokens[p].first, bad[next(bad.size())]);
    }
    std::string loader_error;
    try {
      (void)LoadRobotConfigFromString(text, "m.yaml");
    } catch (const common::ConfigError& e) {
      loader_error = e.what();
    }
    RobotCheckReport r;
    ASSERT_NO_THROW(r = CheckRobotText(text, "m.yaml")) << text;
    if (loader_error.empty()) {
      EXPECT_TRUE(r.config.has_value()) << AllProblems(r) << text;
      continue;
    }
    ++rejected;
    ASSERT_FALSE(r.problems.empty()) << loader_error;
    // The loader checks the bus load inside can: (the checker reports every bus after all
    // sections, in its own words); anything else is the same message.
    if (loader_error.find("would carry") != std::string::npos) continue;
    EXPECT_EQ(r.problems[0], loader_error.substr(0, loader_error.find('\n')))
        << AllProblems(r) << "mutation " << n;
  }
  EXPECT_GT(rejected, 45) << "of 60";  // the mutations do break files (a few are harmless)
}

TEST(RobotCheck, UnreadableFileIsOneProblem) {
  const RobotCheckReport r = CheckRobotFile("/nonexistent/robot.yaml");
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0], "/nonexistent/robot.yaml: cannot open the configuration file");
  const RobotCheckReport t = CheckRobotText("a: [1,\n", "t.yaml");
  ASSERT_EQ(t.problems.size(), 1u);
  EXPECT_EQ(t.problems[0].rfind("t.yaml: YAML parse error", 0), 0u) << t.problems[0];
}

}  // namespace
}  // namespace wheelleg::robot
