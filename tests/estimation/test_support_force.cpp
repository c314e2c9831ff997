// Support force (E6.1-E6.3) and the off-ground detector.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "estimation_test_util.hpp"
#include "finite_difference.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/estimation/support_force.hpp"

namespace wheelleg::estimation {
namespace {

using kinematics::FiveBar;
using kinematics::FiveBarStatus;

constexpr double kG = 9.81;
constexpr double kWheelMass = 0.6;  // DM-balanceV1 wheel (wheel-leg-practice.md section 4)

// Independent statics of the massless leg rod (axle -> hip unit u = (sin th, cos th)): the wheel's
// force f on the rod has the component F along u (the rod transmits F) and, with the hip torque Tp
// and the wheel motor's reaction -T_w on the rod (both clockwise, the theta sense), zero moment
// about the hip: L0 (u x f) + Tp - T_w = 0. Solved as a 2 x 2 linear system; returns f_z, the
// vertical force the rod and wheel push each other with.
double RodPushFromStatics(double theta, double l0, double f, double tp, double tw) {
  const Eigen::Vector2d u(std::sin(theta), std::cos(theta));  // (x, z)
  Eigen::Matrix2d a;
  a << u.x(), u.y(),  // f . u = F
      -u.y(), u.x();  // u x f = u_x f_z - u_z f_x
  const Eigen::Vector2d rhs(f, (tw - tp) / l0);
  return a.fullPivLu().solve(rhs).y();
}

struct Leg {
  FiveBar five_bar{test::DmLegParams()};
  LegEstimate estimate;
  LegReading reading;
  explicit Leg(const Eigen::Vector2d& q) {
    reading.joint_angle_rad = q;
    BodyAttitude a;
    EXPECT_EQ(EstimateLeg(five_bar, WheelStatorLink::kVirtualLeg, 0.0603, reading, a, &estimate),
              EstimationStatus::kOk);
  }
};

SupportForceConfig Config() {
  SupportForceConfig c;
  c.wheel_mass_kg = kWheelMass;
  return c;
}

TEST(SupportForce, StaticForceMatchesTheRodStatics) {
  testing::SampleGenerator gen(21);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d q(gen.Uniform(1.7, 2.5), std::numbers::pi - gen.Uniform(1.7, 2.5));
    Leg leg(q);
    const double f = gen.Uniform(-20, 40), tp = gen.Uniform(-0.5, 0.5), tw = gen.Uniform(-1, 1);
    Eigen::Vector2d t;
    ASSERT_TRUE(kinematics::HasResult(leg.five_bar.VirtualToJoint(leg.estimate.pose, f, tp, &t)));
    if (std::abs(t[0]) >= leg.five_bar.params().joint_torque_max_nm ||
        std::abs(t[1]) >= leg.five_bar.params().joint_torque_max_nm) {
      continue;  // torque-limited: not the wrench we asked for
    }
    leg.reading.joint_torque_nm = t;
    leg.reading.wheel_torque_nm = tw;
    SupportForceEstimator est(Config());
    SupportForce out;
    ASSERT_EQ(est.Step(1e-3, leg.five_bar, leg.estimate, leg.reading, 0.0, &out),
              EstimationStatus::kOk);
    const auto& s = leg.estimate.state;
    EXPECT_NEAR(out.leg_force_n, f, 1e-9);
    EXPECT_NEAR(out.leg_torque_nm, tp, 1e-9);
    EXPECT_NEAR(out.leg_push_n, RodPushFromStatics(s.theta_rad, s.leg_length_m, f, tp, tw), 1e-9);
    EXPECT_NEAR(out.normal_force_n, out.leg_push_n + kWheelMass * kG, 1e-9);  // at rest
  }
}

TEST(SupportForce, WheelAccelerationMatchesFiniteDifferencesOfItsHeight) {
  // z_w = z_hip - L0 cos(theta) along a smooth motion; ddz_w from central differences.
  auto z_hip = [](double t) { return 0.02 * std::sin(5 * t); };
  auto l0 = [](double t) { return 0.15 + 0.02 * std::sin(4 * t); };
  auto th = [](double t) { return 0.2 * std::sin(3 * t); };
  auto z_w = [&](double t) { return z_hip(t) - l0(t) * std::cos(th(t)); };
  auto d = [](auto fn, double t) { return (fn(t + 1e-5) - fn(t - 1e-5)) / 2e-5; };
  auto dd = [](auto fn, double t) { return (fn(t + 1e-4) - 2 * fn(t) + fn(t - 1e-4)) / 1e-8; };
  Leg leg({2.0, std::numbers::pi - 2.0});
  SupportForceConfig c = Config();
  c.derivative_cutoff_hz = 300.0;
  SupportForceEstimator est(c);
  SupportForce out;
  double max_err = 0.0;
  for (int i = 0; i <= 3000; ++i) {
    const double t = 1e-3 * i;
    leg.estimate.state.leg_length_m = l0(t);
    leg.estimate.state.leg_length_rate_mps = d(l0, t);
    leg.estimate.state.theta_rad = th(t);
    leg.estimate.state.theta_rate_radps = d(th, t);
    ASSERT_EQ(est.Step(1e-3, leg.five_bar, leg.estimate, leg.reading, dd(z_hip, t), &out),
              EstimationStatus::kOk);
    if (t > 0.1) max_err = std::max(max_err, std::abs(out.wheel_vertical_accel_mps2 - dd(z_w, t)));
  }
  // Lag of the 300 Hz filter plus the half-step of the backward difference: a few percent of the
  // ~0.6 m/s^2 amplitude.
  EXPECT_LT(max_err, 0.03);
}

TEST(SupportForce, SingularPoseAndBadInput) {
  Leg leg({2.0, std::numbers::pi - 2.0});
  SupportForceEstimator est(Config());
  SupportForce out;
  out.normal_force_n = 77.0;
  leg.estimate.pose.near_singular = true;  // J^-T not safe: JointToVirtual refuses
  EXPECT_EQ(est.Step(1e-3, leg.five_bar, leg.estimate, leg.reading, 0.0, &out),
            EstimationStatus::kSingular);
  leg.estimate.pose.near_singular = false;
  leg.reading.joint_torque_nm[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(est.Step(1e-3, leg.five_bar, leg.estimate, leg.reading, 0.0, &out),
            EstimationStatus::kInvalidInput);
  leg.reading.joint_torque_nm[1] = 0.0;
  EXPECT_EQ(est.Step(0.0, leg.five_bar, leg.estimate, leg.reading, 0.0, &out),
            EstimationStatus::kInvalidDt);
  EXPECT_EQ(out.normal_force_n, 77.0);
  SupportForceConfig c = Config();
  c.wheel_mass_kg = 0.0;
  try {
    SupportForceEstimator bad(c);
    FAIL() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("support_force.wheel_mass_kg = 0"), std::string::npos);
  }
}

// Feeds a force profile at 1 kHz, returns the state after each sample.
std::vector<bool> Feed(ContactDetector* d, const std::vector<std::pair<double, double>>& segments) {
  std::vector<bool> on;
  for (const auto& [duration_s, force_n] : segments) {
    const int n = static_cast<int>(std::lround(duration_s / 1e-3));
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(d->Step(1e-3, force_n), EstimationStatus::kOk);
      on.push_back(d->on_ground());
    }
  }
  return on;
}

TEST(ContactDetector, LiftOffAndTouchDownWithHysteresisAndHoldTimes) {
  ContactConfig c;  // lift-off < 5 N for 30 ms, touch-down > 10 N for 10 ms
  ContactDetector d(c);
  const std::vector<bool> on = Feed(&d, {
                                            {0.2, 30.0},    // standing     [0, 200)
                                            {0.02, 2.0},    // 20 ms dip: shorter than the hold
                                            {0.1, 30.0},    //              [220, 320)
                                            {0.2, 1.0},     // lift-off     [320, 520)
                                            {0.1, 8.0},     // between thresholds: stays off
                                            {0.005, 20.0},  // 5 ms bounce: shorter than 10 ms
                                            {0.05, 8.0},
                                            {0.2, 25.0},  // touch-down   [675, 875)
                                        });
  for (int i = 0; i < 349; ++i) ASSERT_TRUE(on[i]) << i;     // dip ignored; 30 ms hold
  for (int i = 349; i < 684; ++i) ASSERT_FALSE(on[i]) << i;  // off at the 30th sample
  for (int i = 684; i < 875; ++i) ASSERT_TRUE(on[i]) << i;   // on at the 10th sample
  EXPECT_EQ(d.transitions(), 2u);
}

TEST(ContactDetector, BadInputHoldsTheStateAndRestartsTheHold) {
  ContactDetector d(ContactConfig{});
  for (int i = 0; i < 20; ++i) ASSERT_EQ(d.Step(1e-3, 0.0), EstimationStatus::kOk);
  EXPECT_EQ(d.Step(1e-3, std::numeric_limits<double>::quiet_NaN()),
            EstimationStatus::kInvalidInput);
  EXPECT_EQ(d.Step(-1e-3, 0.0), EstimationStatus::kInvalidDt);
  for (int i = 0; i < 29; ++i) ASSERT_EQ(d.Step(1e-3, 0.0), EstimationStatus::kOk);
  EXPECT_TRUE(d.on_ground());  // 29 ms since the restart
  ASSERT_EQ(d.Step(1e-3, 0.0), EstimationStatus::kOk);
  EXPECT_FALSE(d.on_ground());
}

TEST(ContactDetector, ThresholdsMustHaveHysteresis) {
  ContactConfig c;
  c.touch_down_above_n = c.lift_off_below_n;
  try {
    ContactDetector d(c);
    FAIL() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("contact.touch_down_above_n = 5: must be in (5"),
              std::string::npos)
        << e.what();
  }
}

TEST(SupportForce, StepAndDetectorAllocateNothing) {
  Leg leg({2.0, std::numbers::pi - 2.0});
  leg.reading.joint_torque_nm = {0.3, -0.3};
  SupportForceEstimator est(Config());
  ContactDetector d(ContactConfig{});
  SupportForce out;
  testing::AllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    (void)est.Step(1e-3, leg.five_bar, leg.estimate, leg.reading, 0.0, &out);
    (void)d.Step(1e-3, out.normal_force_n);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::estimation
