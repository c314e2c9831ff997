// The planner's planar jump model: reduction to dynamics::WheelLegModel at fixed leg length,
// exact derivatives against central differences (the shared helper), momentum balance in flight
// (the CoM falls at g whatever the inputs), and the standing weight on the ground.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "finite_difference.hpp"
#include "wheelleg/planner/planar_model.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::planner {
namespace {

using testing::SampleGenerator;

std::vector<robot::RobotConfig> Presets() {
  return {robot::LoadRobotConfig("config/dm_balance.yaml"),
          robot::LoadRobotConfig("config/rm_infantry.yaml")};
}

PlanarState RandomState(SampleGenerator* gen, const dynamics::WheelLegParams& p) {
  PlanarState s;
  s << gen->Uniform(-1, 1), p.wheel_radius_m, gen->Uniform(-0.6, 0.6),
      gen->Uniform(p.leg_length_min_m, p.leg_length_max_m), gen->Uniform(-0.5, 0.5),
      gen->Uniform(-2, 2), 0.0, gen->Uniform(-3, 3), gen->Uniform(-1, 1), gen->Uniform(-3, 3);
  return s;
}

// At fixed leg length (dL0 = 0, F such that ddL0 = 0) the stance accelerations of theta, x and
// phi are those of the seed's wheel-leg model (dynamics/), at 200 random states and inputs.
TEST(PlanarModel, ReducesToTheWheelLegModelAtFixedLegLength) {
  SampleGenerator gen(11);
  for (const auto& robot : Presets()) {
    const dynamics::WheelLegModel reference(robot.dynamics);
    const PlanarModel model(robot.dynamics);
    double worst = 0.0;
    for (int i = 0; i < 200; ++i) {
      PlanarState s = RandomState(&gen, robot.dynamics);
      s(PlanarIndex::kLegLengthDot) = 0.0;
      const double t = gen.Uniform(-5, 5), tp = gen.Uniform(-10, 10);
      const double f = model.FixedLengthLegForce(s, t, tp);
      PlanarState sdot;
      model.Dynamics(Phase::kStance, s, PlanarInput(t, tp, f), &sdot);
      EXPECT_NEAR(sdot(PlanarIndex::kLegLengthDot), 0.0, 1e-9);
      dynamics::WheelLegState x;
      x << s(PlanarIndex::kTheta), s(PlanarIndex::kThetaDot), s(PlanarIndex::kX),
          s(PlanarIndex::kXDot), s(PlanarIndex::kPhi), s(PlanarIndex::kPhiDot);
      dynamics::WheelLegState xdot;
      reference.Dynamics(x, dynamics::WheelLegInput(t, tp), s(PlanarIndex::kLegLength), &xdot);
      const std::array<std::pair<double, double>, 3> pairs = {
          std::pair{sdot(PlanarIndex::kThetaDot), xdot(1)},
          std::pair{sdot(PlanarIndex::kXDot), xdot(3)},
          std::pair{sdot(PlanarIndex::kPhiDot), xdot(5)}};
      for (const auto& [a, b] : pairs) {
        const double e = std::abs(a - b) / std::max(1.0, std::abs(b));
        worst = std::max(worst, e);
        EXPECT_LE(e, 1e-12) << robot.name << " sample " << i << ": " << a << " vs " << b;
      }
    }
    std::printf("%s: worst scaled acceleration difference %.2e\n", robot.name.c_str(), worst);
  }
}

// Standing still upright at the fixed-length leg force: no acceleration and the ground carries
// the whole weight (hand calculation: Fn = (mw + mp + M) g, Ft = 0).
TEST(PlanarModel, StandingUprightTheGroundCarriesTheWeight) {
  for (const auto& robot : Presets()) {
    const PlanarModel model(robot.dynamics);
    PlanarState s = PlanarState::Zero();
    s(PlanarIndex::kZ) = robot.dynamics.wheel_radius_m;
    s(PlanarIndex::kLegLength) =
        0.5 * (robot.dynamics.leg_length_min_m + robot.dynamics.leg_length_max_m);
    const double f = model.FixedLengthLegForce(s, 0.0, 0.0);
    const PlanarInput u(0.0, 0.0, f);
    PlanarState sdot;
    model.Dynamics(Phase::kStance, s, u, &sdot);
    EXPECT_LT(sdot.cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::Vector2d fc = model.ContactForces(Phase::kStance, s, u);
    const dynamics::WheelLegParams& p = robot.dynamics;
    EXPECT_NEAR(fc(0), (p.wheel_mass_kg + p.leg_mass_kg + p.body_mass_kg) * p.gravity_mps2, 1e-9);
    EXPECT_NEAR(fc(1), 0.0, 1e-12);
    // The leg carries the body and the upper part of the leg: (M + (1 - ratio) mp) g.
    EXPECT_NEAR(f, (p.body_mass_kg + (1.0 - p.leg_com_ratio) * p.leg_mass_kg) * p.gravity_mps2,
                1e-9);
  }
}

// In flight only gravity acts on the robot: the CoM accelerates at (0, -g) for any state and
// input (differences of the CoM velocity along the flow, step 1e-6).
TEST(PlanarModel, FlightCenterOfMassIsBallistic) {
  SampleGenerator gen(12);
  for (const auto& robot : Presets()) {
    const PlanarModel model(robot.dynamics);
    for (int i = 0; i < 100; ++i) {
      PlanarState s = RandomState(&gen, robot.dynamics);
      s(PlanarIndex::kZDot) = gen.Uniform(-2, 2);
      const PlanarInput u(gen.Uniform(-5, 5), gen.Uniform(-10, 10), gen.Uniform(-200, 200));
      PlanarState f;
      model.Dynamics(Phase::kFlight, s, u, &f);
      const double eps = 1e-6;
      const Eigen::Vector4d a =
          (model.CenterOfMass(s + eps * f) - model.CenterOfMass(s - eps * f)) / (2 * eps);
      EXPECT_NEAR(a(2), 0.0, 1e-5) << i;
      EXPECT_NEAR(a(3), -robot.dynamics.gravity_mps2, 1e-5) << i;
    }
  }
}

// In flight (T = 0, the wheel spin decoupled) the robot is a free system under gravity: along
// RK4 of the flight dynamics with arbitrary time-varying hip torque and leg force, the CoM
// follows the parabola of its initial state and the angular momentum about the CoM of
// FlightInvariants stays constant (Noether; the model's equations and the momentum formula are
// written independently, so a sign or inertia error in either shows). 0.3 s, 3000 steps.
TEST(PlanarModel, FlightConservesTheCentroidalMomentum) {
  SampleGenerator gen(14);
  for (const auto& robot : Presets()) {
    const PlanarModel model(robot.dynamics);
    const double g = robot.dynamics.gravity_mps2;
    double worst_h = 0.0, worst_c = 0.0, scale_h = 0.0;
    int total_steps = 0;
    for (int i = 0; i < 20; ++i) {
      PlanarState s = RandomState(&gen, robot.dynamics);
      s(PlanarIndex::kZDot) = gen.Uniform(-2, 2);
      // Hip torque and leg force of the order of the robot's weight (both presets stay in a
      // sensible pose range for most samples; the integration stops if the leg leaves it).
      const double mg = model.params().total_mass_kg() * g;
      const double a1 = gen.Uniform(-0.02, 0.02) * mg, a2 = gen.Uniform(-0.3, 0.3) * mg;
      const double w1 = gen.Uniform(5, 20);
      auto u_at = [&](double t) {
        return PlanarInput(0.0, a1 * std::sin(w1 * t), a2 * std::cos(w1 * t));
      };
      std::array<double, 5> v0{}, v{};
      model.FlightInvariants(s.data(), v0.data(), nullptr);
      const double dt = 1e-4;
      const double l_lo = 0.5 * robot.dynamics.leg_length_min_m;
      const double l_hi = 1.5 * robot.dynamics.leg_length_max_m;
      int steps = 0;
      for (; steps < 3000; ++steps) {
        if (s(PlanarIndex::kLegLength) < l_lo || s(PlanarIndex::kLegLength) > l_hi) break;
        const double t = steps * dt;
        PlanarState k1, k2, k3, k4;
        model.Dynamics(Phase::kFlight, s, u_at(t), &k1);
        model.Dynamics(Phase::kFlight, s + 0.5 * dt * k1, u_at(t + 0.5 * dt), &k2);
        model.Dynamics(Phase::kFlight, s + 0.5 * dt * k2, u_at(t + 0.5 * dt), &k3);
        model.Dynamics(Phase::kFlight, s + dt * k3, u_at(t + dt), &k4);
        s += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      }
      total_steps += steps;
      const double t = steps * dt;
      model.FlightInvariants(s.data(), v.data(), nullptr);
      worst_c = std::max({worst_c, std::abs(v[0] - (v0[0] + v0[2] * t)),
                          std::abs(v[1] - (v0[1] + v0[3] * t - 0.5 * g * t * t)),
                          std::abs(v[2] - v0[2]), std::abs(v[3] - (v0[3] - g * t))});
      worst_h = std::max(worst_h, std::abs(v[4] - v0[4]));
      scale_h = std::max(scale_h, std::abs(v0[4]));
    }
    EXPECT_LT(worst_c, 1e-9);
    EXPECT_LT(worst_h, 1e-9 * std::max(1.0, scale_h));
    EXPECT_GT(scale_h, 1e-2);               // the samples do carry angular momentum
    EXPECT_GT(total_steps, 20 * 3000 / 2);  // and most run the whole 0.3 s
    std::printf("flight invariants: CoM %.1e, angular momentum %.1e (of %.2f kg m^2/s)\n", worst_c,
                worst_h, scale_h);
  }
}

// The flight invariants' Jacobian and weighted Hessian against central differences.
TEST(PlanarModel, FlightInvariantDerivativesMatchCentralDifferences) {
  SampleGenerator gen(15);
  const auto robot = Presets()[1];
  const PlanarModel model(robot.dynamics);
  double worst_j = 0.0, worst_h = 0.0;
  for (int i = 0; i < 100; ++i) {
    Eigen::VectorXd s = RandomState(&gen, robot.dynamics);
    s(PlanarIndex::kZDot) = gen.Uniform(-1, 1);
    Eigen::VectorXd w(5);
    for (int r = 0; r < 5; ++r) w(r) = gen.Uniform(-1, 1);
    auto f = [&](const Eigen::VectorXd& v) {
      Eigen::VectorXd out(5);
      model.FlightInvariants(v.data(), out.data(), nullptr);
      return out;
    };
    Eigen::Matrix<double, 5, kNs, Eigen::RowMajor> jac;
    Eigen::VectorXd out(5);
    model.FlightInvariants(s.data(), out.data(), jac.data());
    worst_j =
        std::max(worst_j, testing::MaxScaledError(jac, testing::CentralDifferenceJacobian(f, s)));
    auto grad = [&](const Eigen::VectorXd& v) {
      Eigen::Matrix<double, 5, kNs, Eigen::RowMajor> j;
      Eigen::VectorXd o(5);
      model.FlightInvariants(v.data(), o.data(), j.data());
      return Eigen::VectorXd(j.transpose() * w);
    };
    Eigen::Matrix<double, kNs, kNs, Eigen::RowMajor> h;
    model.FlightInvariantsHessian(s.data(), w.data(), h.data());
    worst_h = std::max(worst_h,
                       testing::MaxScaledError(h, testing::CentralDifferenceOfGradient(grad, s)));
  }
  EXPECT_LT(worst_j, 1e-6);
  EXPECT_LT(worst_h, 1e-5);
}

// Jacobian and weighted Hessian of [sdot; Fn; Ft] and the apex height's gradient and Hessian,
// against central differences (cbrt(eps) steps), 100 samples per phase.
TEST(PlanarModel, DerivativesMatchCentralDifferences) {
  SampleGenerator gen(13);
  const auto robot = Presets()[1];
  const PlanarModel model(robot.dynamics);
  double worst_j = 0.0, worst_h = 0.0, worst_a = 0.0;
  for (Phase phase : {Phase::kStance, Phase::kFlight}) {
    for (int i = 0; i < 100; ++i) {
      Eigen::VectorXd z(kNzp);
      z.head<kNs>() = RandomState(&gen, robot.dynamics);
      z(PlanarIndex::kZDot) = gen.Uniform(-1, 1);
      z.tail<kNi>() << gen.Uniform(-5, 5), gen.Uniform(-10, 10), gen.Uniform(-200, 200);
      Eigen::VectorXd w(12);
      for (int r = 0; r < 12; ++r) w(r) = gen.Uniform(-1, 1);
      auto f = [&](const Eigen::VectorXd& v) {
        Eigen::VectorXd out(12);
        model.Derivatives(phase, v.data(), out.data(), nullptr);
        return out;
      };
      Eigen::Matrix<double, 12, kNzp, Eigen::RowMajor> jac;
      Eigen::VectorXd out(12);
      model.Derivatives(phase, z.data(), out.data(), jac.data());
      worst_j =
          std::max(worst_j, testing::MaxScaledError(jac, testing::CentralDifferenceJacobian(f, z)));
      auto grad = [&](const Eigen::VectorXd& v) {
        Eigen::Matrix<double, 12, kNzp, Eigen::RowMajor> j;
        Eigen::VectorXd o(12);
        model.Derivatives(phase, v.data(), o.data(), j.data());
        return Eigen::VectorXd(j.transpose() * w);
      };
      Eigen::Matrix<double, kNzp, kNzp, Eigen::RowMajor> h;
      model.WeightedHessian(phase, z.data(), w.data(), h.data());
      worst_h = std::max(worst_h,
                         testing::MaxScaledError(h, testing::CentralDifferenceOfGradient(grad, z)));
      const Eigen::VectorXd s = z.head<kNs>();
      Eigen::VectorXd ga(kNs);
      Eigen::Matrix<double, kNs, kNs, Eigen::RowMajor> ha;
      model.ApexHeight(s.data(), ga.data(), ha.data());
      auto apex = [&](const Eigen::VectorXd& v) {
        Eigen::VectorXd a(1);
        a(0) = model.ApexHeight(v.data(), nullptr, nullptr);
        return a;
      };
      auto apex_grad = [&](const Eigen::VectorXd& v) {
        Eigen::VectorXd g(kNs);
        model.ApexHeight(v.data(), g.data(), nullptr);
        return g;
      };
      worst_a = std::max(worst_a, testing::MaxScaledError(
                                      ga.transpose(), testing::CentralDifferenceJacobian(apex, s)));
      worst_a = std::max(
          worst_a, testing::MaxScaledError(ha, testing::CentralDifferenceOfGradient(apex_grad, s)));
    }
  }
  EXPECT_LT(worst_j, 1e-6);
  EXPECT_LT(worst_h, 1e-5);
  EXPECT_LT(worst_a, 1e-6);
  std::printf("worst scaled errors: Jacobian %.2e, Hessian %.2e, apex %.2e\n", worst_j, worst_h,
              worst_a);
}

}  // namespace
}  // namespace wheelleg::planner
