// The fallen start poses of the plant (NamedPose::kLyingFront/Back/Side, docs/sim.md "Fallen
// poses") and the scripted person (MujocoPlant::PlaceUpright): the recover mode's test bench.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "sim_test_util.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim {
namespace {

using dynamics::WheelLegIndex;
using testing::kPresets;

/// World up expressed in the body frame of the base (IMU frame: x forward, y left, z up).
Eigen::Vector3d UpInBody(const MujocoPlant& plant) {
  SensorReadings s;
  plant.ReadSensors(&s);
  return s.imu_orientation_WI.conjugate() * Eigen::Vector3d::UnitZ();
}

class Lying : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override { robot_ = robot::LoadRobotConfig(GetParam()); }
  robot::RobotConfig robot_;
};

// Each lying pose comes to rest (Reset checks every speed < 0.05 at the end), with the time reset
// to 0, the loop closed, and the body where the name says: front = nose down (the body's x axis
// points down: up has a negative x component in the body frame), back = nose up; side: see below.
TEST_P(Lying, LyingPosesComeToRestWhereTheirNameSays) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  for (NamedPose pose : {NamedPose::kLyingFront, NamedPose::kLyingBack, NamedPose::kLyingSide}) {
    ASSERT_EQ(plant.Reset(pose), SimStatus::kOk) << plant.status_message();
    EXPECT_DOUBLE_EQ(plant.time_s(), 0.0);
    const Eigen::Vector3d up = UpInBody(plant);
    GroundTruth gt;
    plant.GetGroundTruth(&gt);
    std::printf(
        "%s pose %d: up in body (%.3f %.3f %.3f), phi %.3f, legs L0 %.4f theta %.3f, "
        "base height %.4f, loop %.2g m\n",
        robot_.name.c_str(), static_cast<int>(pose), up.x(), up.y(), up.z(),
        gt.state[WheelLegIndex::kPhi], gt.legs[0].leg_length_m, gt.legs[0].theta_rad,
        gt.base_height_m, plant.max_loop_error_m());
    EXPECT_LT(plant.max_loop_error_m(), 1e-3);
    if (pose == NamedPose::kLyingFront) {
      EXPECT_LT(up.x(), -0.8);  // within 37 deg of nose straight down
      EXPECT_LT(std::abs(up.y()), 0.1);
    } else if (pose == NamedPose::kLyingBack) {
      EXPECT_GT(up.x(), 0.8);
      EXPECT_LT(std::abs(up.y()), 0.1);
    } else {
      // Turned onto its side the generated model does not stay there: the tyres stick out
      // beyond the body (half track 3 R, body inside the legs), so it rolls on over its top and
      // rests upside down.
      EXPECT_LT(up.z(), -0.9);
    }
  }
}

// The scripted person: upright in the sitting pose at the same x, the time kept, at rest.
TEST_P(Lying, PlaceUprightKeepsTheTimeAndSitsTheRobotOnItsWheels) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  ASSERT_EQ(plant.Reset(NamedPose::kLyingSide), SimStatus::kOk) << plant.status_message();
  for (int k = 0; k < 300; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  GroundTruth before;
  plant.GetGroundTruth(&before);
  ASSERT_EQ(plant.PlaceUpright(), SimStatus::kOk) << plant.status_message();
  EXPECT_NEAR(plant.time_s(), 0.3, 1e-9);
  GroundTruth after;
  plant.GetGroundTruth(&after);
  EXPECT_NEAR(after.state[WheelLegIndex::kPhi], 0.0, 1e-9);
  EXPECT_NEAR(after.state[WheelLegIndex::kX], before.state[WheelLegIndex::kX], 1e-9);
  EXPECT_NEAR(after.legs[0].leg_length_m, robot_.dynamics.leg_length_min_m, 1e-9);
  EXPECT_NEAR(UpInBody(plant).z(), 1.0, 1e-9);
  ASSERT_EQ(plant.Step(), SimStatus::kOk) << plant.status_message();
}

INSTANTIATE_TEST_SUITE_P(Presets, Lying, ::testing::ValuesIn(kPresets));

}  // namespace
}  // namespace wheelleg::sim
