// The generated MJCF and the external-file loader (issue 10, item 1).
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "sim_test_util.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim {
namespace {

using testing::kPresets;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const common::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  if (pos == std::string::npos) return "(pattern not found: " + from + ")";
  s.replace(pos, from.size(), to);
  return s;
}

/// Removes the element that starts with `start` (up to and including the next "/>").
std::string RemoveElement(std::string s, const std::string& start) {
  const auto pos = s.find(start);
  if (pos == std::string::npos) return "(pattern not found: " + start + ")";
  const auto end = s.find("/>", pos);
  s.erase(pos, end + 2 - pos);
  return s;
}

/// Replaces the attribute value following `prefix` (up to the next quote) by `value`.
std::string ReplaceAttribute(std::string s, const std::string& prefix, const std::string& value) {
  const auto pos = s.find(prefix);
  if (pos == std::string::npos) return "(pattern not found: " + prefix + ")";
  const auto begin = pos + prefix.size();
  const auto end = s.find('"', begin);
  s.replace(begin, end - begin, value);
  return s;
}

class GeneratedModel : public ::testing::TestWithParam<const char*> {};

TEST_P(GeneratedModel, LoadsWithTheConventionSizesAndTheRobotFileMasses) {
  const robot::RobotConfig robot = robot::LoadRobotConfig(GetParam());
  const MujocoPlant plant = MujocoPlant::Generated(robot);
  const mjModel* m = plant.model();
  // Free base (7 qpos, 6 dof) + per leg 2 hips, 2 knees, 1 wheel.
  EXPECT_EQ(m->nq, 17);
  EXPECT_EQ(m->nv, 16);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->neq, 2);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.001);
  // Total mass = body + legs + wheels of the robot file (hand sums: dm 1.44 + 0.045 + 0.6 =
  // 2.085 kg; rm 10.6 + 1.2 + 1.6 = 13.4 kg).
  double total = 0.0;
  for (int b = 0; b < m->nbody; ++b) total += m->body_mass[b];
  const double hand = std::string(GetParam()).find("dm_") != std::string::npos ? 2.085 : 13.4;
  EXPECT_NEAR(total, hand, 1e-12);
  // Body: mass M, CoM l above the hip midpoint, pitch inertia IM (the robot file's values).
  const int base = mj_name2id(m, mjOBJ_BODY, "base");
  EXPECT_DOUBLE_EQ(m->body_mass[base], robot.dynamics.body_mass_kg);
  EXPECT_NEAR(m->body_ipos[3 * base + 2], robot.dynamics.body_com_offset_m, 1e-15);
  EXPECT_NEAR(m->body_inertia[3 * base + 1], robot.dynamics.body_inertia_kgm2, 1e-15);
  // Wheels: half the lumped mass and axle inertia each.
  for (const char* w : {"wheel_left", "wheel_right"}) {
    const int id = mj_name2id(m, mjOBJ_BODY, w);
    EXPECT_DOUBLE_EQ(m->body_mass[id], 0.5 * robot.dynamics.wheel_mass_kg);
    EXPECT_NEAR(m->body_inertia[3 * id + 1], 0.5 * robot.dynamics.wheel_inertia_kgm2, 1e-15);
  }
  // Torque limits: per hip motor the five_bar bound, per wheel half the lumped wheel bound.
  for (const LegTorques& lim : plant.torque_limits()) {
    EXPECT_DOUBLE_EQ(lim.hip_rear_nm, robot.five_bar.params.joint_torque_max_nm);
    EXPECT_DOUBLE_EQ(lim.hip_front_nm, robot.five_bar.params.joint_torque_max_nm);
    EXPECT_DOUBLE_EQ(lim.wheel_nm, 0.5 * robot.limits.wheel_torque_max_nm);
  }
}

TEST_P(GeneratedModel, ExternalFileWithTheSameTextGivesTheSamePlant) {
  const robot::RobotConfig robot = robot::LoadRobotConfig(GetParam());
  MujocoPlant generated = MujocoPlant::Generated(robot);
  const std::string path =
      (std::filesystem::temp_directory_path() / "wheelleg_test_sim_external.xml").string();
  {
    std::ofstream f(path);
    f << generated.xml();
  }
  MujocoPlant external = MujocoPlant::LoadExternal(path, robot);
  std::filesystem::remove(path);
  ASSERT_EQ(external.model()->nq, generated.model()->nq);
  // Same pose, same 100 steps with the same torques: identical trajectories.
  InitialPose pose{testing::StandingLegLength(robot), 0.05, 0.02};
  ASSERT_EQ(generated.Reset(pose), SimStatus::kOk);
  ASSERT_EQ(external.Reset(pose), SimStatus::kOk);
  JointTorques t{};
  t[0].wheel_nm = 0.01;
  t[1].hip_rear_nm = 0.1;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(generated.Step1(), SimStatus::kOk);
    ASSERT_EQ(external.Step1(), SimStatus::kOk);
    ASSERT_EQ(generated.SetJointTorques(t), SimStatus::kOk);
    ASSERT_EQ(external.SetJointTorques(t), SimStatus::kOk);
    ASSERT_EQ(generated.Step2(), SimStatus::kOk);
    ASSERT_EQ(external.Step2(), SimStatus::kOk);
  }
  for (int i = 0; i < generated.model()->nq; ++i) {
    EXPECT_EQ(generated.data()->qpos[i], external.data()->qpos[i]) << "qpos " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, GeneratedModel, ::testing::ValuesIn(kPresets));

// External MJCF errors: each names the file and what is wrong, none crashes.
class ExternalModelErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    robot_ = robot::LoadRobotConfig("config/dm_balance.yaml");
    xml_ = MujocoPlant::Generated(robot_).xml();
  }
  std::string Load(const std::string& xml) {
    return ErrorOf([&] { (void)MujocoPlant::FromXml(xml, robot_, "bad.xml"); });
  }
  robot::RobotConfig robot_;
  std::string xml_;
};

TEST_F(ExternalModelErrors, MissingActuator) {
  const std::string xml = RemoveElement(xml_, "<motor name=\"wheel_right\"");
  EXPECT_EQ(Load(xml),
            "bad.xml: missing actuator 'wheel_right' (naming convention: "
            "sim/include/wheelleg/sim/mjcf_model.hpp)");
}

TEST_F(ExternalModelErrors, MissingSensor) {
  const std::string xml = RemoveElement(xml_, "<gyro name=\"imu_gyro\"");
  EXPECT_NE(Load(xml).find("bad.xml: missing sensor 'imu_gyro'"), std::string::npos);
}

TEST_F(ExternalModelErrors, SensorOnTheWrongJoint) {
  const std::string xml =
      Replace(xml_, "<jointpos name=\"q_hip_rear_left\" joint=\"hip_rear_left\"",
              "<jointpos name=\"q_hip_rear_left\" joint=\"hip_front_left\"");
  EXPECT_NE(Load(xml).find("bad.xml: sensor 'q_hip_rear_left' has the wrong type or object"),
            std::string::npos);
}

TEST_F(ExternalModelErrors, JointAxisNotPlusY) {
  const std::string xml =
      Replace(xml_, "<joint name=\"knee_front_right\" type=\"hinge\" axis=\"0 1 0\"",
              "<joint name=\"knee_front_right\" type=\"hinge\" axis=\"0 -1 0\"");
  EXPECT_EQ(Load(xml),
            "bad.xml: joint 'knee_front_right': axis must be +y of body 'base' at qpos0");
}

TEST_F(ExternalModelErrors, LinkLengthDisagreesWithTheRobotFile) {
  // Move the left rear thigh's hip 5 mm forward: l5 = |E - A| becomes 0.075 m.
  const std::string xml =
      ReplaceAttribute(xml_, "<body name=\"thigh_rear_left\" pos=\"", "-0.035 0.159795 0");
  const std::string e = Load(xml);
  EXPECT_NE(e.find("bad.xml: left leg: l5 = |E - A| (hip_rear -> hip_front) = 0.075 m, robot "
                   "file 0.08 m: must agree within 1 mm"),
            std::string::npos)
      << e;
}

TEST_F(ExternalModelErrors, WheelRadiusDisagreesWithTheRobotFile) {
  const std::string xml = Replace(xml_, "type=\"cylinder\" size=\"0.060299999999999999",
                                  "type=\"cylinder\" size=\"0.07");
  EXPECT_NE(Load(xml).find("bad.xml: geom 'tyre_left' must be a cylinder or sphere of body "
                           "wheel_left with the robot file's wheel radius 0.060300 m"),
            std::string::npos);
}

TEST_F(ExternalModelErrors, ActuatorWithoutTorqueLimit) {
  const std::string xml = ReplaceAttribute(
      xml_, "<motor name=\"hip_front_left\" joint=\"hip_front_left\" gear=\"1\" ctrlrange=\"",
      "0 0");
  EXPECT_EQ(Load(xml),
            "bad.xml: actuator 'hip_front_left' needs a symmetric ctrlrange (its torque limit)");
}

TEST_F(ExternalModelErrors, MalformedXmlAndMissingFile) {
  EXPECT_NE(Load("<mujoco><worldbody></mujoco>").find("bad.xml: MuJoCo cannot load the MJCF: "),
            std::string::npos);
  EXPECT_EQ(ErrorOf([&] { (void)MujocoPlant::LoadExternal("/nonexistent/robot.xml", robot_); }),
            "/nonexistent/robot.xml: cannot open the MJCF file");
}

TEST(SimModelOptions, InvalidOptionsAreRejectedByName) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/dm_balance.yaml");
  SimModelOptions o;
  o.timestep_s = 0.0;
  EXPECT_EQ(ErrorOf([&] { (void)GenerateMjcf(robot, o); }),
            "sim model options: timestep_s = 0: must be in (0, 0.01]");
  o = SimModelOptions{};
  o.reference_leg_length_m = 0.5;
  EXPECT_NE(ErrorOf([&] {
              (void)GenerateMjcf(robot, o);
            }).find("sim model options: reference_leg_length_m = 0.5: must be reachable"),
            std::string::npos);
  o = SimModelOptions{};
  o.hip_damping_nms = -1.0;
  EXPECT_EQ(ErrorOf([&] { (void)GenerateMjcf(robot, o); }),
            "sim model options: hip_damping_nms = -1: must be >= 0 and finite");
}

}  // namespace
}  // namespace wheelleg::sim
