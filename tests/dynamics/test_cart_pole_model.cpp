#include <gtest/gtest.h>

#include "model_derivative_check.hpp"
#include "wheelleg/dynamics/cart_pole_model.hpp"

namespace wheelleg::dynamics {
namespace {

TEST(CartPoleModel, LinearizationEqualsSeedClosedForm) {
  const CartPoleModel model(CartPoleParams::Seed001());
  Eigen::Matrix4d a, a_seed;
  Eigen::Matrix<double, 4, 1> b, b_seed;
  model.Linearize(&a, &b);
  model.SeedLinearization(&a_seed, &b_seed);
  EXPECT_LE((a - a_seed).norm(), 1e-12);
  EXPECT_LE((b - b_seed).norm(), 1e-12);
  // Hand check of (1.2.11) with M = 2, m = 0.1, l = 0.5, g = 9.81:
  // A32 = -3*0.1*9.81/8.1 = -0.363333..., A42 = 3*2.1*9.81/(8.1*0.5) = 15.26,
  // B3 = 4/8.1 = 0.493827..., B4 = -3/(8.1*0.5) = -0.740740...
  EXPECT_NEAR(a(2, 1), -0.3633333333333333, 1e-12);
  EXPECT_NEAR(a(3, 1), 15.26, 1e-12);
  EXPECT_NEAR(b(2), 0.4938271604938271, 1e-12);
  EXPECT_NEAR(b(3), -0.7407407407407407, 1e-12);
}

TEST(CartPoleModel, EquilibriumSymmetryAndDerivatives) {
  const CartPoleModel model(CartPoleParams::Seed001());
  CartPoleState f;
  model.Dynamics(CartPoleState::Zero(), CartPoleInput::Zero(), &f);
  EXPECT_EQ(f.norm(), 0.0);
  testing::SampleGenerator gen(3);
  std::vector<Eigen::VectorXd> samples;
  for (int i = 0; i < 150; ++i) {
    samples.push_back(
        gen.Uniform(Eigen::VectorXd::Constant(5, -2.0), Eigen::VectorXd::Constant(5, 2.0)));
    CartPoleState f1, f2;
    model.Dynamics(samples.back().head<4>(), samples.back().tail<1>(), &f1);
    model.Dynamics(-samples.back().head<4>(), -samples.back().tail<1>(), &f2);
    EXPECT_LE((f1 + f2).norm(), 1e-12 * (1 + f1.norm()));
  }
  const auto e = testing::CheckModelDerivatives<4, 1>(model, samples);
  EXPECT_LE(e.jacobian, 1e-7);
  EXPECT_LE(e.hessian, 1e-6);
  EXPECT_LE(e.asymmetry, 1e-12);
}

}  // namespace
}  // namespace wheelleg::dynamics
