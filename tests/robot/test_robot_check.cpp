// `wheelleg check` as a library: every problem of a file, the bus loads, and the gain schedule
// at the loop rate.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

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
