// MujocoPlant: reset poses, sensors and their conventions, torques, pushes, error statuses, loop
// closure and static sanity (issue 10, items 2 and 3).
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "alloc_counter.hpp"
#include "balance_controller.hpp"
#include "sim_test_util.hpp"
#include "wheelleg/sim/mujoco_plant.hpp"

namespace wheelleg::sim {
namespace {

using dynamics::WheelLegIndex;
using testing::kPresets;

class Plant : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override { robot_ = robot::LoadRobotConfig(GetParam()); }
  robot::RobotConfig robot_;
};

// Reset solves the five-bar IK: at t = 0 the loop is closed, the lower wheel touches the ground
// and the ground truth (computed from world positions, not from kinematics/) is the request.
TEST_P(Plant, ResetPlacesTheRequestedPoseWithTheLoopClosedAndTheWheelsOnTheGround) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  const double lmin = robot_.dynamics.leg_length_min_m, lmax = robot_.dynamics.leg_length_max_m;
  const InitialPose poses[] = {plant.NamedInitialPose(NamedPose::kSitting),
                               plant.NamedInitialPose(NamedPose::kStanding),
                               {0.7 * lmin + 0.3 * lmax, 0.2, -0.1, 0.5, 0.0},
                               {lmax, -0.15, 0.25, -0.3, 0.01}};
  for (const InitialPose& p : poses) {
    ASSERT_EQ(plant.Reset(p), SimStatus::kOk) << plant.status_message();
    GroundTruth t;
    plant.GetGroundTruth(&t);
    for (const LegTruth& leg : t.legs) {
      EXPECT_NEAR(leg.leg_length_m, p.leg_length_m, 1e-9);
      EXPECT_NEAR(leg.theta_rad, p.theta_rad, 1e-9);
      EXPECT_LT(leg.loop_error_m, 1e-9);
      EXPECT_NEAR(leg.leg_length_rate_mps, 0.0, 1e-12);
    }
    EXPECT_NEAR(t.state[WheelLegIndex::kPhi], p.phi_rad, 1e-9);
    EXPECT_NEAR(t.state[WheelLegIndex::kX], p.x_m, 1e-9);
    EXPECT_NEAR(t.yaw_rad, 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(plant.time_s(), 0.0);
    // Wheel centres at R + clearance above the ground.
    for (const char* w : {"wheel_left", "wheel_right"}) {
      const int id = mj_name2id(plant.model(), mjOBJ_BODY, w);
      EXPECT_NEAR(plant.data()->xpos[3 * id + 2], robot_.dynamics.wheel_radius_m + p.clearance_m,
                  1e-9);
    }
  }
}

TEST_P(Plant, UnreachableOrNonFinitePoseIsRejectedAndChangesNothing) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  ASSERT_EQ(plant.Reset(InitialPose{testing::StandingLegLength(robot_), 0.1, 0.0}), SimStatus::kOk);
  for (int k = 0; k < 10; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  const std::vector<double> qpos(plant.data()->qpos, plant.data()->qpos + plant.model()->nq);
  const double t = plant.time_s();
  EXPECT_EQ(plant.Reset(InitialPose{2.0, 0.0, 0.0}), SimStatus::kInvalidInput);
  EXPECT_NE(std::string(plant.status_message()).find("Reset: leg length 2 m"), std::string::npos)
      << plant.status_message();
  EXPECT_EQ(plant.Reset(InitialPose{std::nan(""), 0.0, 0.0}), SimStatus::kInvalidInput);
  EXPECT_EQ(plant.Reset(InitialPose{0.1, 0.0, 2.0}), SimStatus::kInvalidInput);
  EXPECT_EQ(plant.time_s(), t);
  for (int i = 0; i < plant.model()->nq; ++i) EXPECT_EQ(plant.data()->qpos[i], qpos[i]);
  EXPECT_EQ(plant.status(), SimStatus::kOk);
  EXPECT_EQ(plant.Step(), SimStatus::kOk);
}

// The sensors, read through kinematics/ exactly as the runtime will (five-bar FK, theta =
// phi0 - pi/2 - phi, phi = -pitch of the REP-103 IMU), agree with the geometric ground truth, at
// rest and while the robot falls (rates included).
TEST_P(Plant, SensorsThroughKinematicsAgreeWithTheGroundTruth) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  const double l0 = testing::StandingLegLength(robot_);
  ASSERT_EQ(plant.Reset(InitialPose{l0, 0.1, 0.15}), SimStatus::kOk);
  const lqr::WheelLegGain no_lqr = lqr::WheelLegGain::Zero();
  testing::BalanceController hold(plant, no_lqr, l0, /*lqr_on=*/false);
  double worst_angle = 0.0, worst_rate = 0.0, max_rate = 0.0;
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(plant.Step1(), SimStatus::kOk) << plant.status_message();
    ASSERT_TRUE(hold.Update(&plant));
    const testing::SensedState s = testing::SenseState(plant, hold.sensors(), hold.truth());
    const GroundTruth& t = hold.truth();
    for (int i = 0; i < 2; ++i) {
      worst_angle = std::max(worst_angle, std::abs(s.legs[i].theta_rad - t.legs[i].theta_rad));
      worst_angle =
          std::max(worst_angle, std::abs(s.legs[i].leg_length_m - t.legs[i].leg_length_m));
      const double er = std::abs(s.legs[i].theta_rate_radps - t.legs[i].theta_rate_radps);
      worst_rate = std::max(worst_rate, er);
      max_rate = std::max(max_rate, std::abs(t.legs[i].theta_rate_radps));
    }
    worst_angle =
        std::max(worst_angle, std::abs(s.x[WheelLegIndex::kPhi] - t.state[WheelLegIndex::kPhi]));
    worst_rate = std::max(worst_rate,
                          std::abs(s.x[WheelLegIndex::kPhiDot] - t.state[WheelLegIndex::kPhiDot]));
    ASSERT_EQ(plant.Step2(), SimStatus::kOk) << plant.status_message();
  }
  // The robot really moved (falls forward: theta grows), so the rates were exercised.
  EXPECT_GT(max_rate, 0.5);
  // Sensed vs true differ only by the loop-closure slack (~1e-5 m) over the link lengths.
  EXPECT_LT(worst_angle, 1e-3);
  EXPECT_LT(worst_rate, 1e-2 * max_rate);
  RecordProperty("worst_angle", std::to_string(worst_angle));
  RecordProperty("worst_rate", std::to_string(worst_rate));
}

// Positive hip torque T1 turns phi1 positive (the joint sense of five_bar.hpp) and a positive
// wheel torque rolls the wheel forward: with the robot held in the air (clearance), from rest.
TEST_P(Plant, TorquesActInTheJointSense) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  ASSERT_EQ(plant.Reset(InitialPose{testing::StandingLegLength(robot_), 0.0, 0.0, 0.0, 0.5}),
            SimStatus::kOk);
  SensorReadings s0, s1;
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  plant.ReadSensors(&s0);
  JointTorques t{};
  t[kLeft].wheel_nm = 0.2 * plant.torque_limits()[kLeft].wheel_nm;
  t[kRight].wheel_nm = -0.2 * plant.torque_limits()[kRight].wheel_nm;
  ASSERT_EQ(plant.SetJointTorques(t), SimStatus::kOk);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  for (int k = 0; k < 20; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  plant.ReadSensors(&s1);
  EXPECT_GT(s1.legs[kLeft].wheel_rate_radps, 0.0);
  EXPECT_LT(s1.legs[kRight].wheel_rate_radps, 0.0);
  EXPECT_DOUBLE_EQ(s1.legs[kLeft].wheel_torque_nm, t[kLeft].wheel_nm);
  // Over-limit torques are clamped at the actuator limit.
  JointTorques big{};
  big[kLeft].hip_rear_nm = 1e6;
  big[kRight].hip_front_nm = -1e6;
  JointTorques applied{};
  ASSERT_EQ(plant.SetJointTorques(big, &applied), SimStatus::kOk);
  EXPECT_DOUBLE_EQ(applied[kLeft].hip_rear_nm, robot_.five_bar.params.joint_torque_max_nm);
  EXPECT_DOUBLE_EQ(applied[kRight].hip_front_nm, -robot_.five_bar.params.joint_torque_max_nm);
  // A non-finite torque is rejected and leaves the previous command in place.
  JointTorques bad = big;
  bad[kRight].wheel_nm = std::nan("");
  EXPECT_EQ(plant.SetJointTorques(bad), SimStatus::kInvalidInput);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  SensorReadings s2;
  plant.ReadSensors(&s2);
  EXPECT_DOUBLE_EQ(s2.legs[kLeft].hip_rear_torque_nm, robot_.five_bar.params.joint_torque_max_nm);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  // The rear thigh of the left leg was pushed towards larger phi1 by +3/20 N*m ... measured over
  // a fresh run: T1 > 0 alone on a leg in the air increases phi1.
  ASSERT_EQ(plant.Reset(InitialPose{testing::StandingLegLength(robot_), 0.0, 0.0, 0.0, 0.5}),
            SimStatus::kOk);
  JointTorques hip{};
  hip[kLeft].hip_rear_nm = 0.05 * robot_.five_bar.params.joint_torque_max_nm;
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  plant.ReadSensors(&s0);
  ASSERT_EQ(plant.SetJointTorques(hip), SimStatus::kOk);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  for (int k = 0; k < 10; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  plant.ReadSensors(&s1);
  EXPECT_GT(s1.legs[kLeft].phi1_rate_radps, 0.0);
  EXPECT_GT(s1.legs[kLeft].phi1_rad, s0.legs[kLeft].phi1_rad);
}

// An impulse of J N*s on the robot in the air changes its total linear momentum by J (hand:
// momentum theorem; gravity acts along z only) and, applied above the CoM, pitches it nose-down;
// a held force F changes it by F t until cleared.
TEST_P(Plant, ImpulseChangesTheMomentumByItsValue) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  ASSERT_EQ(plant.Reset(InitialPose{testing::StandingLegLength(robot_), 0.0, 0.0, 0.0, 0.5}),
            SimStatus::kOk);
  const double mass =
      robot_.dynamics.body_mass_kg + robot_.dynamics.leg_mass_kg + robot_.dynamics.wheel_mass_kg;
  const double impulse = 0.1 * mass;  // 0.1 m/s
  mjData* scratch = mj_makeData(plant.model());
  auto momentum_x = [&] {
    mj_copyData(scratch, plant.model(), plant.data());
    mj_subtreeVel(plant.model(), scratch);
    return mass * scratch->subtree_linvel[3 * 1];  // body 1 = base: the whole robot
  };
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  const double p0 = momentum_x();
  const double height = plant.data()->xipos[3 * 1 + 2] + 0.05;
  ASSERT_EQ(plant.ApplyImpulse(Eigen::Vector3d(impulse, 0.0, 0.0), height), SimStatus::kOk);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  // Euler in generalized coordinates conserves momentum only to O(dt): 0.2 % here.
  EXPECT_NEAR(momentum_x() - p0, impulse, 2e-3 * impulse);
  GroundTruth t;
  plant.GetGroundTruth(&t);
  EXPECT_LT(t.state[WheelLegIndex::kPhiDot], 0.0);  // pushed above the CoM: nose down
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  // Only one step: the momentum no longer changes (beyond the same integration drift).
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  const double p1 = momentum_x();
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  EXPECT_NEAR(momentum_x(), p1, 1e-4 * impulse);
  // A constant force F for 50 steps, then cleared: momentum change F * 50 dt, then no more.
  const double p_before = momentum_x();
  const double force = 0.5 * mass, change = force * 50 * plant.timestep_s();
  ASSERT_EQ(plant.SetExternalForce(Eigen::Vector3d(force, 0.0, 0.0), height), SimStatus::kOk);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  for (int k = 0; k < 49; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  plant.ClearExternalForce();
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  const double p2 = momentum_x();
  EXPECT_NEAR(p2 - p_before, change, 2e-3 * change);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  for (int k = 0; k < 20; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  EXPECT_NEAR(momentum_x(), p2, 2e-3 * change);
  ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  mj_deleteData(scratch);
  EXPECT_EQ(plant.ApplyImpulse(Eigen::Vector3d(std::nan(""), 0, 0), 0.1), SimStatus::kInvalidInput);
  EXPECT_EQ(plant.SetExternalForce(Eigen::Vector3d::Zero(), std::nan("")),
            SimStatus::kInvalidInput);
}

// Static sanity: standing balanced with the motors holding, the floor carries the whole weight
// and the accelerometer reads g.
// Hand: dm_balance (1.44 + 0.045 + 0.6) kg * 9.8 = 20.433 N; rm_infantry (10.6 + 1.2 + 1.6) kg *
// 9.81 = 131.454 N. Tolerance 0.1 %: the remaining accelerations of a robot at rest.
TEST_P(Plant, StandingRobotWeighsItsTotalMass) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  const double l0 = testing::StandingLegLength(robot_);
  const double weight = std::string(GetParam()).find("dm_") != std::string::npos ? 20.433 : 131.454;
  ASSERT_EQ(plant.Reset(InitialPose{l0, 0.0, 0.0}), SimStatus::kOk);
  testing::BalanceController c(plant, testing::LqrGain(robot_, l0), l0, true);
  double sum = 0.0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  int n = 0;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(plant.Step1(), SimStatus::kOk) << plant.status_message();
    ASSERT_TRUE(c.Update(&plant));
    ASSERT_EQ(plant.Step2(), SimStatus::kOk) << plant.status_message();
    if (k >= 1500) {
      sum += plant.FloorNormalForce();
      accel += c.sensors().imu_accel_mps2_I;
      ++n;
    }
  }
  EXPECT_NEAR(sum / n, weight, 1e-3 * weight);
  // The accelerometer at rest reads the specific force: +g along the IMU's z (up), 0 elsewhere.
  accel /= n;
  const double g = robot_.dynamics.gravity_mps2;
  EXPECT_NEAR(accel.z(), g, 1e-3 * g);
  EXPECT_NEAR(accel.x(), 0.0, 1e-3 * g);
  EXPECT_NEAR(accel.y(), 0.0, 1e-3 * g);
  RecordProperty("normal_force_n", std::to_string(sum / n));
}

// Five seconds of motion (balance from a tilt, a push, squat to the shortest and stretch to the
// longest leg): the loop stays closed below 1 mm and MuJoCo reports no warning.
TEST_P(Plant, LoopStaysClosedBelowOneMillimetreWhileMoving) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  const double lmin = robot_.dynamics.leg_length_min_m, lmax = robot_.dynamics.leg_length_max_m;
  const double l0 = testing::StandingLegLength(robot_);
  ASSERT_EQ(plant.Reset(InitialPose{l0, 0.1, 0.0}), SimStatus::kOk);
  const double mass =
      robot_.dynamics.body_mass_kg + robot_.dynamics.leg_mass_kg + robot_.dynamics.wheel_mass_kg;
  const dynamics::WheelLegModel model(robot_.dynamics);
  const lqr::GainScheduleResult schedule =
      lqr::ComputeGainSchedule(model, robot_.lqr, lqr::GainScheduleOptions{});
  ASSERT_TRUE(schedule.ok) << schedule.message;
  testing::BalanceController c(plant, schedule.schedule.Evaluate(l0), l0, true);
  double worst = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const double t = 0.001 * k;
    // Leg length: hold, squat to lmin over 1 s, hold, stretch to lmax over 1 s, hold.
    double l_ref = l0;
    if (t > 1.5 && t <= 2.5) l_ref = l0 + (lmin - l0) * (t - 1.5);
    if (t > 2.5 && t <= 3.0) l_ref = lmin;
    if (t > 3.0 && t <= 4.0) l_ref = lmin + (lmax - lmin) * (t - 3.0);
    if (t > 4.0) l_ref = lmax;
    c.SetLegLength(l_ref, schedule.schedule.Evaluate(l_ref));
    if (k == 800) {
      ASSERT_EQ(plant.ApplyImpulse(Eigen::Vector3d(0.1 * mass, 0.0, 0.0), l0), SimStatus::kOk);
    }
    ASSERT_EQ(plant.Step1(), SimStatus::kOk) << plant.status_message();
    ASSERT_TRUE(c.Update(&plant)) << "t = " << t;
    ASSERT_EQ(plant.Step2(), SimStatus::kOk) << plant.status_message();
    for (double e : plant.LoopClosureError()) worst = std::max(worst, e);
  }
  GroundTruth truth;
  plant.GetGroundTruth(&truth);
  EXPECT_LT(std::abs(truth.state[WheelLegIndex::kPhi]), 0.05);  // still upright
  EXPECT_NEAR(truth.legs[kLeft].leg_length_m, lmax, 0.01);
  EXPECT_LT(worst, 1e-3);
  EXPECT_DOUBLE_EQ(plant.max_loop_error_m(), std::max(worst, plant.max_loop_error_m()));
  RecordProperty("max_loop_error_m", std::to_string(worst));
  std::printf("[ sim ] %s: max loop-closure error %.4f mm\n", GetParam(), worst * 1e3);
}

// A diverging simulation is an error status, latched, never a silent reset; MuJoCo writes no
// MUJOCO_LOG.TXT into the working directory.
TEST_P(Plant, DivergenceIsALatchedErrorNotASilentReset) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  ASSERT_EQ(plant.Reset(NamedPose::kStanding), SimStatus::kOk);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(plant.Step(), SimStatus::kOk);
  ASSERT_EQ(plant.ApplyImpulse(Eigen::Vector3d(1e13, 0.0, 0.0), 0.1), SimStatus::kOk);
  SimStatus s = SimStatus::kOk;
  for (int k = 0; k < 5 && s == SimStatus::kOk; ++k) s = plant.Step();
  EXPECT_EQ(s, SimStatus::kDiverged);
  EXPECT_NE(std::string(plant.status_message()).find("MuJoCo warning"), std::string::npos)
      << plant.status_message();
  const double t = plant.time_s();
  EXPECT_EQ(plant.Step1(), SimStatus::kDiverged);  // latched: no step
  EXPECT_EQ(plant.Step2(), SimStatus::kDiverged);
  EXPECT_EQ(plant.time_s(), t);
  EXPECT_FALSE(std::filesystem::exists("MUJOCO_LOG.TXT"));
  // Reset clears the latch.
  ASSERT_EQ(plant.Reset(NamedPose::kStanding), SimStatus::kOk);
  EXPECT_EQ(plant.Step(), SimStatus::kOk);
}

TEST_P(Plant, StepOutOfSequenceIsAnError) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  ASSERT_EQ(plant.Reset(NamedPose::kSitting), SimStatus::kOk);
  EXPECT_EQ(plant.Step2(), SimStatus::kSequenceError);
  EXPECT_STREQ(plant.status_message(), "Step2 called without Step1");
  EXPECT_EQ(plant.Step1(), SimStatus::kSequenceError);  // latched
  ASSERT_EQ(plant.Reset(NamedPose::kSitting), SimStatus::kOk);
  ASSERT_EQ(plant.Step1(), SimStatus::kOk);
  EXPECT_EQ(plant.Step1(), SimStatus::kSequenceError);
}

// The real-time calls allocate nothing (tests/support/alloc_counter.hpp).
TEST_P(Plant, StepLoopAllocatesNothing) {
  MujocoPlant plant = MujocoPlant::Generated(robot_);
  const double l0 = testing::StandingLegLength(robot_);
  ASSERT_EQ(plant.Reset(InitialPose{l0, 0.05, 0.0}), SimStatus::kOk);
  testing::BalanceController c(plant, testing::LqrGain(robot_, l0), l0, true);
  SensorReadings s;
  GroundTruth t;
  for (int k = 0; k < 10; ++k) {  // warm-up
    ASSERT_EQ(plant.Step1(), SimStatus::kOk);
    ASSERT_TRUE(c.Update(&plant));
    ASSERT_EQ(plant.Step2(), SimStatus::kOk);
  }
  std::size_t allocations = 0;
  {
    wheelleg::testing::AllocationScope scope;
    for (int k = 0; k < 200; ++k) {
      if (plant.Step1() != SimStatus::kOk) break;
      plant.ReadSensors(&s);
      plant.GetGroundTruth(&t);
      (void)plant.LoopClosureError();
      (void)plant.SetJointTorques(JointTorques{});
      if (k == 100) (void)plant.ApplyImpulse(Eigen::Vector3d(0.01, 0.0, 0.0), 0.1);
      (void)plant.SetExternalForce(Eigen::Vector3d(0.1, 0.0, 0.0), 0.1);
      if (plant.Step2() != SimStatus::kOk) break;
      (void)plant.FloorNormalForce();
    }
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(plant.status(), SimStatus::kOk);
}

INSTANTIATE_TEST_SUITE_P(Presets, Plant, ::testing::ValuesIn(kPresets));

}  // namespace
}  // namespace wheelleg::sim
