// Sign conventions against the dynamics model. (The motor -> joint mapping and the left/right
// mirroring live in the drivers' can: direction; their end-to-end test is
// tests/robot/test_leg_signs.cpp.)
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "alloc_counter.hpp"
#include "finite_difference.hpp"
#include "kinematics_test_util.hpp"
#include "wheelleg/kinematics/leg_state.hpp"

namespace wheelleg::kinematics {
namespace {

using std::numbers::pi;
using testing::SampleGenerator;

// World side view (x forward, z up) of the wheel relative to the hip midpoint M, built directly
// from the geometry: the five-bar frame's x axis is the body's forward axis, rotated
// counter-clockwise by the pitch phi, and its y axis points down in the body.
Eigen::Vector2d WheelFromHipInWorld(const FiveBarPose& pose, double l5_m, double pitch_rad) {
  const Eigen::Vector2d body_forward(std::cos(pitch_rad), std::sin(pitch_rad));
  const Eigen::Vector2d body_down(std::sin(pitch_rad), -std::cos(pitch_rad));
  const Eigen::Vector2d v = pose.c_m - Eigen::Vector2d(0.5 * l5_m, 0.0);
  return v.x() * body_forward + v.y() * body_down;
}

// theta of the dynamics model read off the world geometry: wheel - hip = L0(-sin th, -cos th).
double ThetaFromWorld(const Eigen::Vector2d& wheel_from_hip) {
  return std::atan2(-wheel_from_hip.x(), -wheel_from_hip.y());
}

TEST(LegStateConvention, VerticalLegOnUprightBodyIsThetaZero) {
  EXPECT_DOUBLE_EQ(ThetaFromPhi0(pi / 2.0, 0.0), 0.0);
  // Nose-up pitch with the leg fixed in the body (phi0 constant): theta = -phi.
  EXPECT_DOUBLE_EQ(ThetaFromPhi0(pi / 2.0, 0.2), -0.2);
  // Wheel behind the hip on an upright body (phi0 > pi/2 means C behind M): theta > 0, the
  // dynamics model's "hip ahead of the wheel".
  EXPECT_GT(ThetaFromPhi0(pi / 2.0 + 0.1, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(Phi0FromTheta(ThetaFromPhi0(1.3, 0.4), 0.4), 1.3);
}

TEST(LegStateConvention, ThetaAgreesWithTheWorldGeometryOfTheDynamicsModel) {
  const FiveBarConfig c = test::LoadPreset("config/rm_infantry.yaml");
  const FiveBar leg(c.params);
  SampleGenerator gen(3);
  int checked = 0;
  while (checked < 200) {
    const JointVector q(gen.Uniform(1.6, 3.4), gen.Uniform(-0.2, 1.5));
    FiveBarPose pose;
    if (leg.Forward(q, &pose) != FiveBarStatus::kOk) continue;
    const double pitch = gen.Uniform(-0.5, 0.5);
    const Eigen::Vector2d w = WheelFromHipInWorld(pose, c.params.geometry.l5_m, pitch);
    EXPECT_NEAR(std::remainder(ThetaFromPhi0(pose.phi0_rad, pitch) - ThetaFromWorld(w), 2 * pi),
                0.0, 1e-12);
    EXPECT_NEAR(w.norm(), pose.leg_length_m, 1e-12);
    ++checked;
  }
}

// The model's Tp: on the leg in the theta sense, reaction on the body in the phi sense. The hip
// motors' power T . dq must equal F dL0 + Tp (dtheta + dphi) with dtheta, dL0 measured on the
// world geometry by central differences in time (not through J or ThetaFromPhi0).
TEST(LegStateConvention, ModelHipTorqueIsTheFiveBarPhi0Torque) {
  const FiveBarConfig c = test::LoadPreset("config/dm_balance.yaml");
  FiveBarParams p = c.params;
  p.joint_torque_max_nm = 500.0;
  const FiveBar leg(p);
  SampleGenerator gen(11);
  int checked = 0;
  while (checked < 200) {
    const JointVector q(gen.Uniform(1.6, 3.4), gen.Uniform(-0.2, 1.5));
    const Eigen::Vector2d dq(gen.Uniform(-10, 10), gen.Uniform(-10, 10));
    const double pitch = gen.Uniform(-0.4, 0.4), dpitch = gen.Uniform(-5, 5);
    const double force = gen.Uniform(-50, 50), tp = gen.Uniform(-2, 2);
    FiveBarPose pose, plus, minus;
    if (leg.Forward(q, &pose) != FiveBarStatus::kOk) continue;
    const double h = 1e-6;
    if (leg.Forward(q + h * dq, &plus) != FiveBarStatus::kOk) continue;
    if (leg.Forward(q - h * dq, &minus) != FiveBarStatus::kOk) continue;
    Eigen::Vector2d t;
    ASSERT_EQ(leg.VirtualToJoint(pose, force, tp, &t), FiveBarStatus::kOk);
    const double l5 = p.geometry.l5_m;
    const double th_p = ThetaFromWorld(WheelFromHipInWorld(plus, l5, pitch + h * dpitch));
    const double th_m = ThetaFromWorld(WheelFromHipInWorld(minus, l5, pitch - h * dpitch));
    const double dtheta = std::remainder(th_p - th_m, 2 * pi) / (2 * h);
    const double dl = (plus.leg_length_m - minus.leg_length_m) / (2 * h);
    const double task_power = force * dl + tp * (dtheta + dpitch);
    EXPECT_NEAR(t.dot(dq), task_power, 1e-5 * std::max(1.0, std::abs(task_power)));
    // And the leg state reports the same rates.
    const LegState s = LegStateFromPose(pose, dq, pitch, dpitch);
    EXPECT_NEAR(s.theta_rate_radps, dtheta, 1e-5 * std::max(1.0, std::abs(dtheta)));
    EXPECT_NEAR(s.leg_length_rate_mps, dl, 1e-6);
    EXPECT_NEAR(s.theta_rad, ThetaFromWorld(WheelFromHipInWorld(pose, l5, pitch)), 1e-12);
    ++checked;
  }
}

TEST(LegStateRealTime, LegStateAllocatesNothing) {
  const FiveBarConfig c = test::LoadPreset("config/dm_balance.yaml");
  const FiveBar leg(c.params);
  FiveBarPose pose;
  double sink = 0.0;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    const JointVector q(2.3 + 0.001 * i, 0.84);
    if (HasResult(leg.Forward(q, &pose))) {
      const LegState s = LegStateFromPose(pose, Eigen::Vector2d(1.0, 2.0), 0.1, 0.2);
      sink += s.theta_rad + s.leg_length_rate_mps;
    }
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace wheelleg::kinematics
