// Five-bar FK / IK / Jacobian / VMC: golden values, derivative checks, properties, degenerate
// input and zero allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "alloc_counter.hpp"
#include "finite_difference.hpp"
#include "kinematics_test_util.hpp"
#include "wheelleg/kinematics/five_bar.hpp"

namespace wheelleg::kinematics {
namespace {

using std::numbers::pi;
using testing::SampleGenerator;

FiveBarParams Params(double l1, double l2, double l3, double l4, double l5) {
  FiveBarParams p;
  p.geometry = {l1, l2, l3, l4, l5};
  p.limits = {-2.0 * pi, 2.0 * pi, -2.0 * pi, 2.0 * pi};
  p.joint_torque_max_nm = 500.0;
  return p;
}

Eigen::VectorXd TaskOf(const FiveBar& leg, const Eigen::VectorXd& q) {
  FiveBarPose pose;
  const FiveBarStatus st = leg.Forward(JointVector(q[0], q[1]), &pose);
  EXPECT_TRUE(HasResult(st));
  return Eigen::Vector2d(pose.leg_length_m, pose.phi0_rad);
}

// Golden rows: shared/reference/wheel-leg-practice.md section 3.3, "Test vectors" (an independent
// numerical check of three published geometries), printed to 4 decimals (L0, J) and 0.1 deg.
struct ReferenceRow {
  double l1, l2, l3, l4, l5, phi1, phi4, leg_length_m, phi0_deg;
  double j00, j01, j10, j11;
};

TEST(FiveBarGolden, ReferenceTableOfWheelLegPractice) {
  const ReferenceRow rows[] = {
      {0.15, 0.25, 0.25, 0.15, 0.14, 2.30, 0.84, 0.2951, 90.0, -0.1019, 0.1019, 0.3721, 0.3722},
      {0.15, 0.25, 0.25, 0.15, 0.14, 2.00, 1.10, 0.3453, 89.2, -0.0760, 0.0761, 0.3392, 0.3456},
      {0.15, 0.25, 0.25, 0.15, 0.14, 2.60, 0.60, 0.2360, 91.3, -0.1137, 0.1152, 0.3832, 0.3825},
      {0.15, 0.25, 0.25, 0.15, 0.14, 2.50, 1.00, 0.2914, 97.7, -0.1001, 0.1051, 0.3846, 0.3618},
      {0.13, 0.24, 0.24, 0.13, 0.15, 2.30, 0.84, 0.2742, 90.0, -0.0875, 0.0875, 0.3500, 0.3501},
      {0.13, 0.24, 0.24, 0.13, 0.15, 2.00, 1.10, 0.3178, 89.2, -0.0666, 0.0666, 0.3167, 0.3231},
      {0.13, 0.24, 0.24, 0.13, 0.15, 2.60, 0.60, 0.2239, 91.2, -0.0962, 0.0975, 0.3607, 0.3602},
      {0.13, 0.24, 0.24, 0.13, 0.15, 2.50, 1.00, 0.2711, 97.2, -0.0857, 0.0901, 0.3623, 0.3394},
      {0.05, 0.105, 0.105, 0.05, 0.06, 2.30, 0.84, 0.1210, 90.0, -0.0308, 0.0308, 0.3361, 0.3362},
      {0.05, 0.105, 0.105, 0.05, 0.06, 2.00, 1.10, 0.1364, 89.3, -0.0236, 0.0237, 0.3026, 0.3091},
      {0.05, 0.105, 0.105, 0.05, 0.06, 2.60, 0.60, 0.1034, 91.2, -0.0336, 0.0340, 0.3465, 0.3460},
      {0.05, 0.105, 0.105, 0.05, 0.06, 2.50, 1.00, 0.1199, 96.9, -0.0303, 0.0315, 0.3485, 0.3257},
  };
  for (const auto& r : rows) {
    const FiveBar leg(Params(r.l1, r.l2, r.l3, r.l4, r.l5));
    FiveBarPose pose;
    ASSERT_EQ(leg.Forward(JointVector(r.phi1, r.phi4), &pose), FiveBarStatus::kOk);
    SCOPED_TRACE(r.phi1);
    EXPECT_NEAR(pose.leg_length_m, r.leg_length_m, 0.6e-4);
    EXPECT_NEAR(pose.phi0_rad * 180.0 / pi, r.phi0_deg, 0.06);
    EXPECT_NEAR(pose.jacobian(0, 0), r.j00, 0.6e-4);
    EXPECT_NEAR(pose.jacobian(0, 1), r.j01, 0.6e-4);
    EXPECT_NEAR(pose.jacobian(1, 0), r.j10, 0.6e-4);
    EXPECT_NEAR(pose.jacobian(1, 1), r.j11, 0.6e-4);
  }
}

// Same source, "A symmetric sweep (phi4 = pi - phi1, phi1 from 1.62 to 3.61 rad) gives these L0
// ranges" (printed to 3 decimals).
TEST(FiveBarGolden, SymmetricSweepEndsOfWheelLegPractice) {
  struct Sweep {
    double l1, l2, l5, long_m, short_m;
  };
  const Sweep sweeps[] = {{0.15, 0.25, 0.14, 0.387, 0.077},
                          {0.13, 0.24, 0.15, 0.356, 0.087},
                          {0.05, 0.105, 0.06, 0.150, 0.051}};
  for (const auto& s : sweeps) {
    const FiveBar leg(Params(s.l1, s.l2, s.l2, s.l1, s.l5));
    FiveBarPose extended, folded;
    ASSERT_TRUE(HasResult(leg.Forward(JointVector(1.62, pi - 1.62), &extended)));
    ASSERT_TRUE(HasResult(leg.Forward(JointVector(3.61, pi - 3.61), &folded)));
    EXPECT_NEAR(extended.leg_length_m, s.long_m, 0.6e-3);
    EXPECT_NEAR(folded.leg_length_m, s.short_m, 0.6e-3);
  }
}

// Hand-computed configuration (a 3-4-5 triangle). l1 = l4 = 0.05, l2 = l3 = 0.10, l5 = 0.06 m,
// phi1 = pi, phi4 = 0: B = (-0.05, 0), D = (0.06 + 0.05, 0) = (0.11, 0), so BD is horizontal and
// C is on the symmetry line x = l5/2 = 0.03. |BC| = 0.10 with horizontal leg 0.08 gives
// y_C = sqrt(0.10^2 - 0.08^2) = 0.06. So C = (0.03, 0.06), L0 = 0.06, phi0 = pi/2.
// phi2 = atan2(0.06, 0.08) = a with sin a = 0.6, cos a = 0.8; phi3 = pi - a.
// sin(phi3 - phi2) = sin(pi - 2a) = 2 * 0.6 * 0.8 = 0.96.
// dL0/dphi1   = l1 sin(phi0 - phi3) sin(phi1 - phi2) / 0.96 = 0.05 (-0.8)(0.6) / 0.96 = -0.025
// dphi0/dphi1 = l1 cos(phi0 - phi3) sin(phi1 - phi2) / (L0 0.96) = 0.05 (0.6)(0.6) / 0.0576
//             = 0.3125
// dL0/dphi4   = l4 sin(phi0 - phi2) sin(phi3 - phi4) / 0.96 = 0.05 (0.8)(0.6) / 0.96 = 0.025
// dphi0/dphi4 = l4 cos(phi0 - phi2) sin(phi3 - phi4) / (L0 0.96) = 0.3125
TEST(FiveBarGolden, HandComputedThreeFourFiveTriangle) {
  const FiveBar leg(Params(0.05, 0.10, 0.10, 0.05, 0.06));
  FiveBarPose pose;
  ASSERT_EQ(leg.Forward(JointVector(pi, 0.0), &pose), FiveBarStatus::kOk);
  const double a = std::atan2(0.6, 0.8);
  EXPECT_NEAR(pose.c_m.x(), 0.03, 1e-15);
  EXPECT_NEAR(pose.c_m.y(), 0.06, 1e-15);
  EXPECT_NEAR(pose.b_m.x(), -0.05, 1e-15);
  EXPECT_NEAR(pose.d_m.x(), 0.11, 1e-15);
  EXPECT_NEAR(pose.leg_length_m, 0.06, 1e-15);
  EXPECT_NEAR(pose.phi0_rad, pi / 2.0, 1e-14);
  EXPECT_NEAR(pose.phi2_rad, a, 1e-14);
  EXPECT_NEAR(pose.phi3_rad, pi - a, 1e-14);
  EXPECT_NEAR(pose.knee_sin, 0.96, 1e-14);
  EXPECT_NEAR(pose.jacobian(0, 0), -0.025, 1e-14);
  EXPECT_NEAR(pose.jacobian(1, 0), 0.3125, 1e-13);
  EXPECT_NEAR(pose.jacobian(0, 1), 0.025, 1e-14);
  EXPECT_NEAR(pose.jacobian(1, 1), 0.3125, 1e-13);
  // VMC by hand: F = 10 N, Tp = 0.2 N*m: T1 = -0.025*10 + 0.3125*0.2 = -0.1875,
  // T2 = 0.025*10 + 0.3125*0.2 = 0.3125.
  Eigen::Vector2d t;
  ASSERT_EQ(leg.VirtualToJoint(pose, 10.0, 0.2, &t), FiveBarStatus::kOk);
  EXPECT_NEAR(t[0], -0.1875, 1e-13);
  EXPECT_NEAR(t[1], 0.3125, 1e-13);
  // IK by hand: C = (0.03, 0.06): |AC| = sqrt(0.0045); the law of cosines must return phi1 = pi.
  JointVector q;
  ASSERT_EQ(leg.Inverse(0.06, pi / 2.0, &q), FiveBarStatus::kOk);
  EXPECT_NEAR(std::remainder(q[0] - pi, 2.0 * pi), 0.0, 1e-12);
  EXPECT_NEAR(std::remainder(q[1], 2.0 * pi), 0.0, 1e-12);
}

class PresetTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { config_ = test::LoadPreset(GetParam()); }
  FiveBarConfig config_;
};

INSTANTIATE_TEST_SUITE_P(Presets, PresetTest, ::testing::ValuesIn(test::PresetFiles()));

// J against central differences of FK (the shared helper) on a dense grid of the workspace.
TEST_P(PresetTest, JacobianMatchesCentralDifferencesOverTheWorkspace) {
  const FiveBar leg(config_.params);
  double worst = 0.0;
  int checked = 0;
  for (const JointVector& q : test::JointGrid(config_.params, 61)) {
    FiveBarPose pose;
    const FiveBarStatus st = leg.Forward(q, &pose);
    if (st != FiveBarStatus::kOk) continue;  // regularised J near singularities is not the FD J
    if (pose.knee_sin < 2.0 * config_.params.singular_sin_min) continue;  // FD step crosses in
    const Eigen::MatrixXd fd = testing::CentralDifferenceJacobian(
        [&](const Eigen::VectorXd& x) { return TaskOf(leg, x); }, Eigen::VectorXd(q));
    const double err = testing::MaxScaledError(pose.jacobian, fd);
    worst = std::max(worst, err);
    ++checked;
  }
  EXPECT_GE(checked, 1000);
  EXPECT_LT(worst, 1e-7);
  RecordProperty("worst_jacobian_fd_error", std::to_string(worst));
  std::printf("[ %s ] J vs FD: %d configurations, worst scaled error %.3g\n", GetParam().c_str(),
              checked, worst);
}

// Virtual work with the task rates taken from FK by central differences along dq (not from J):
// T . dq == F dL0 + Tp dphi0.
TEST_P(PresetTest, VirtualWorkHolds) {
  FiveBarParams p = config_.params;
  p.joint_torque_max_nm = 500.0;  // no torque scaling here
  const FiveBar leg(p);
  SampleGenerator gen(17);
  int checked = 0;
  while (checked < 300) {
    const JointVector q(gen.Uniform(p.limits.phi1_min_rad, p.limits.phi1_max_rad),
                        gen.Uniform(p.limits.phi4_min_rad, p.limits.phi4_max_rad));
    FiveBarPose pose;
    if (leg.Forward(q, &pose) != FiveBarStatus::kOk) continue;
    const Eigen::Vector2d dq(gen.Uniform(-20, 20), gen.Uniform(-20, 20));
    const double force = gen.Uniform(-200, 200), tp = gen.Uniform(-10, 10);
    Eigen::Vector2d t;
    if (leg.VirtualToJoint(pose, force, tp, &t) != FiveBarStatus::kOk) continue;
    const double h = 1e-6;
    FiveBarPose plus, minus;
    if (leg.Forward(q + h * dq / dq.norm(), &plus) != FiveBarStatus::kOk) continue;
    if (leg.Forward(q - h * dq / dq.norm(), &minus) != FiveBarStatus::kOk) continue;
    const double dl = (plus.leg_length_m - minus.leg_length_m) / (2 * h) * dq.norm();
    const double dphi0 = (plus.phi0_rad - minus.phi0_rad) / (2 * h) * dq.norm();
    const double joint_power = t.dot(dq);
    const double task_power = force * dl + tp * dphi0;
    EXPECT_NEAR(joint_power, task_power, 1e-6 * std::max(1.0, std::abs(task_power)));
    ++checked;
  }
}

TEST_P(PresetTest, InverseOfForwardIsIdentityOverTheWorkspace) {
  const FiveBar leg(config_.params);
  int checked = 0;
  for (const JointVector& q : test::JointGrid(config_.params, 41)) {
    FiveBarPose pose;
    const FiveBarStatus st = leg.Forward(q, &pose);
    if (st != FiveBarStatus::kOk) continue;
    // The IK of the assembly mode only covers the knees-out half of the box.
    const bool knees_out =
        (pose.c_m.x() * pose.b_m.y() - pose.c_m.y() * pose.b_m.x()) > 0 &&
        ((pose.c_m - Eigen::Vector2d(config_.params.geometry.l5_m, 0)).x() * (pose.d_m.y()) -
         pose.c_m.y() * (pose.d_m.x() - config_.params.geometry.l5_m)) < 0;
    if (!knees_out) continue;
    JointVector back;
    ASSERT_EQ(leg.Inverse(pose.leg_length_m, pose.phi0_rad, &back), FiveBarStatus::kOk);
    EXPECT_NEAR(back[0], q[0], 1e-9);
    EXPECT_NEAR(back[1], q[1], 1e-9);
    ++checked;
  }
  EXPECT_GE(checked, 200);
}

TEST_P(PresetTest, ForwardOfInverseIsIdentity) {
  const FiveBar leg(config_.params);
  const LegLengthReach reach = ReachableLegLength(config_);
  int checked = 0;
  for (int i = 0; i <= 40; ++i) {
    for (int k = 0; k <= 40; ++k) {
      const double length = reach.min_m + (reach.max_m - reach.min_m) * i / 40.0;
      const double phi0 = pi / 2.0 - 0.6 + 1.2 * k / 40.0;
      JointVector q;
      const FiveBarStatus st = leg.Inverse(length, phi0, &q);
      if (st != FiveBarStatus::kOk) continue;
      FiveBarPose pose;
      ASSERT_EQ(leg.Forward(q, &pose), FiveBarStatus::kOk);
      EXPECT_NEAR(pose.leg_length_m, length, 1e-12);
      EXPECT_NEAR(pose.phi0_rad, phi0, 1e-11);
      ++checked;
    }
  }
  EXPECT_GE(checked, 300);
}

// A symmetric leg (l1 = l4, l2 = l3) mirrored about its centre line x = l5/2:
// (phi1, phi4) -> (pi - phi4, pi - phi1) gives the same L0, phi0 -> pi - phi0, and
// J' = [[-J01, -J00], [J11, J10]].
TEST_P(PresetTest, MirrorSymmetryOfTheLinkage) {
  const FiveBar leg(config_.params);
  SampleGenerator gen(5);
  int checked = 0;
  for (int n = 0; n < 2000 && checked < 200; ++n) {
    const JointVector q(gen.Uniform(1.5, 3.0), gen.Uniform(0.1, 1.6));
    const JointVector m(pi - q[1], pi - q[0]);
    FiveBarPose a, b;
    if (leg.Forward(q, &a) != FiveBarStatus::kOk) continue;
    ASSERT_EQ(leg.Forward(m, &b), FiveBarStatus::kOk);
    EXPECT_NEAR(b.leg_length_m, a.leg_length_m, 1e-14);
    EXPECT_NEAR(b.phi0_rad, pi - a.phi0_rad, 1e-13);
    EXPECT_NEAR(b.jacobian(0, 0), -a.jacobian(0, 1), 1e-13);
    EXPECT_NEAR(b.jacobian(0, 1), -a.jacobian(0, 0), 1e-13);
    EXPECT_NEAR(b.jacobian(1, 0), a.jacobian(1, 1), 1e-12);
    EXPECT_NEAR(b.jacobian(1, 1), a.jacobian(1, 0), 1e-12);
    ++checked;
  }
  EXPECT_EQ(checked, 200);
}

TEST_P(PresetTest, MeasuredTorquesInvertTheCommand) {
  const FiveBar leg(config_.params);
  SampleGenerator gen(23);
  int checked = 0;
  for (int n = 0; n < 5000 && checked < 200; ++n) {
    const auto& l = config_.params.limits;
    const JointVector q(gen.Uniform(l.phi1_min_rad, l.phi1_max_rad),
                        gen.Uniform(l.phi4_min_rad, l.phi4_max_rad));
    FiveBarPose pose;
    if (leg.Forward(q, &pose) != FiveBarStatus::kOk) continue;
    const double force = gen.Uniform(-5, 5), tp = gen.Uniform(-0.2, 0.2);
    Eigen::Vector2d t;
    if (leg.VirtualToJoint(pose, force, tp, &t) != FiveBarStatus::kOk) continue;
    double f_back = 0.0, tp_back = 0.0;
    if (leg.JointToVirtual(pose, t, &f_back, &tp_back) == FiveBarStatus::kSingular) continue;
    EXPECT_NEAR(f_back, force, 1e-9);
    EXPECT_NEAR(tp_back, tp, 1e-10);
    ++checked;
  }
  EXPECT_EQ(checked, 200);
}

// ---- Degenerate input ------------------------------------------------------------------------

FiveBarPose Sentinel() {
  FiveBarPose p;
  p.leg_length_m = 123.0;
  p.phi0_rad = 456.0;
  return p;
}

bool AllFinite(const FiveBarPose& p) {
  return std::isfinite(p.phi1_rad) && std::isfinite(p.phi2_rad) && std::isfinite(p.phi3_rad) &&
         std::isfinite(p.phi4_rad) && p.b_m.allFinite() && p.c_m.allFinite() && p.d_m.allFinite() &&
         std::isfinite(p.leg_length_m) && std::isfinite(p.phi0_rad) && p.jacobian.allFinite() &&
         std::isfinite(p.knee_sin);
}

TEST(FiveBarDegenerate, NonFiniteInputIsInvalidAndWritesNothing) {
  const FiveBar leg(Params(0.075, 0.14, 0.14, 0.075, 0.08));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const JointVector& q : {JointVector(nan, 0.5), JointVector(2.0, inf)}) {
    FiveBarPose pose = Sentinel();
    EXPECT_EQ(leg.Forward(q, &pose), FiveBarStatus::kInvalidInput);
    EXPECT_EQ(pose.leg_length_m, 123.0);
    EXPECT_EQ(pose.phi0_rad, 456.0);
  }
  EXPECT_EQ(leg.Forward(JointVector(2.0, 1.0), nullptr), FiveBarStatus::kInvalidInput);
  JointVector q(7.0, 8.0);
  EXPECT_EQ(leg.Inverse(nan, pi / 2, &q), FiveBarStatus::kInvalidInput);
  EXPECT_EQ(leg.Inverse(0.1, inf, &q), FiveBarStatus::kInvalidInput);
  EXPECT_EQ(leg.Inverse(-0.1, pi / 2, &q), FiveBarStatus::kInvalidInput);
  EXPECT_EQ(leg.Inverse(0.0, pi / 2, &q), FiveBarStatus::kInvalidInput);
  EXPECT_EQ(q, JointVector(7.0, 8.0));
  FiveBarPose pose;
  ASSERT_EQ(leg.Forward(JointVector(2.3, 0.84), &pose), FiveBarStatus::kOk);
  Eigen::Vector2d t(9.0, 9.0);
  EXPECT_EQ(leg.VirtualToJoint(pose, nan, 0.0, &t), FiveBarStatus::kInvalidInput);
  EXPECT_EQ(leg.VirtualToJoint(pose, 1.0, inf, &t), FiveBarStatus::kInvalidInput);
  EXPECT_EQ(t, Eigen::Vector2d(9.0, 9.0));
  double f = 1.5, tp = 2.5;
  EXPECT_EQ(leg.JointToVirtual(pose, Eigen::Vector2d(nan, 0.0), &f, &tp),
            FiveBarStatus::kInvalidInput);
  EXPECT_EQ(f, 1.5);
  EXPECT_EQ(tp, 2.5);
}

TEST(FiveBarDegenerate, LinksThatCannotCloseAreUnreachable) {
  // l1 = l4 = 0.075, l5 = 0.08, phi1 = pi, phi4 = 0: |BD| = 0.075 + 0.08 + 0.075 = 0.23 m,
  // longer than l2 + l3 = 0.2 m: no C exists.
  const FiveBar leg(Params(0.075, 0.10, 0.10, 0.075, 0.08));
  FiveBarPose pose = Sentinel();
  EXPECT_EQ(leg.Forward(JointVector(pi, 0.0), &pose), FiveBarStatus::kUnreachable);
  EXPECT_EQ(pose.leg_length_m, 123.0);
  // B == D (l1 = l4, phi1 = 0, phi4 = pi, l5 = 2 l1): the knee position is undetermined.
  const FiveBar coincident(Params(0.05, 0.10, 0.10, 0.05, 0.10));
  EXPECT_EQ(coincident.Forward(JointVector(0.0, pi), &pose), FiveBarStatus::kUnreachable);
  EXPECT_EQ(pose.leg_length_m, 123.0);
  // IK beyond l1 + l2.
  JointVector q(7.0, 8.0);
  EXPECT_EQ(leg.Inverse(0.5, pi / 2, &q), FiveBarStatus::kUnreachable);
  EXPECT_EQ(q, JointVector(7.0, 8.0));
}

TEST(FiveBarDegenerate, StraightKneeIsNearSingularWithBoundedTorques) {
  // Symmetric leg l1 = l4 = 0.05, l5 = 0.1 at phi1 = 2.5, phi4 = pi - 2.5: BD is horizontal at
  // y = 0.05 sin 2.5 with |BD| = 0.1 - 2 * 0.05 cos 2.5. With l2 = l3 = |BD| / 2 the knee is
  // exactly straight: B, C, D collinear, phi2 = phi3 = 0, sin(phi3 - phi2) = 0, and
  // C = (0.05, 0.05 sin 2.5).
  const double bd = 0.1 - 2.0 * 0.05 * std::cos(2.5);
  const FiveBar leg(Params(0.05, bd / 2.0, bd / 2.0, 0.05, 0.10));
  FiveBarPose pose;
  ASSERT_EQ(leg.Forward(JointVector(2.5, pi - 2.5), &pose), FiveBarStatus::kNearSingular);
  EXPECT_TRUE(pose.near_singular);
  EXPECT_TRUE(AllFinite(pose));
  EXPECT_NEAR(pose.knee_sin, 0.0, 1e-7);
  EXPECT_NEAR(pose.c_m.x(), 0.05, 1e-9);
  EXPECT_NEAR(pose.c_m.y(), 0.05 * std::sin(2.5), 1e-6);
  // |J| <= max(l1, l4) / s_min (row 0) and that / L0 (row 1).
  const double bound = 0.05 / leg.params().singular_sin_min;
  EXPECT_LE(pose.jacobian.row(0).cwiseAbs().maxCoeff(), bound + 1e-12);
  Eigen::Vector2d t;
  const FiveBarStatus st = leg.VirtualToJoint(pose, 50.0, 1.0, &t);
  EXPECT_TRUE(st == FiveBarStatus::kNearSingular || st == FiveBarStatus::kTorqueLimited);
  EXPECT_TRUE(t.allFinite());
  EXPECT_LE(t.cwiseAbs().maxCoeff(), leg.params().joint_torque_max_nm);
  double f = 1.5, tp = 2.5;
  EXPECT_EQ(leg.JointToVirtual(pose, Eigen::Vector2d(1.0, 1.0), &f, &tp), FiveBarStatus::kSingular);
  EXPECT_EQ(f, 1.5);
  // Approaching it from the closable side (BD shorter), the regularised J stays finite and within
  // the bound, and the knee stays on the assembly side (knee_sin >= 0).
  for (int k = 2; k <= 12; ++k) {
    const double e = std::pow(10.0, -k);
    FiveBarPose near;
    const FiveBarStatus s = leg.Forward(JointVector(2.5 - e, pi - 2.5 + e), &near);
    ASSERT_TRUE(HasResult(s)) << e;
    EXPECT_TRUE(AllFinite(near));
    EXPECT_LE(near.jacobian.row(0).cwiseAbs().maxCoeff(), bound + 1e-12);
    EXPECT_GE(near.knee_sin, 0.0);
  }
}

TEST(FiveBarDegenerate, ThighInLineWithShankCannotMeasureForce) {
  // Symmetric leg fully extended: B on the line A->C (sin(phi1 - phi2) = 0). J^T loses rank;
  // commands are fine (bounded), the inverse map is refused.
  const FiveBar leg(Params(0.075, 0.14, 0.14, 0.075, 0.08));
  // C = (0.04, y) with |AC| = l1 + l2 = 0.215: phi1 = atan2(y, 0.04), phi4 = pi - phi1.
  const double y = std::sqrt(0.215 * 0.215 - 0.04 * 0.04);
  const double phi1 = std::atan2(y, 0.04);
  FiveBarPose pose;
  ASSERT_EQ(leg.Forward(JointVector(phi1, pi - phi1), &pose), FiveBarStatus::kOk);
  EXPECT_NEAR(pose.leg_length_m, y, 1e-9);
  EXPECT_NEAR(pose.jacobian(0, 0), 0.0, 1e-9);
  Eigen::Vector2d t;
  EXPECT_EQ(leg.VirtualToJoint(pose, 10.0, 0.0, &t), FiveBarStatus::kOk);
  EXPECT_TRUE(t.allFinite());
  double f = 1.5, tp = 2.5;
  EXPECT_EQ(leg.JointToVirtual(pose, Eigen::Vector2d(0.1, -0.1), &f, &tp),
            FiveBarStatus::kSingular);
  EXPECT_EQ(f, 1.5);
  EXPECT_EQ(tp, 2.5);
}

TEST(FiveBarDegenerate, OutOfLimitJointsAreReported) {
  const FiveBarConfig c = test::LoadPreset("config/dm_balance.yaml");
  const FiveBar leg(c.params);
  FiveBarPose pose;
  // phi1 = 1.2 < 1.40 (limit); the linkage still closes, so the pose is written and finite.
  EXPECT_EQ(leg.Forward(JointVector(1.2, 1.9), &pose), FiveBarStatus::kJointLimit);
  EXPECT_TRUE(AllFinite(pose));
  EXPECT_FALSE(leg.WithinLimits(JointVector(1.2, 1.9)));
  // IK to a target whose solution has phi1 = 3.9 > 3.70 (limit): written, flagged.
  FiveBarPose folded;
  ASSERT_EQ(leg.Forward(JointVector(3.9, -0.3), &folded), FiveBarStatus::kJointLimit);
  JointVector q;
  EXPECT_EQ(leg.Inverse(folded.leg_length_m, folded.phi0_rad, &q), FiveBarStatus::kJointLimit);
  EXPECT_FALSE(leg.WithinLimits(q));
  EXPECT_NEAR(q[0], 3.9, 1e-9);
  EXPECT_NEAR(q[1], -0.3, 1e-9);
}

TEST(FiveBarDegenerate, TorqueLimitScalesBothJointsAlike) {
  const FiveBarConfig c = test::LoadPreset("config/dm_balance.yaml");
  const FiveBar leg(c.params);
  FiveBarPose pose;
  ASSERT_EQ(leg.Forward(JointVector(2.3, 0.84), &pose), FiveBarStatus::kOk);
  Eigen::Vector2d t;
  ASSERT_EQ(leg.VirtualToJoint(pose, 400.0, 3.0, &t), FiveBarStatus::kTorqueLimited);
  EXPECT_NEAR(t.cwiseAbs().maxCoeff(), c.params.joint_torque_max_nm, 1e-12);
  const Eigen::Vector2d raw = pose.jacobian.transpose() * Eigen::Vector2d(400.0, 3.0);
  EXPECT_NEAR(t[0] * raw[1] - t[1] * raw[0], 0.0, 1e-9);  // parallel: same direction
  EXPECT_GT(t.dot(raw), 0.0);
}

TEST(FiveBarDegenerate, NoNanAnywhere) {
  // Fuzz far outside the workspace, including huge angles and every singular neighbourhood.
  const FiveBar leg(Params(0.075, 0.14, 0.14, 0.075, 0.08));
  SampleGenerator gen(99);
  int results = 0;
  for (int n = 0; n < 20000; ++n) {
    const JointVector q(gen.Uniform(-10, 10), gen.Uniform(-10, 10));
    FiveBarPose pose;
    const FiveBarStatus st = leg.Forward(q, &pose);
    if (!HasResult(st)) continue;
    ++results;
    ASSERT_TRUE(AllFinite(pose)) << q.transpose();
    Eigen::Vector2d t;
    ASSERT_TRUE(HasResult(leg.VirtualToJoint(pose, gen.Uniform(-1e3, 1e3), 1.0, &t)));
    ASSERT_TRUE(t.allFinite());
    double f = 0, tp = 0;
    if (leg.JointToVirtual(pose, t, &f, &tp) == FiveBarStatus::kOk) {
      ASSERT_TRUE(std::isfinite(f) && std::isfinite(tp));
    }
    JointVector back;
    if (HasResult(leg.Inverse(gen.Uniform(1e-6, 0.5), gen.Uniform(-4, 4), &back))) {
      ASSERT_TRUE(back.allFinite());
    }
  }
  EXPECT_GT(results, 2000);
}

TEST(FiveBarParams, InvalidParametersAreRejected) {
  FiveBarParams p = Params(0.075, 0.14, 0.14, 0.075, 0.08);
  p.geometry.l3_m = -0.1;
  try {
    const FiveBar leg(p);
    FAIL() << "accepted l3_m = -0.1";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("five_bar.l3_m = -0.1"), std::string::npos) << e.what();
  }
  p = Params(0.075, 0.14, 0.14, 0.075, 0.08);
  p.limits.phi1_max_rad = p.limits.phi1_min_rad;
  EXPECT_THROW(FiveBar{p}, common::ConfigError);
  p = Params(0.075, 0.14, 0.14, 0.075, 0.08);
  p.singular_sin_min = 0.0;
  EXPECT_THROW(FiveBar{p}, common::ConfigError);
}

TEST(FiveBarRealTime, EveryPerCallEntryPointAllocatesNothing) {
  const FiveBarConfig c = test::LoadPreset("config/rm_infantry.yaml");
  const FiveBar leg(c.params);
  FiveBarPose pose;
  Eigen::Vector2d t;
  JointVector q;
  double f = 0, tp = 0, sink = 0;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) {
    const JointVector qi(2.0 + 0.005 * i, 1.1 - 0.004 * i);
    if (HasResult(leg.Forward(qi, &pose))) sink += pose.leg_length_m;
    if (HasResult(leg.VirtualToJoint(pose, 50.0, 1.0, &t))) sink += t[0];
    if (leg.JointToVirtual(pose, t, &f, &tp) == FiveBarStatus::kOk) sink += f;
    if (HasResult(leg.Inverse(0.25, pi / 2, &q))) sink += q[0];
    sink += static_cast<double>(ToString(leg.Forward(JointVector(0.0, 0.0), &pose)).size());
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace wheelleg::kinematics
