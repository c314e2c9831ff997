// The runtime's behaviour near the hip joints' angle limits (runtime/joint_stop.hpp): the torque
// toward a stop faded linearly in the last band (hand-computed factors), the leg-length
// reference kept inside the limits at the measured leg angle (the DM-balanceV1 leg, symmetric
// vertical pose, against the hand formula of docs/kinematics.md section 8), zero allocations.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "alloc_counter.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
#include "wheelleg/runtime/joint_stop.hpp"

namespace wheelleg::runtime {
namespace {

using std::numbers::pi;

// The presets' limits (config/*.yaml): phi1 in [1.40, 3.70], phi4 in [pi - 3.70, pi - 1.40].
constexpr kinematics::JointLimits kLimits{1.40, 3.70, -0.558407346, 1.741592654};

TEST(JointStop, TorqueTowardAStopIsFadedInTheBandAndZeroBeyond) {
  struct Case {
    double phi1, phi4, tau1, tau4, want1, want4;
    bool limited;
  };
  const Case cases[] = {
      // Mid-range: untouched.
      {2.5, 0.6, 2.0, -1.5, 2.0, -1.5, false},
      // phi1 0.05 rad below its max (half the 0.1 rad band): + torque halved, - untouched.
      {3.65, 0.6, 2.0, 1.0, 1.0, 1.0, true},
      {3.65, 0.6, -2.0, 1.0, -2.0, 1.0, false},
      // phi1 0.02 rad above its min: - torque times 0.2 (up to rounding), + untouched.
      {1.42, 0.6, -2.0, 0.5, -0.4, 0.5, true},
      // phi4 0.03 rad above its min, pushed down: times 0.3; phi1 beyond its max, pushed up: 0.
      {3.75, -0.528407346, 1.0, -1.0, 0.0, -0.3, true},
      // Beyond the max but pushed back: untouched (the leg may always be driven away).
      {3.75, 1.80, -1.0, -1.0, -1.0, -1.0, false},
      // Exactly at the band's edge (0.1 rad from the stop): factor 1.
      {3.60, 0.6, 2.0, 0.0, 2.0, 0.0, false},
  };
  for (const Case& c : cases) {
    double t1 = c.tau1;
    double t4 = c.tau4;
    const bool limited = LimitTorqueTowardStops(kLimits, 0.1, c.phi1, c.phi4, &t1, &t4);
    EXPECT_NEAR(t1, c.want1, 1e-9) << c.phi1 << " " << c.phi4;
    EXPECT_NEAR(t4, c.want4, 1e-9) << c.phi1 << " " << c.phi4;
    EXPECT_EQ(limited, c.limited) << c.phi1 << " " << c.phi4;
  }
  // A non-finite angle or no band: unchanged.
  double t1 = 2.0;
  double t4 = 2.0;
  EXPECT_FALSE(LimitTorqueTowardStops(kLimits, 0.1, std::nan(""), 3.0, &t1, &t4));
  EXPECT_FALSE(LimitTorqueTowardStops(kLimits, 0.0, 3.69, 1.74, &t1, &t4));
  EXPECT_EQ(t1, 2.0);
  EXPECT_EQ(t4, 2.0);
}

kinematics::FiveBar DmLeg() {
  kinematics::FiveBarParams p;
  p.geometry = {0.075, 0.14, 0.14, 0.075, 0.08};  // config/dm_balance.yaml
  p.assembly_mode = kinematics::AssemblyMode::kKneesOut;
  p.limits = kLimits;
  p.joint_torque_max_nm = 3.0;
  return kinematics::FiveBar(p);
}

// Hand formula (docs/kinematics.md section 8): the symmetric vertical leg at phi1 = a has
// L0(a) = l1 sin a + sqrt(l2^2 - (l5/2 - l1 cos a)^2); its shortest length inside the limits is
// L0(3.70) = 0.0544190 m.
double SymmetricLength(double a) {
  const double dx = 0.04 - 0.075 * std::cos(a);
  return 0.075 * std::sin(a) + std::sqrt(0.14 * 0.14 - dx * dx);
}

TEST(JointStop, LegLengthReferenceStaysInsideTheJointLimits) {
  const kinematics::FiveBar leg = DmLeg();
  const double vertical = pi / 2.0;
  const double shortest = SymmetricLength(3.70);
  EXPECT_NEAR(shortest, 0.0544190, 1e-7);
  // Inside: the reference itself, bit for bit.
  EXPECT_EQ(LegLengthWithinJointLimits(leg, vertical, 0.12, 0.10), 0.10);
  // Below the shortest: moved up to the limit (from the inside), within 1e-9 m.
  const double r = LegLengthWithinJointLimits(leg, vertical, 0.12, 0.045);
  EXPECT_NEAR(r, shortest, 1e-9);
  EXPECT_GE(r, shortest - 1e-12);
  // Above the longest vertical length inside the limits, L0(1.40) = 0.21123 m.
  EXPECT_NEAR(LegLengthWithinJointLimits(leg, vertical, 0.12, 0.25), SymmetricLength(1.40), 1e-9);
  // Leg swung back by theta = 0.5 rad: the 0.088 m of control.leg_length_range_m is outside
  // (phi1 would be 3.93 rad, docs/robots.md); the result is where phi1 reaches 3.70.
  const double phi0 = vertical + 0.5;
  const double r2 = LegLengthWithinJointLimits(leg, phi0, 0.12, 0.088);
  EXPECT_GT(r2, 0.088);
  EXPECT_LT(r2, 0.12);
  kinematics::JointVector q;
  EXPECT_EQ(leg.Inverse(r2, phi0, &q), kinematics::FiveBarStatus::kOk);
  EXPECT_NEAR(q[0], 3.70, 1e-7);
  // The measured length itself outside: held there.
  EXPECT_EQ(LegLengthWithinJointLimits(leg, vertical, 0.05, 0.04), 0.05);
  // Non-finite: the measured length (if finite).
  EXPECT_EQ(LegLengthWithinJointLimits(leg, std::nan(""), 0.12, 0.10), 0.12);
  EXPECT_EQ(LegLengthWithinJointLimits(leg, vertical, std::nan(""), 0.10), 0.10);
}

TEST(JointStop, AllocatesNothing) {
  const kinematics::FiveBar leg = DmLeg();
  double t1 = 1.0;
  double t4 = -1.0;
  testing::AllocationScope scope;
  const bool a = LimitTorqueTowardStops(kLimits, 0.1, 3.65, -0.5, &t1, &t4);
  const double r = LegLengthWithinJointLimits(leg, pi / 2.0 + 0.5, 0.12, 0.088);
  EXPECT_EQ(scope.count(), 0U);
  EXPECT_TRUE(a);
  EXPECT_GT(r, 0.088);
}

}  // namespace
}  // namespace wheelleg::runtime
