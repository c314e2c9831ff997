// Leg state and wheel odometry (E3.1-E3.3) against finite differences of the world geometry:
// the wheel's rolling angle x/R, the stator link's world angle from forward kinematics, and the
// hip's world position built from the five-bar frame rotated by the body pitch.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "alloc_counter.hpp"
#include "estimation_test_util.hpp"
#include "wheelleg/estimation/body_velocity_filter.hpp"
#include "wheelleg/estimation/leg_estimate.hpp"

namespace wheelleg::estimation {
namespace {

using kinematics::FiveBar;
using kinematics::FiveBarPose;
using kinematics::FiveBarStatus;

constexpr double kR = 0.0603;  // DM-balanceV1 wheel radius (config/dm_balance.yaml)

// A smooth test motion of the joints, the body pitch and the axle.
struct Motion {
  Eigen::Vector2d q(double t) const {
    return {2.0 + 0.3 * std::sin(3.0 * t), std::numbers::pi - 2.0 + 0.25 * std::sin(2.0 * t + 1)};
  }
  Eigen::Vector2d dq(double t) const {
    return {0.9 * std::cos(3.0 * t), 0.5 * std::cos(2.0 * t + 1)};
  }
  double phi(double t) const { return 0.2 * std::sin(1.7 * t); }
  double dphi(double t) const { return 0.34 * std::cos(1.7 * t); }
  double x(double t) const { return 0.5 * t + 0.1 * std::sin(4.0 * t); }
};

FiveBarPose PoseAt(const FiveBar& leg, const Eigen::Vector2d& q) {
  FiveBarPose p;
  EXPECT_TRUE(kinematics::HasResult(leg.Forward(q, &p)));
  return p;
}

double StatorAngle(const FiveBarPose& p, WheelStatorLink link) {
  switch (link) {
    case WheelStatorLink::kVirtualLeg:
      return p.phi0_rad;
    case WheelStatorLink::kLink2:
      return p.phi2_rad;
    case WheelStatorLink::kLink3:
      return p.phi3_rad;
  }
  return 0.0;
}

// Hip (midpoint M) world x of a robot whose axle is at x, from the rotated five-bar frame.
double HipX(const FiveBarPose& p, double l5, double pitch, double axle_x) {
  const Eigen::Vector2d fwd(std::cos(pitch), std::sin(pitch));
  const Eigen::Vector2d down(std::sin(pitch), -std::cos(pitch));
  const Eigen::Vector2d v = p.c_m - Eigen::Vector2d(0.5 * l5, 0.0);
  const Eigen::Vector2d wheel_from_hip = v.x() * fwd + v.y() * down;
  return axle_x - wheel_from_hip.x();
}

TEST(LegEstimate, ShankRatesMatchFiniteDifferencesOfForwardKinematics) {
  const auto params = test::DmLegParams();
  const FiveBar leg(params);
  const Motion m;
  for (int k = 0; k <= 60; ++k) {  // t = 0, 0.05, ..., 3 s
    const double t = 0.05 * k;
    const double h = 1e-6;
    const FiveBarPose p = PoseAt(leg, m.q(t));
    const FiveBarPose pp = PoseAt(leg, m.q(t + h)), pm = PoseAt(leg, m.q(t - h));
    const Eigen::Vector2d r = ShankRates(params.geometry, p, m.dq(t), params.singular_sin_min);
    EXPECT_NEAR(r[0], std::remainder(pp.phi2_rad - pm.phi2_rad, 2 * std::numbers::pi) / (2 * h),
                1e-5);
    EXPECT_NEAR(r[1], std::remainder(pp.phi3_rad - pm.phi3_rad, 2 * std::numbers::pi) / (2 * h),
                1e-5);
  }
}

TEST(LegEstimate, WheelOdometryAndHipSpeedMatchTheWorldGeometry) {
  const auto params = test::DmLegParams();
  const FiveBar leg(params);
  const Motion m;
  for (WheelStatorLink link :
       {WheelStatorLink::kVirtualLeg, WheelStatorLink::kLink2, WheelStatorLink::kLink3}) {
    for (int k = 0; k < 30; ++k) {  // t = 0, 0.1, ..., 2.9 s
      const double t = 0.1 * k;
      const double h = 1e-6;
      // The wheel turns x/R in the world (clockwise); the motor reads it relative to its stator.
      auto relative_angle = [&](double tt) {
        return m.x(tt) / kR - (StatorAngle(PoseAt(leg, m.q(tt)), link) - m.phi(tt));
      };
      LegReading r;
      r.joint_angle_rad = m.q(t);
      r.joint_rate_radps = m.dq(t);
      r.wheel_rate_radps = (relative_angle(t + h) - relative_angle(t - h)) / (2 * h);
      BodyAttitude a;
      a.phi_rad = m.phi(t);
      a.phi_rate_radps = m.dphi(t);
      LegEstimate e;
      ASSERT_EQ(EstimateLeg(leg, link, kR, r, a, &e), EstimationStatus::kOk);
      const double axle_speed = (m.x(t + h) - m.x(t - h)) / (2 * h);
      const double l5 = params.geometry.l5_m;
      const double hip_speed = (HipX(PoseAt(leg, m.q(t + h)), l5, m.phi(t + h), m.x(t + h)) -
                                HipX(PoseAt(leg, m.q(t - h)), l5, m.phi(t - h), m.x(t - h))) /
                               (2 * h);
      EXPECT_NEAR(e.axle_speed_mps, axle_speed, 1e-6) << "t = " << t;
      EXPECT_NEAR(e.hip_speed_mps, hip_speed, 1e-6) << "t = " << t;
      EXPECT_NEAR(e.state.theta_rad, kinematics::ThetaFromPhi0(e.pose.phi0_rad, a.phi_rad), 0.0);
      // AxleFromHip inverts E3.2 (speed) and x_hip = x + L0 sin(theta) (position).
      const double hip_x = HipX(e.pose, l5, m.phi(t), m.x(t));
      const AxleMotion axle =
          AxleFromHip(hip_x, e.hip_speed_mps, e.state.leg_length_m, e.state.leg_length_rate_mps,
                      e.state.theta_rad, e.state.theta_rate_radps);
      EXPECT_NEAR(axle.speed_mps, axle_speed, 1e-6) << "t = " << t;
      EXPECT_NEAR(axle.position_m, m.x(t), 1e-12) << "t = " << t;
    }
  }
}

TEST(LegEstimate, BodySpeedIsTheMeanOfTheGroundedLegs) {
  LegEstimate l, r;
  l.hip_speed_mps = 1.0;
  r.hip_speed_mps = 2.0;
  double v = -7.0;
  EXPECT_TRUE(BodySpeedFromWheels(l, true, r, true, &v));
  EXPECT_DOUBLE_EQ(v, 1.5);
  EXPECT_TRUE(BodySpeedFromWheels(l, true, r, false, &v));
  EXPECT_DOUBLE_EQ(v, 1.0);
  EXPECT_TRUE(BodySpeedFromWheels(l, false, r, true, &v));
  EXPECT_DOUBLE_EQ(v, 2.0);
  v = -7.0;
  EXPECT_FALSE(BodySpeedFromWheels(l, false, r, false, &v));
  EXPECT_EQ(v, -7.0);
}

TEST(LegEstimate, BadInputIsRejectedAndOutputUntouched) {
  const FiveBar leg(test::DmLegParams());
  LegReading r;
  r.joint_angle_rad = {2.0, std::numbers::pi - 2.0};
  BodyAttitude a;
  LegEstimate e;
  e.hip_speed_mps = 42.0;
  r.wheel_rate_radps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(EstimateLeg(leg, WheelStatorLink::kVirtualLeg, kR, r, a, &e),
            EstimationStatus::kInvalidInput);
  r.wheel_rate_radps = 0.0;
  EXPECT_EQ(EstimateLeg(leg, WheelStatorLink::kVirtualLeg, 0.0, r, a, &e),
            EstimationStatus::kInvalidInput);
  r.joint_angle_rad[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(EstimateLeg(leg, WheelStatorLink::kVirtualLeg, kR, r, a, &e),
            EstimationStatus::kInvalidInput);
  EXPECT_EQ(e.hip_speed_mps, 42.0);
}

TEST(LegEstimate, AllocatesNothing) {
  const FiveBar leg(test::DmLegParams());
  LegReading r;
  r.joint_angle_rad = {2.0, std::numbers::pi - 2.0};
  r.joint_rate_radps = {0.3, -0.2};
  BodyAttitude a;
  LegEstimate e;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    (void)EstimateLeg(leg, WheelStatorLink::kLink2, kR, r, a, &e);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::estimation
