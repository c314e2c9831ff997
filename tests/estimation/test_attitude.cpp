// REP-103 IMU -> model attitude: the one owner of phi = -pitch, checked against rotations built
// independently with Eigen::AngleAxis and body rates from finite differences of R(t).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "alloc_counter.hpp"
#include "finite_difference.hpp"
#include "wheelleg/estimation/attitude.hpp"

namespace wheelleg::estimation {
namespace {

constexpr double kG = 9.81;

Eigen::Matrix3d Rotation(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

ImuSample SampleFor(double roll, double pitch, double yaw, const Eigen::Vector3d& a_world) {
  const Eigen::Matrix3d r = Rotation(roll, pitch, yaw);
  const Eigen::Vector3d f_body = r.transpose() * (a_world + Eigen::Vector3d(0.0, 0.0, kG));
  ImuSample s;
  s.roll_rad = roll;
  s.pitch_rad = pitch;
  s.yaw_rad = yaw;
  s.accel_x_mps2 = f_body.x();
  s.accel_y_mps2 = f_body.y();
  s.accel_z_mps2 = f_body.z();
  return s;
}

TEST(Attitude, NoseUpIsNegativeRep103PitchAndPositivePhi) {
  // A right-hand turn about +y (REP-103 y points left) by +0.2 moves the nose (+x) DOWN:
  const Eigen::Vector3d nose = Rotation(0.0, 0.2, 0.0) * Eigen::Vector3d::UnitX();
  EXPECT_LT(nose.z(), 0.0);
  // so a nose-up robot reports pitch -0.2, and the model's phi must be +0.2.
  const ImuSample s = SampleFor(0.0, -0.2, 0.0, Eigen::Vector3d::Zero());
  EXPECT_GT(s.accel_x_mps2, 0.0);  // gravity reaction tips towards the raised nose
  BodyAttitude a;
  ASSERT_EQ(EstimateAttitude(s, kG, &a), EstimationStatus::kOk);
  EXPECT_DOUBLE_EQ(a.phi_rad, 0.2);
  EXPECT_NEAR(a.forward_accel_mps2, 0.0, 1e-12);
  EXPECT_NEAR(a.vertical_accel_mps2, 0.0, 1e-12);
}

TEST(Attitude, WorldAccelerationAlongTheHeadingWithRollPitchYaw) {
  testing::SampleGenerator gen(11);
  for (int i = 0; i < 200; ++i) {
    const double roll = gen.Uniform(-0.6, 0.6), pitch = gen.Uniform(-0.8, 0.8);
    const double yaw = gen.Uniform(-3.0, 3.0);
    const double fwd = gen.Uniform(-5.0, 5.0), up = gen.Uniform(-5.0, 5.0);
    const Eigen::Vector3d a_w(fwd * std::cos(yaw), fwd * std::sin(yaw), up);
    BodyAttitude a;
    ASSERT_EQ(EstimateAttitude(SampleFor(roll, pitch, yaw, a_w), kG, &a), EstimationStatus::kOk);
    EXPECT_NEAR(a.forward_accel_mps2, fwd, 1e-9);
    EXPECT_NEAR(a.vertical_accel_mps2, up, 1e-9);
    EXPECT_DOUBLE_EQ(a.phi_rad, -pitch);
  }
}

TEST(Attitude, EulerRatesFromBodyRatesMatchFiniteDifferences) {
  // Angles r(t) = r0 + r1 t, ...; body rates from Omega = R^T dR/dt (central differences).
  testing::SampleGenerator gen(12);
  for (int i = 0; i < 100; ++i) {
    const double r0 = gen.Uniform(-0.5, 0.5), p0 = gen.Uniform(-0.7, 0.7);
    const double y0 = gen.Uniform(-2, 2);
    const double r1 = gen.Uniform(-2, 2), p1 = gen.Uniform(-2, 2), y1 = gen.Uniform(-2, 2);
    const double h = 1e-6;
    const Eigen::Matrix3d dr = (Rotation(r0 + r1 * h, p0 + p1 * h, y0 + y1 * h) -
                                Rotation(r0 - r1 * h, p0 - p1 * h, y0 - y1 * h)) /
                               (2 * h);
    const Eigen::Matrix3d omega = Rotation(r0, p0, y0).transpose() * dr;
    ImuSample s = SampleFor(r0, p0, y0, Eigen::Vector3d::Zero());
    s.gyro_x_radps = omega(2, 1);
    s.gyro_y_radps = omega(0, 2);
    s.gyro_z_radps = omega(1, 0);
    BodyAttitude a;
    ASSERT_EQ(EstimateAttitude(s, kG, &a), EstimationStatus::kOk);
    EXPECT_NEAR(a.roll_rate_radps, r1, 1e-6);
    EXPECT_NEAR(a.phi_rate_radps, -p1, 1e-6);
    EXPECT_NEAR(a.yaw_rate_radps, y1, 1e-6);
  }
}

TEST(Attitude, BadInputIsRejectedAndOutputUntouched) {
  BodyAttitude a;
  a.phi_rad = 123.0;
  ImuSample s;
  s.accel_z_mps2 = kG;
  s.gyro_y_radps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(EstimateAttitude(s, kG, &a), EstimationStatus::kInvalidInput);
  s.gyro_y_radps = 0.0;
  s.pitch_rad = 1.55;  // Euler rates singular near +-pi/2
  EXPECT_EQ(EstimateAttitude(s, kG, &a), EstimationStatus::kInvalidInput);
  EXPECT_EQ(a.phi_rad, 123.0);
  s.pitch_rad = 0.0;
  EXPECT_EQ(EstimateAttitude(s, kG, nullptr), EstimationStatus::kInvalidInput);
  EXPECT_EQ(ToString(EstimationStatus::kInvalidInput), "invalid_input");
}

TEST(Attitude, AllocatesNothing) {
  const ImuSample s = SampleFor(0.1, -0.2, 0.3, Eigen::Vector3d(1, 0, 0));
  BodyAttitude a;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) (void)EstimateAttitude(s, kG, &a);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::estimation
