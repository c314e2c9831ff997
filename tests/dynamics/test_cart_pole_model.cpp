#include <gtest/gtest.h>

#include "finite_difference.hpp"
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
  double worst_j = 0.0, worst_h = 0.0;
  for (int i = 0; i < 150; ++i) {
    Eigen::VectorXd z = gen.Uniform(Eigen::VectorXd::Constant(5, -2.0), Eigen::VectorXd::Constant(5, 2.0));
    const CartPoleState x = z.head<4>();
    const CartPoleInput u = z.tail<1>();
    CartPoleState f1, f2;
    model.Dynamics(x, u, &f1);
    model.Dynamics(-x, -u, &f2);
    EXPECT_LE((f1 + f2).norm(), 1e-12 * (1 + f1.norm()));
    Eigen::Matrix4d fx;
    Eigen::Matrix<double, 4, 1> fu;
    model.Jacobians(x, u, nullptr, &fx, &fu);
    auto eval = [&](const Eigen::VectorXd& zz) {
      CartPoleState out;
      model.Dynamics(zz.head<4>(), zz.tail<1>(), &out);
      return Eigen::VectorXd(out);
    };
    Eigen::MatrixXd jac(4, 5);
    jac << fx, fu;
    worst_j = std::max(worst_j, testing::MaxScaledError(jac, testing::CentralDifferenceJacobian(eval, z)));
    std::array<Eigen::Matrix<double, 5, 5>, 4> h;
    model.Hessians(x, u, &h);
    for (int r = 0; r < 4; ++r) {
      auto grad = [&](const Eigen::VectorXd& zz) {
        Eigen::Matrix4d gx;
        Eigen::Matrix<double, 4, 1> gu;
        model.Jacobians(zz.head<4>(), zz.tail<1>(), nullptr, &gx, &gu);
        Eigen::VectorXd g(5);
        g << gx.row(r).transpose(), gu.row(r);
        return g;
      };
      worst_h = std::max(worst_h, testing::MaxScaledError(h[r], testing::CentralDifferenceOfGradient(grad, z)));
    }
  }
  EXPECT_LE(worst_j, 1e-7);
  EXPECT_LE(worst_h, 1e-6);
}

}  // namespace
}  // namespace wheelleg::dynamics
