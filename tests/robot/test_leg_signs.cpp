// End-to-end sign test of the one motor -> joint mapping (issue 8): emulated motors on the
// virtual CAN bus -> drivers::MotorBus (can: direction / zero_offset_rad) -> the joints named
// in legs: -> five-bar FK -> LegState, for both legs; and back: a virtual [F; Tp] -> VMC ->
// joint torques -> MotorBus::SetTorque -> the torque each emulated motor applies.
//
// Hand derivation of the motor senses (independent of the code under test). A motor's own
// positive sense is a right-hand rotation about the axis out of its output face. Both presets
// mount identical motors mirrored: the left hip and wheel motors face outwards along the robot's
// +y (left), the right ones along -y. The five-bar angles increase when a link turns from
// pointing forward towards pointing down (docs/kinematics.md), i.e. a right-hand rotation about
// +y; a wheel rolling the robot forward also turns about +y (v = omega x r at the contact point).
// So for one physical motion, a left motor turns +omega in its own sense and a right motor
// -omega: direction +1 on the left and -1 on the right (both presets), zero offsets 0 (encoders
// zeroed at the five-bar angle). The joint angles of a pose are computed here with the law of
// cosines, not with kinematics::FiveBar::Inverse.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "drivers_test_rig.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/kinematics/leg_state.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::robot {
namespace {

using kinematics::LegSide;
using std::numbers::pi;

struct Pose {
  double l0_m, phi0_rad;
};

// Joint angles (phi1, phi4) of the knees-out leg whose axle is at L0, phi0 (hand IK: law of
// cosines in the triangles A-B-C and E-D-C; rear knee B behind the line A->C, front knee D in
// front of E->C; angles from +x (forward) towards +y (down)).
Eigen::Vector2d HandIk(const kinematics::FiveBarGeometry& g, const Pose& p) {
  const double xc = g.l5_m / 2.0 + p.l0_m * std::cos(p.phi0_rad);
  const double yc = p.l0_m * std::sin(p.phi0_rad);
  const double ac = std::hypot(xc, yc), ec = std::hypot(xc - g.l5_m, yc);
  const double phi1 = std::atan2(yc, xc) +
                      std::acos((g.l1_m * g.l1_m + ac * ac - g.l2_m * g.l2_m) / (2 * g.l1_m * ac));
  const double phi4 = std::atan2(yc, xc - g.l5_m) -
                      std::acos((g.l4_m * g.l4_m + ec * ec - g.l3_m * g.l3_m) / (2 * g.l4_m * ec));
  return {phi1, phi4};
}

// The quantisation of the DM MIT feedback frame: 16 bits over +-PMAX for the position, 12 bits
// over +-VMAX for the speed (reference section 1): the tolerances of the round trip.
double PositionLsb(const drivers::MotorConfig& m) {
  return 2 * m.dm_limits.position_max_rad / 65535;
}
double VelocityLsb(const drivers::MotorConfig& m) {
  return 2 * m.dm_limits.velocity_max_radps / 4095;
}

class LegSigns : public ::testing::TestWithParam<const char*> {};

TEST_P(LegSigns, EmulatedMotorsToLegStateAndVmcBackToTheMotorsBothSides) {
  const RobotConfig cfg = LoadRobotConfig(GetParam());
  const auto& g = cfg.five_bar.params.geometry;
  const kinematics::FiveBar leg(cfg.five_bar.params);
  drivers::test::Rig rig(cfg.can);
  rig.BringUp();

  // One physical pose for both legs (the robot symmetric about its mid-plane): leg 0.02 m
  // shorter than the middle of the range, the wheel behind the hip (phi0 > pi/2), extending at
  // 0.1 m/s and turning towards larger phi0 at 0.5 rad/s; body pitched 0.05 rad nose-up, pitch
  // rate 0.2 rad/s; the wheels roll the robot forward at 3 rad/s.
  const double l0 = 0.5 * (cfg.dynamics.leg_length_min_m + cfg.dynamics.leg_length_max_m) - 0.02;
  const Pose pose{l0, pi / 2 + 0.15};
  const double dl0 = 0.1, dphi0 = 0.5, pitch = 0.05, pitch_rate = 0.2, wheel_radps = 3.0;
  const Eigen::Vector2d q = HandIk(g, pose);
  const double h = 1e-6;
  const Eigen::Vector2d dq = (HandIk(g, {l0 + dl0 * h, pose.phi0_rad + dphi0 * h}) -
                              HandIk(g, {l0 - dl0 * h, pose.phi0_rad - dphi0 * h})) /
                             (2 * h);
  ASSERT_TRUE(leg.WithinLimits(q)) << q.transpose();

  for (LegSide side : {LegSide::kLeft, LegSide::kRight}) {
    const double sense = side == LegSide::kLeft ? 1.0 : -1.0;  // own sense of each motor
    rig.Emulator(cfg.leg(side).name(LegJoint::kJoint1)).SetShaftState(sense * q[0], sense * dq[0]);
    rig.Emulator(cfg.leg(side).name(LegJoint::kJoint4)).SetShaftState(sense * q[1], sense * dq[1]);
    rig.Emulator(cfg.leg(side).name(LegJoint::kWheel)).SetShaftState(0.0, sense * wheel_radps);
  }
  rig.CycleN(3);

  for (LegSide side : {LegSide::kLeft, LegSide::kRight}) {
    SCOPED_TRACE(side == LegSide::kLeft ? "left" : "right");
    const drivers::MotorState& s1 = rig.State(cfg.leg(side).name(LegJoint::kJoint1));
    const drivers::MotorState& s4 = rig.State(cfg.leg(side).name(LegJoint::kJoint4));
    const drivers::MotorState& sw = rig.State(cfg.leg(side).name(LegJoint::kWheel));
    ASSERT_EQ(s1.freshness, drivers::Freshness::kFresh);
    const auto& m1 = cfg.motor(side, LegJoint::kJoint1);
    // Joint sense straight from the drivers, the same on both sides.
    EXPECT_NEAR(s1.position_rad, q[0], PositionLsb(m1));
    EXPECT_NEAR(s4.position_rad, q[1], PositionLsb(m1));
    EXPECT_NEAR(s1.velocity_radps, dq[0], VelocityLsb(m1));
    EXPECT_NEAR(s4.velocity_radps, dq[1], VelocityLsb(m1));
    EXPECT_GT(sw.velocity_radps, 0.0);  // rolling forward is positive on both sides
    EXPECT_NEAR(sw.velocity_radps, wheel_radps, 0.05);

    kinematics::FiveBarPose fk;
    ASSERT_EQ(leg.Forward({s1.position_rad, s4.position_rad}, &fk), kinematics::FiveBarStatus::kOk);
    const kinematics::LegState ls =
        kinematics::LegStateFromPose(fk, {s1.velocity_radps, s4.velocity_radps}, pitch, pitch_rate);
    // Hand: L0 and phi0 as posed; theta = phi0 - pi/2 - pitch = 0.15 - 0.05 = 0.10 rad (> 0:
    // the hip ahead of the wheel), dtheta = dphi0 - dpitch = 0.5 - 0.2 = 0.3 rad/s.
    EXPECT_NEAR(ls.leg_length_m, l0, 2e-4);
    EXPECT_NEAR(ls.theta_rad, 0.10, 2e-3);
    EXPECT_NEAR(ls.leg_length_rate_mps, dl0, 0.01);
    EXPECT_NEAR(ls.theta_rate_radps, 0.3, 0.1);
    EXPECT_GT(ls.theta_rate_radps, 0.0);

    // Back: extend the leg (F > 0) and push the leg towards larger theta (Tp > 0).
    const double force = 10.0, tp = 0.3;
    Eigen::Vector2d t;
    ASSERT_TRUE(kinematics::HasResult(leg.VirtualToJoint(fk, force, tp, &t)));
    // Virtual work with the hand-IK speeds (independent of J): T . dq = F dL0 + Tp dphi0.
    EXPECT_NEAR(t.dot(dq), force * dl0 + tp * dphi0, 0.02 * (force * dl0 + tp * dphi0));
    for (LegJoint j : {LegJoint::kJoint1, LegJoint::kJoint4}) {
      auto [bus, i] = rig.Motor(cfg.leg(side).name(j));
      ASSERT_EQ(bus->SetTorque(i, j == LegJoint::kJoint1 ? t[0] : t[1]),
                drivers::CommandStatus::kOk);
    }
    const double wheel_t = 0.2;  // half of a lumped T = 0.4 N*m > 0: roll forward
    auto [wb, wi] = rig.Motor(cfg.leg(side).name(LegJoint::kWheel));
    ASSERT_EQ(wb->SetTorque(wi, wheel_t), drivers::CommandStatus::kOk);
  }
  rig.CycleN(2);
  for (LegSide side : {LegSide::kLeft, LegSide::kRight}) {
    SCOPED_TRACE(side == LegSide::kLeft ? "left" : "right");
    const double sense = side == LegSide::kLeft ? 1.0 : -1.0;
    kinematics::FiveBarPose fk;
    ASSERT_EQ(leg.Forward(q, &fk), kinematics::FiveBarStatus::kOk);
    Eigen::Vector2d t;
    ASSERT_TRUE(kinematics::HasResult(leg.VirtualToJoint(fk, 10.0, 0.3, &t)));
    const auto& m1 = cfg.motor(side, LegJoint::kJoint1);
    const double tol = 2 * m1.dm_limits.torque_max_nm / 4095;  // 12-bit MIT torque
    // Each motor applies the joint torque in its own sense: mirrored on the right.
    EXPECT_NEAR(rig.Emulator(cfg.leg(side).name(LegJoint::kJoint1)).applied_torque_nm(),
                sense * t[0], tol);
    EXPECT_NEAR(rig.Emulator(cfg.leg(side).name(LegJoint::kJoint4)).applied_torque_nm(),
                sense * t[1], tol);
    const double wheel = rig.Emulator(cfg.leg(side).name(LegJoint::kWheel)).applied_torque_nm();
    EXPECT_NEAR(wheel, sense * 0.2, 0.01);
    EXPECT_GT(sense * wheel, 0.0);
  }
}

// Hand sign of the VMC at the symmetric vertical pose (phi4 = pi - phi1): extending the leg
// swings both thighs down, the rear one (pointing back-down) towards smaller phi1, the front one
// towards larger phi4, so F > 0 needs T1 < 0 < T2 with |T1| = |T2|; turning the whole leg
// towards larger phi0 needs both positive and equal.
TEST_P(LegSigns, VmcSignsAtTheSymmetricPose) {
  const RobotConfig cfg = LoadRobotConfig(GetParam());
  const kinematics::FiveBar leg(cfg.five_bar.params);
  kinematics::FiveBarPose fk;
  ASSERT_EQ(leg.Forward({2.3, pi - 2.3}, &fk), kinematics::FiveBarStatus::kOk);
  Eigen::Vector2d t;
  ASSERT_TRUE(kinematics::HasResult(leg.VirtualToJoint(fk, 1.0, 0.0, &t)));
  EXPECT_LT(t[0], 0.0);
  EXPECT_GT(t[1], 0.0);
  EXPECT_NEAR(t[0], -t[1], 1e-12);
  ASSERT_TRUE(kinematics::HasResult(leg.VirtualToJoint(fk, 0.0, 0.1, &t)));
  EXPECT_GT(t[0], 0.0);
  EXPECT_NEAR(t[0], t[1], 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Presets, LegSigns,
                         ::testing::Values("config/dm_balance.yaml", "config/rm_infantry.yaml"));

}  // namespace
}  // namespace wheelleg::robot
