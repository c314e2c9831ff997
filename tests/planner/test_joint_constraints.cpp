// The hip-motor limits as NLP constraints (planner/joint_constraints.hpp): values against two
// independent paths (kinematics::FiveBar's VMC and leg state, and a hand calculation of the
// symmetric vertical leg), exact Jacobian and Hessian against central finite differences at
// several poses of both presets (near the leg-length limits too), the sparsity it declares,
// unreachable poses, bad limits, and zero allocation.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "finite_difference.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/leg_state.hpp"
#include "wheelleg/planner/joint_constraints.hpp"
#include "wheelleg/planner/joint_loads.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::planner {
namespace {

using I = PlanarIndex;
using std::numbers::pi;
constexpr int kRows = JointConstraints::kRows;
using Z = Eigen::Matrix<double, kNzp, 1>;

struct Preset {
  robot::RobotConfig robot;
  kinematics::FiveBar leg;
  JointConstraints constraints;
  explicit Preset(const char* path)
      : robot(robot::LoadRobotConfig(path)),
        leg(robot.five_bar.params),
        constraints(leg, JointMotorLimitsOf(robot.five_bar.params)) {}
};

// A node: leg length, leg angle, pitch, their rates and the lumped inputs.
Z Node(double leg_length_m, double theta, double phi, double dl, double dtheta, double dphi,
       double tp, double f) {
  Z z = Z::Zero();
  z(I::kX) = 0.3;
  z(I::kZ) = 0.07;
  z(I::kTheta) = theta;
  z(I::kLegLength) = leg_length_m;
  z(I::kPhi) = phi;
  z(I::kXDot) = 0.4;
  z(I::kZDot) = -0.2;
  z(I::kThetaDot) = dtheta;
  z(I::kLegLengthDot) = dl;
  z(I::kPhiDot) = dphi;
  z(kNs + I::kWheelTorque) = 0.7;
  z(kNs + I::kHipTorque) = tp;
  z(kNs + I::kLegForce) = f;
  return z;
}

// Test poses of a preset: random nodes over its leg-length range, +-0.5 rad of leg angle and
// +-0.3 rad of pitch, the first two 1 mm inside either end of the range (leg angle 0), keeping
// the n first the five-bar reaches (FiveBar::Inverse). Evaluate must agree on reachability.
std::vector<Z> Poses(const Preset& p, int n) {
  testing::SampleGenerator gen(11);
  const double lmin = p.robot.dynamics.leg_length_min_m;
  const double lmax = p.robot.dynamics.leg_length_max_m;
  const double weight = p.robot.dynamics.body_mass_kg * 9.8;
  std::vector<Z> out;
  int unreachable = 0;
  for (int i = 0; static_cast<int>(out.size()) < n && i < 50 * n; ++i) {
    const double l0 = i == 0 ? lmin + 1e-3 : i == 1 ? lmax - 1e-3 : gen.Uniform(lmin, lmax);
    const double theta = i < 2 ? 0.0 : gen.Uniform(-0.5, 0.5);
    const double phi = i < 2 ? 0.0 : gen.Uniform(-0.3, 0.3);
    const Z z =
        Node(l0, theta, phi, gen.Uniform(-2.0, 2.0), gen.Uniform(-5.0, 5.0), gen.Uniform(-3.0, 3.0),
             gen.Uniform(-5.0, 5.0), gen.Uniform(0.2, 3.0) * weight);
    kinematics::JointVector q;
    const bool reachable =
        kinematics::HasResult(p.leg.Inverse(l0, kinematics::Phi0FromTheta(theta, phi), &q));
    std::array<double, kRows> g{};
    EXPECT_EQ(p.constraints.Evaluate(z.data(), g.data(), nullptr), reachable) << z.transpose();
    if (reachable) {
      out.push_back(z);
    } else {
      ++unreachable;
    }
  }
  EXPECT_EQ(static_cast<int>(out.size()), n);
  return out;
}

// Away from a thigh in line with its shank (|sin(phi1 - phi2)|, |sin(phi3 - phi4)| > 0.2) and from
// the knee singularity: J well conditioned. Near a stretched thigh J^-1, so the joint speed and
// its derivatives, grow without bound and central differences lose their accuracy.
bool Regular(const Preset& p, const Z& z) {
  kinematics::JointVector q;
  kinematics::FiveBarPose pose;
  if (!kinematics::HasResult(p.leg.Inverse(
          z(I::kLegLength), kinematics::Phi0FromTheta(z(I::kTheta), z(I::kPhi)), &q)) ||
      !kinematics::HasResult(p.leg.Forward(q, &pose))) {
    return false;
  }
  return pose.knee_sin > 0.2 && std::abs(std::sin(pose.phi1_rad - pose.phi2_rad)) > 0.2 &&
         std::abs(std::sin(pose.phi3_rad - pose.phi4_rad)) > 0.2;
}

Eigen::VectorXd Rows(const JointConstraints& c, const Eigen::VectorXd& z) {
  Eigen::VectorXd g(kRows);
  EXPECT_TRUE(c.Evaluate(z.data(), g.data(), nullptr));
  return g;
}

TEST(JointConstraints, RowsEqualFiveBarVmcAndLegStateAtTheSamePose) {
  for (const char* path : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const Preset p(path);
    const double k = p.robot.five_bar.params.joint_torque_max_nm /
                     p.robot.five_bar.params.joint_no_load_speed_radps;
    double worst_tau = 0.0;
    double worst_rate = 0.0;
    for (const Z& z : Poses(p, 40)) {
      // Independent path: FiveBar IK + FK, its VMC T = J^T (F/2, Tp/2), and its leg state.
      const double phi0 = kinematics::Phi0FromTheta(z(I::kTheta), z(I::kPhi));
      kinematics::JointVector q;
      kinematics::FiveBarPose pose;
      ASSERT_TRUE(kinematics::HasResult(p.leg.Inverse(z(I::kLegLength), phi0, &q)));
      ASSERT_TRUE(kinematics::HasResult(p.leg.Forward(q, &pose)));
      // VirtualToJoint scales at joint_torque_max_nm: use a leg without that clamp.
      kinematics::FiveBarParams wide = p.leg.params();
      wide.joint_torque_max_nm = 500.0;
      Eigen::Vector2d tau_vmc;
      const auto st = kinematics::FiveBar(wide).VirtualToJoint(
          pose, 0.5 * z(kNs + I::kLegForce), 0.5 * z(kNs + I::kHipTorque), &tau_vmc);
      ASSERT_NE(st, kinematics::FiveBarStatus::kTorqueLimited);
      std::array<double, kRows> g{};
      ASSERT_TRUE(p.constraints.Evaluate(z.data(), g.data(), nullptr));
      worst_tau = std::max({worst_tau, std::abs(g[0] - tau_vmc[0]), std::abs(g[1] - tau_vmc[1])});
      // The speeds: the joint rates w the rows imply must give back (dL0, dtheta) through the
      // five-bar's leg state (J w), at the pitch rate of the node.
      const Eigen::Vector2d w((g[2] - g[0]) / k, (g[3] - g[1]) / k);
      const kinematics::LegState leg_state =
          kinematics::LegStateFromPose(pose, w, z(I::kPhi), z(I::kPhiDot));
      worst_rate =
          std::max({worst_rate, std::abs(leg_state.leg_length_rate_mps - z(I::kLegLengthDot)),
                    std::abs(leg_state.theta_rate_radps - z(I::kThetaDot))});
      // JointTorqueAndSpeed reports the same numbers the rows are made of.
      double tau[2];
      double speed[2];
      ASSERT_TRUE(p.constraints.JointTorqueAndSpeed(z.data(), tau, speed));
      EXPECT_EQ(tau[0], g[0]);
      EXPECT_EQ(tau[1], g[1]);
      EXPECT_NEAR(g[2], tau[0] + k * speed[0], 1e-12);
      EXPECT_NEAR(g[3], tau[1] + k * speed[1], 1e-12);
    }
    std::printf("%s: rows vs FiveBar VMC %.2e N*m, implied rates vs leg state %.2e\n", path,
                worst_tau, worst_rate);
    EXPECT_LT(worst_tau, 1e-10) << path;
    EXPECT_LT(worst_rate, 1e-10) << path;
  }
}

// Hand calculation (docs/models/joint_constraints.md): the symmetric leg (l1 = l4, l2 = l3) held
// vertical on an upright body (theta = phi = 0) at the pose phi1 = a, phi4 = pi - a has
// L0(a) = l1 sin a + sqrt(l2^2 - (l5/2 - l1 cos a)^2). Moving both motors symmetrically
// (dphi4 = -dphi1) keeps it vertical, so dL0/dphi1 - dL0/dphi4 = L0'(a) and by the mirror
// symmetry dL0/dphi4 = -dL0/dphi1: J00 = L0'(a) / 2, and dphi0/dphi1 = dphi0/dphi4 (J10 = J11).
// With Tp = 0: tau1 = J00 F/2 = L0'(a) F / 4 = -tau4. With dphi0 = 0 and dL0 = v: w1 = -w4 and
// v = J00 w1 - J00 w4 = L0'(a) w1, so w1 = v / L0'(a).
TEST(JointConstraints, SymmetricVerticalLegMatchesTheHandCalculation) {
  const Preset p("config/rm_infantry.yaml");
  const auto& g = p.robot.five_bar.params.geometry;
  ASSERT_EQ(g.l1_m, g.l4_m);
  ASSERT_EQ(g.l2_m, g.l3_m);
  for (double a : {1.7, 2.0, 2.3}) {
    const double dx = 0.5 * g.l5_m - g.l1_m * std::cos(a);
    const double root = std::sqrt(g.l2_m * g.l2_m - dx * dx);
    const double l0 = g.l1_m * std::sin(a) + root;
    const double dl0 = g.l1_m * std::cos(a) - dx * g.l1_m * std::sin(a) / root;
    const double force = 150.0;
    const double v = 0.8;
    const Z z = Node(l0, 0.0, 0.0, v, 0.0, 0.0, 0.0, force);
    std::array<double, kRows> rows{};
    ASSERT_TRUE(p.constraints.Evaluate(z.data(), rows.data(), nullptr));
    const double tau1 = dl0 * force / 4.0;
    const double w1 = v / dl0;
    const double k = 20.0 / 40.0;  // rm_infantry: 20 N*m, 40 rad/s
    EXPECT_NEAR(rows[0], tau1, 1e-9) << a;
    EXPECT_NEAR(rows[1], -tau1, 1e-9) << a;
    EXPECT_NEAR(rows[2], tau1 + k * w1, 1e-9) << a;
    EXPECT_NEAR(rows[3], -tau1 - k * w1, 1e-9) << a;
  }
}

// Rows 4-5 (the joint angles), hand calculation: the symmetric vertical leg of the test above
// at phi1 = a has phi4 = pi - a (mirror symmetry about x = l5/2), so the rows must be exactly
// (a, pi - a) at L0(a), theta = phi = 0.
TEST(JointConstraints, AngleRowsOfTheSymmetricVerticalLegAreTheHandAngles) {
  for (const char* path : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const Preset p(path);
    const auto& g = p.robot.five_bar.params.geometry;
    for (double a : {1.6, 2.0, 2.4, 2.9, 3.3}) {
      const double dx = 0.5 * g.l5_m - g.l1_m * std::cos(a);
      const double l0 = g.l1_m * std::sin(a) + std::sqrt(g.l2_m * g.l2_m - dx * dx);
      const Z z = Node(l0, 0.0, 0.0, 0.1, 0.0, 0.0, 1.0, 20.0);
      std::array<double, kRows> rows{};
      ASSERT_TRUE(p.constraints.Evaluate(z.data(), rows.data(), nullptr));
      EXPECT_NEAR(rows[JointConstraints::kAngleRow1], a, 1e-12) << path << " a = " << a;
      EXPECT_NEAR(rows[JointConstraints::kAngleRow4], pi - a, 1e-12) << path << " a = " << a;
    }
  }
}

// Rows 4-5 against an independent inverse kinematics written out here: the wheel axle
// C = M + L0 (cos phi0, sin phi0), M = (l5/2, 0); the knee B is an intersection of the circles
// |B - A| = l1 and |C - B| = l2 (the chord construction: foot point at distance
// (l1^2 - l2^2 + d^2) / (2 d) along A->C, offset h = sqrt(l1^2 - a^2) across it), D likewise with
// E = (l5, 0), l4, l3. Knees out (docs/kinematics.md figure): B is on the side of A->C where
// (C - A) x (B - A) > 0 and D where (C - E) x (D - E) < 0 (the knees bent away from each other).
// The angle is atan2 of the knee, moved by whole turns into the joint window.
TEST(JointConstraints, AngleRowsEqualAHandWrittenCircleIntersection) {
  for (const char* path : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const Preset p(path);
    const auto& g = p.robot.five_bar.params.geometry;
    const auto& lim = p.robot.five_bar.params.limits;
    auto knee = [](double ox, double l_near, double l_far, double cx, double cy, double side) {
      const double ux = cx - ox;
      const double uy = cy;
      const double d = std::hypot(ux, uy);
      const double along = (l_near * l_near - l_far * l_far + d * d) / (2.0 * d);
      const double h = std::sqrt(l_near * l_near - along * along);
      // Unit vector along O->C and its normal n = (-uy, ux) / d ((u x n) = +1).
      const double kx = ox + along * ux / d - side * h * uy / d;
      const double ky = along * uy / d + side * h * ux / d;
      return std::atan2(ky, kx - ox);
    };
    auto window = [](double a, double lo, double hi) {
      while (a < 0.5 * (lo + hi) - pi) a += 2.0 * pi;
      while (a > 0.5 * (lo + hi) + pi) a -= 2.0 * pi;
      return a;
    };
    double worst = 0.0;
    for (const Z& z : Poses(p, 40)) {
      const double phi0 = z(I::kTheta) + pi / 2.0 + z(I::kPhi);
      const double cx = 0.5 * g.l5_m + z(I::kLegLength) * std::cos(phi0);
      const double cy = z(I::kLegLength) * std::sin(phi0);
      const double phi1 =
          window(knee(0.0, g.l1_m, g.l2_m, cx, cy, +1.0), lim.phi1_min_rad, lim.phi1_max_rad);
      const double phi4 =
          window(knee(g.l5_m, g.l4_m, g.l3_m, cx, cy, -1.0), lim.phi4_min_rad, lim.phi4_max_rad);
      std::array<double, kRows> rows{};
      ASSERT_TRUE(p.constraints.Evaluate(z.data(), rows.data(), nullptr));
      worst = std::max({worst, std::abs(rows[JointConstraints::kAngleRow1] - phi1),
                        std::abs(rows[JointConstraints::kAngleRow4] - phi4)});
    }
    std::printf("%s: angle rows vs hand circle intersection %.2e rad\n", path, worst);
    EXPECT_LT(worst, 1e-12) << path;
  }
}

TEST(JointConstraints, JacobianMatchesCentralDifferences) {
  for (const char* path : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const Preset p(path);
    double worst = 0.0;
    double worst_stretched = 0.0;
    double worst_angle = 0.0;  // rows 4-5
    double worst_angle_stretched = 0.0;
    for (const Z& z : Poses(p, 30)) {
      std::array<double, kRows> g{};
      std::array<double, kRows * kNzp> jac{};
      ASSERT_TRUE(p.constraints.Evaluate(z.data(), g.data(), jac.data()));
      const Eigen::VectorXd g_plain = Rows(p.constraints, z);
      for (int r = 0; r < kRows; ++r) EXPECT_EQ(g[r], g_plain(r));
      const Eigen::MatrixXd fd = testing::CentralDifferenceJacobian(
          [&](const Eigen::VectorXd& x) { return Rows(p.constraints, x); }, z);
      const Eigen::MatrixXd exact =
          Eigen::Map<const Eigen::Matrix<double, kRows, kNzp, Eigen::RowMajor>>(jac.data());
      (Regular(p, z) ? worst : worst_stretched) =
          std::max(Regular(p, z) ? worst : worst_stretched, testing::MaxScaledError(exact, fd));
      double& angle = Regular(p, z) ? worst_angle : worst_angle_stretched;
      angle = std::max(angle, testing::MaxScaledError(exact.bottomRows(2), fd.bottomRows(2)));
    }
    std::printf(
        "%s: Jacobian vs central differences, max scaled error %.2e (regular poses), %.2e "
        "(thigh and shank within 0.2 rad of a line); angle rows alone %.2e / %.2e\n",
        path, worst, worst_stretched, worst_angle, worst_angle_stretched);
    EXPECT_LT(worst_angle, 1e-5) << path;
    EXPECT_LT(worst_angle_stretched, 1e-3) << path;
    // Central differences step cbrt(eps) max(1, |x|) = 6e-6 m on L0, about 1e-4 of the DM leg's
    // length: their truncation error, not the exact derivative, sets this bound (measured when
    // written: <= 2.4e-6 at regular poses, <= 3.5e-4 near a stretched thigh).
    EXPECT_LT(worst, 1e-5) << path;
    EXPECT_LT(worst_stretched, 1e-3) << path;
  }
}

TEST(JointConstraints, WeightedHessianMatchesCentralDifferencesOfTheJacobian) {
  for (const char* path : {"config/dm_balance.yaml", "config/rm_infantry.yaml"}) {
    const Preset p(path);
    Eigen::Matrix<double, kRows, 1> w;
    w << 0.7, -1.3, 0.4, 2.1, 1.7, -0.9;
    double worst = 0.0;
    double worst_stretched = 0.0;
    double asym = 0.0;
    for (const Z& z : Poses(p, 20)) {
      std::array<double, kNzp * kNzp> h{};
      ASSERT_TRUE(p.constraints.WeightedHessian(z.data(), w.data(), h.data()));
      const Eigen::MatrixXd exact =
          Eigen::Map<const Eigen::Matrix<double, kNzp, kNzp, Eigen::RowMajor>>(h.data());
      const auto grad = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
        std::array<double, kRows> g{};
        Eigen::Matrix<double, kRows, kNzp, Eigen::RowMajor> jac;
        EXPECT_TRUE(p.constraints.Evaluate(x.data(), g.data(), jac.data()));
        return jac.transpose() * w;
      };
      const Eigen::MatrixXd fd = testing::CentralDifferenceOfGradient(grad, z);
      (Regular(p, z) ? worst : worst_stretched) =
          std::max(Regular(p, z) ? worst : worst_stretched, testing::MaxScaledError(exact, fd));
      asym = std::max(asym, (exact - exact.transpose()).cwiseAbs().maxCoeff());
    }
    std::printf(
        "%s: weighted Hessian vs central differences, max scaled error %.2e (regular poses), "
        "%.2e (thigh and shank within 0.2 rad of a line)\n",
        path, worst, worst_stretched);
    // Central differences step cbrt(eps) max(1, |x|) = 6e-6 m on L0, about 1e-4 of the DM leg's
    // length: their truncation error, not the exact derivative, sets this bound (measured when
    // written: <= 2.4e-6 at regular poses, <= 3.5e-4 near a stretched thigh).
    EXPECT_LT(worst, 1e-5) << path;
    EXPECT_LT(worst_stretched, 1e-3) << path;
    EXPECT_EQ(asym, 0.0) << path;
  }
}

TEST(JointConstraints, DependsOnExactlyTheLegStateAndItsInputs) {
  const std::array<bool, kNzp> dep = JointConstraints::DependsOn();
  for (int i = 0; i < kNzp; ++i) {
    const bool expected = i == I::kTheta || i == I::kLegLength || i == I::kPhi ||
                          i == I::kThetaDot || i == I::kLegLengthDot || i == I::kPhiDot ||
                          i == kNs + I::kHipTorque || i == kNs + I::kLegForce;
    EXPECT_EQ(dep[i], expected) << i;
  }
  // Every column outside the pattern is zero in the Jacobian and Hessian, every one inside is
  // used by some row at a generic pose.
  const Preset p("config/rm_infantry.yaml");
  const Z z = Poses(p, 3)[2];
  std::array<double, kRows> g{};
  std::array<double, kRows * kNzp> jac{};
  std::array<double, kNzp * kNzp> h{};
  const std::array<double, kRows> w{1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
  ASSERT_TRUE(p.constraints.Evaluate(z.data(), g.data(), jac.data()));
  ASSERT_TRUE(p.constraints.WeightedHessian(z.data(), w.data(), h.data()));
  for (int c = 0; c < kNzp; ++c) {
    double col = 0.0;
    for (int r = 0; r < kRows; ++r) col += std::abs(jac[r * kNzp + c]);
    for (int r = 0; r < kNzp; ++r) {
      if (!dep[c] || !dep[r]) {
        EXPECT_EQ(h[r * kNzp + c], 0.0);
      }
    }
    EXPECT_EQ(col > 0.0, dep[c]) << c;
  }
}

TEST(JointConstraints, BoundsAndRowNames) {
  const Preset p("config/dm_balance.yaml");
  std::array<double, kRows> lo{};
  std::array<double, kRows> hi{};
  p.constraints.Bounds(lo.data(), hi.data());
  for (int r = 0; r < JointConstraints::kTorqueRows; ++r) {
    EXPECT_EQ(lo[r], -3.0);  // five_bar.joint_torque_max_nm of config/dm_balance.yaml
    EXPECT_EQ(hi[r], 3.0);
  }
  // five_bar.phi1_limits_rad / phi4_limits_rad of config/dm_balance.yaml.
  EXPECT_EQ(lo[JointConstraints::kAngleRow1], 1.40);
  EXPECT_EQ(hi[JointConstraints::kAngleRow1], 3.70);
  EXPECT_EQ(lo[JointConstraints::kAngleRow4], -0.558407346);
  EXPECT_EQ(hi[JointConstraints::kAngleRow4], 1.741592654);
  EXPECT_STREQ(JointConstraints::RowName(0), "hip torque 1");
  EXPECT_STREQ(JointConstraints::RowName(1), "hip torque 4");
  EXPECT_STREQ(JointConstraints::RowName(2), "torque-speed line 1");
  EXPECT_STREQ(JointConstraints::RowName(3), "torque-speed line 4");
  EXPECT_STREQ(JointConstraints::RowName(4), "hip angle 1");
  EXPECT_STREQ(JointConstraints::RowName(5), "hip angle 4");
  EXPECT_STREQ(JointConstraints::RowName(6), "");
  EXPECT_STREQ(JointConstraints::RowName(-1), "");
  EXPECT_EQ(p.constraints.limits().no_load_speed_radps, 20.94);
}

TEST(JointConstraints, UnreachableOrNonFinitePoseReturnsFalse) {
  const Preset p("config/dm_balance.yaml");
  std::array<double, kRows> g{};
  std::array<double, kRows * kNzp> jac{};
  std::array<double, kNzp * kNzp> h{};
  const std::array<double, kRows> w{1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
  for (const Z& z : {Node(0.5, 0.0, 0.0, 0, 0, 0, 0, 10),    // longer than the chains
                     Node(0.001, 0.0, 0.0, 0, 0, 0, 0, 10),  // inside the motor spacing
                     Node(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, 0, 0, 0, 0, 10),
                     Node(0.12, 0.0, 0.0, 0, 0, 0, 0, std::numeric_limits<double>::infinity())}) {
    EXPECT_FALSE(p.constraints.Evaluate(z.data(), g.data(), nullptr));
    EXPECT_FALSE(p.constraints.Evaluate(z.data(), g.data(), jac.data()));
    EXPECT_FALSE(p.constraints.WeightedHessian(z.data(), w.data(), h.data()));
  }
}

TEST(JointConstraints, WithoutANoLoadSpeedTheLinesRepeatTheTorqueRows) {
  const Preset p("config/rm_infantry.yaml");
  const JointConstraints plain(p.leg, {20.0, std::numeric_limits<double>::infinity()});
  for (const Z& z : Poses(p, 5)) {
    std::array<double, kRows> g{};
    ASSERT_TRUE(plain.Evaluate(z.data(), g.data(), nullptr));
    EXPECT_EQ(g[2], g[0]);
    EXPECT_EQ(g[3], g[1]);
  }
}

TEST(JointConstraints, BadLimitsAreAClearError) {
  const Preset p("config/rm_infantry.yaml");
  auto error = [&](const JointMotorLimits& l) -> std::string {
    try {
      const JointConstraints c(p.leg, l);
    } catch (const common::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error({0.0, 40.0}),
            "parameters: joint motor limits torque_max_nm = 0: must be finite and positive");
  EXPECT_EQ(error({20.0, -1.0}),
            "parameters: joint motor limits no_load_speed_radps = -1: must be positive "
            "(+infinity: no torque-speed line)");
  EXPECT_NE(error({std::numeric_limits<double>::quiet_NaN(), 40.0}), "");
  EXPECT_EQ(error({20.0, 40.0}), "");
}

// The report (ComputeJointLoads) is made of the same mapping (the same bits), and agrees with
// the five-bar's own VMC and leg state (independent path) node by node; it counts the nodes
// outside the torque and the torque-speed bounds.
TEST(JointConstraints, ComputeJointLoadsReportsTheSameMapping) {
  const Preset p("config/rm_infantry.yaml");
  std::vector<Z> poses = Poses(p, 12);
  // One node far outside the speed line (fast extension, small force), one over the torque.
  poses.push_back(Node(0.2, 0.0, 0.0, 15.0, 0.0, 0.0, 0.0, 20.0));
  poses.push_back(Node(0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2000.0));
  JumpPlan plan;
  plan.states.resize(kNs, static_cast<int>(poses.size()));
  plan.inputs.resize(kNi, static_cast<int>(poses.size()));
  for (int j = 0; j < static_cast<int>(poses.size()); ++j) {
    plan.states.col(j) = poses[j].head<kNs>();
    plan.inputs.col(j) = poses[j].tail<kNi>();
  }
  const JointLoads loads = ComputeJointLoads(p.leg, plan);
  kinematics::FiveBarParams wide = p.leg.params();
  wide.joint_torque_max_nm = 500.0;
  const kinematics::FiveBar unclamped(wide);
  int compared = 0;
  int over_torque = 0;
  int over_line = 0;
  for (int j = 0; j < static_cast<int>(poses.size()); ++j) {
    const Z& z = poses[j];
    kinematics::JointVector q;
    kinematics::FiveBarPose pose;
    if (p.leg.Inverse(z(I::kLegLength), kinematics::Phi0FromTheta(z(I::kTheta), z(I::kPhi)), &q) !=
            kinematics::FiveBarStatus::kOk ||
        p.leg.Forward(q, &pose) != kinematics::FiveBarStatus::kOk) {
      EXPECT_FALSE(loads.ok);  // a node outside the joint limits is reported
      continue;
    }
    double tau[2];
    double speed[2];
    ASSERT_TRUE(p.constraints.JointTorqueAndSpeed(z.data(), tau, speed));
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(loads.torque_nm(i, j), tau[i]);
      EXPECT_EQ(loads.speed_radps(i, j), speed[i]);
    }
    Eigen::Vector2d tau_vmc;
    ASSERT_NE(unclamped.VirtualToJoint(pose, 0.5 * z(kNs + I::kLegForce),
                                       0.5 * z(kNs + I::kHipTorque), &tau_vmc),
              kinematics::FiveBarStatus::kTorqueLimited);
    EXPECT_NEAR(loads.torque_nm(0, j), tau_vmc[0], 1e-10);
    EXPECT_NEAR(loads.torque_nm(1, j), tau_vmc[1], 1e-10);
    const kinematics::LegState ls =
        kinematics::LegStateFromPose(pose, loads.speed_radps.col(j), z(I::kPhi), z(I::kPhiDot));
    EXPECT_NEAR(ls.leg_length_rate_mps, z(I::kLegLengthDot), 1e-10);
    EXPECT_NEAR(ls.theta_rate_radps, z(I::kThetaDot), 1e-10);
    const double k = 20.0 / 40.0;
    if (std::max(std::abs(tau_vmc[0]), std::abs(tau_vmc[1])) > 20.0) ++over_torque;
    if (std::max(std::abs(tau_vmc[0] + k * loads.speed_radps(0, j)),
                 std::abs(tau_vmc[1] + k * loads.speed_radps(1, j))) > 20.0) {
      ++over_line;
    }
    ++compared;
  }
  EXPECT_GE(compared, 10);
  EXPECT_GE(over_torque, 1);
  EXPECT_GE(over_line, 2);
  EXPECT_EQ(loads.nodes_over_torque_limit, over_torque);
  EXPECT_EQ(loads.nodes_over_speed_line, over_line);
}

TEST(JointConstraints, EvaluationAllocatesNothing) {
  const Preset p("config/dm_balance.yaml");
  const Z z = Poses(p, 3)[2];
  std::array<double, kRows> g{};
  std::array<double, kRows * kNzp> jac{};
  std::array<double, kNzp * kNzp> h{};
  const std::array<double, kRows> w{1.0, -1.0, 0.5, 2.0, 0.3, -0.7};
  testing::AllocationScope scope;
  const bool a = p.constraints.Evaluate(z.data(), g.data(), nullptr);
  const bool b = p.constraints.Evaluate(z.data(), g.data(), jac.data());
  const bool c = p.constraints.WeightedHessian(z.data(), w.data(), h.data());
  EXPECT_EQ(scope.count(), 0U);
  EXPECT_TRUE(a && b && c);
}

}  // namespace
}  // namespace wheelleg::planner
