// The estimation chain end to end on a simulated robot: world truth (axle motion, body pitch, leg
// joints) -> REP-103 IMU samples, joint and wheel-encoder readings with fixed-seed noise ->
// EstimateAttitude -> EstimateLeg (both sides) -> BodySpeedFromWheels -> BodyVelocityFilter ->
// AxleFromHip, compared with the truth. It composes the sign conventions (phi = -pitch, the
// five-bar frame, the wheel stator) across modules: a wrong sign anywhere shows up as an error
// far above the noise (the last test flips the IMU's pitch sign to show the chain would notice).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <type_traits>

#include "estimation_test_util.hpp"
#include "wheelleg/estimation/attitude.hpp"
#include "wheelleg/estimation/body_velocity_filter.hpp"
#include "wheelleg/estimation/leg_estimate.hpp"

namespace wheelleg::estimation {
namespace {

using kinematics::FiveBar;
using kinematics::FiveBarPose;

constexpr double kR = 0.0603;  // DM-balanceV1 wheel radius
constexpr double kG = 9.81;

struct Truth {
  // Axle x, body pitch phi (model, > 0 nose up), joints (phi1, phi4) of both legs.
  static double X(double t) { return 0.3 * t + 0.5 * std::sin(0.8 * t); }
  static double Phi(double t) { return 0.05 * std::sin(1.5 * t); }
  static Eigen::Vector2d Q(double t) {
    return {2.0 + 0.1 * std::sin(2.0 * t), std::numbers::pi - 2.0 + 0.08 * std::sin(2.0 * t + 0.5)};
  }
};

FiveBarPose Pose(const FiveBar& leg, const Eigen::Vector2d& q) {
  FiveBarPose p;
  EXPECT_TRUE(kinematics::HasResult(leg.Forward(q, &p)));
  return p;
}

// Hip (M) in the world (x forward, z up) with the axle at (x, R), from the rotated five-bar frame.
Eigen::Vector2d Hip(const FiveBar& leg, double t) {
  const FiveBarPose p = Pose(leg, Truth::Q(t));
  const double phi = Truth::Phi(t);
  const Eigen::Vector2d fwd(std::cos(phi), std::sin(phi));
  const Eigen::Vector2d down(std::sin(phi), -std::cos(phi));
  const Eigen::Vector2d v = p.c_m - Eigen::Vector2d(0.5 * leg.params().geometry.l5_m, 0.0);
  return Eigen::Vector2d(Truth::X(t), kR) - (v.x() * fwd + v.y() * down);
}

// Central difference; returns a value (never an Eigen expression of temporaries).
template <typename F>
auto D(F f, double t, double h = 1e-5) -> std::decay_t<decltype(f(t))> {
  return (f(t + h) - f(t - h)) / (2 * h);
}

struct ChainErrors {
  double kf_hip_rms, odometry_hip_rms, kf_axle_rms, odometry_axle_rms, kf_axle_mean;
};

ChainErrors RunChain(double pitch_sign, unsigned seed) {
  const FiveBar leg(test::DmLegParams());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> accel_n(0, 0.3), gyro_n(0, 0.01), joint_rate_n(0, 0.2),
      wheel_n(0, 0.5);
  std::uniform_real_distribution<double> jitter(0.9e-3, 1.1e-3);
  BodyVelocityFilter kf{VelocityFilterConfig{}};
  const double v0 = D([&](double s) { return Hip(leg, s).x(); }, 0.0);
  kf.Reset(Hip(leg, 0.0).x(), v0);
  double se_kf = 0, se_odo = 0, se_kf_axle = 0, se_odo_axle = 0, sum_kf_axle = 0;
  int n = 0;
  double t = 0.0;
  while (t < 10.0) {
    const double dt = jitter(rng);
    t += dt;
    // IMU in REP-103: pitch = -phi; world hip acceleration as specific force in the body frame.
    const double phi = Truth::Phi(t), dphi = D(Truth::Phi, t);
    auto hip_x = [&](double s) { return Hip(leg, s).x(); };
    auto hip_z = [&](double s) { return Hip(leg, s).y(); };
    const double h = 1e-4;
    const Eigen::Vector3d a_w((hip_x(t + h) - 2 * hip_x(t) + hip_x(t - h)) / (h * h), 0.0,
                              (hip_z(t + h) - 2 * hip_z(t) + hip_z(t - h)) / (h * h));
    const double pitch = pitch_sign * -phi;
    const Eigen::Matrix3d r_wb =
        Eigen::AngleAxisd(-phi, Eigen::Vector3d::UnitY()).toRotationMatrix();  // true attitude
    const Eigen::Vector3d f_b = r_wb.transpose() * (a_w + Eigen::Vector3d(0, 0, kG));
    ImuSample imu;
    imu.pitch_rad = pitch;
    imu.gyro_y_radps = pitch_sign * -dphi + gyro_n(rng);
    imu.accel_x_mps2 = f_b.x() + accel_n(rng);
    imu.accel_z_mps2 = f_b.z() + accel_n(rng);
    BodyAttitude att;
    EXPECT_EQ(EstimateAttitude(imu, kG, &att), EstimationStatus::kOk);

    // Both legs at the same pose, each with its own encoder noise. The wheel reads its world
    // rolling angle x/R minus its stator's (the virtual leg's) world angle phi0 - phi.
    auto rel_angle = [&](double s) {
      return Truth::X(s) / kR - (Pose(leg, Truth::Q(s)).phi0_rad - Truth::Phi(s));
    };
    LegEstimate est[2];
    for (auto& e : est) {
      LegReading rd;
      rd.joint_angle_rad = Truth::Q(t);
      rd.joint_rate_radps = D(Truth::Q, t) + Eigen::Vector2d(joint_rate_n(rng), joint_rate_n(rng));
      rd.wheel_rate_radps = D(rel_angle, t) + wheel_n(rng);
      EXPECT_EQ(EstimateLeg(leg, WheelStatorLink::kVirtualLeg, kR, rd, att, &e),
                EstimationStatus::kOk);
    }
    double z = 0.0;
    EXPECT_TRUE(BodySpeedFromWheels(est[0], true, est[1], true, &z));
    const EstimationStatus st = kf.Step(dt, att.forward_accel_mps2, true, z);
    EXPECT_TRUE(HasEstimate(st));
    const auto& s = est[0].state;
    const AxleMotion axle = AxleFromHip(kf.position_m(), kf.speed_mps(), s.leg_length_m,
                                        s.leg_length_rate_mps, s.theta_rad, s.theta_rate_radps);
    if (t < 1.0) continue;
    const double v_hip = D(hip_x, t), v_axle = D(Truth::X, t);
    se_kf += std::pow(kf.speed_mps() - v_hip, 2);
    se_odo += std::pow(z - v_hip, 2);
    se_kf_axle += std::pow(axle.speed_mps - v_axle, 2);
    se_odo_axle += std::pow(0.5 * (est[0].axle_speed_mps + est[1].axle_speed_mps) - v_axle, 2);
    sum_kf_axle += axle.speed_mps - v_axle;
    ++n;
  }
  return {std::sqrt(se_kf / n), std::sqrt(se_odo / n), std::sqrt(se_kf_axle / n),
          std::sqrt(se_odo_axle / n), sum_kf_axle / n};
}

TEST(EstimationChain, FilteredBodySpeedBeatsOdometryOnASimulatedRobot) {
  const ChainErrors e = RunChain(1.0, 7);
  std::cout << "chain, speed RMS error: hip KF " << e.kf_hip_rms << " m/s, hip odometry "
            << e.odometry_hip_rms << " m/s; axle from KF " << e.kf_axle_rms
            << " m/s, axle odometry " << e.odometry_axle_rms << " m/s; axle mean error "
            << e.kf_axle_mean << " m/s\n";
  EXPECT_LT(e.kf_hip_rms, 0.5 * e.odometry_hip_rms);
  EXPECT_LT(std::abs(e.kf_axle_mean), 0.005);  // no bias from a sign or frame mismatch
  EXPECT_LT(e.kf_axle_rms, e.odometry_axle_rms);
}

TEST(EstimationChain, AWrongImuPitchSignIsVisible) {
  // The same run with the IMU's pitch sign flipped (as if a second place negated it again):
  // gravity leaks into the forward acceleration and the filter fights the wheels.
  const ChainErrors good = RunChain(1.0, 7), bad = RunChain(-1.0, 7);
  std::cout << "hip KF speed RMS error: right pitch sign " << good.kf_hip_rms << " m/s, flipped "
            << bad.kf_hip_rms << " m/s\n";
  EXPECT_GT(bad.kf_hip_rms, 2.0 * good.kf_hip_rms);
}

}  // namespace
}  // namespace wheelleg::estimation
