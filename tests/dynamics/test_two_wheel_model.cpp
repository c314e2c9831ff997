#include <gtest/gtest.h>

#include "finite_difference.hpp"
#include "wheelleg/dynamics/two_wheel_model.hpp"

namespace wheelleg::dynamics {
namespace {

TEST(TwoWheelModel, LinearizationEqualsSeedClosedFormEntries) {
  const TwoWheelModel model(TwoWheelParams::Seed001());
  Eigen::Matrix<double, 6, 6> a;
  Eigen::Matrix<double, 6, 2> b;
  model.Linearize(&a, &b);
  const TwoWheelSeedEntries e = model.SeedEntries();
  EXPECT_NEAR(a(1, 2), e.a23, 1e-12 * std::abs(e.a23));
  EXPECT_NEAR(a(3, 2), e.a43, 1e-12 * std::abs(e.a43));
  EXPECT_NEAR(b(1, 0), e.b21, 1e-12 * std::abs(e.b21));
  EXPECT_NEAR(b(1, 1), e.b21, 1e-12 * std::abs(e.b21));
  EXPECT_NEAR(b(3, 0), e.b41, 1e-12 * std::abs(e.b41));
  EXPECT_NEAR(b(3, 1), e.b41, 1e-12 * std::abs(e.b41));
  EXPECT_NEAR(b(5, 0), e.b61, 1e-12 * std::abs(e.b61));   // seed 001: B61 < 0
  EXPECT_NEAR(b(5, 1), -e.b61, 1e-12 * std::abs(e.b61));  // B62 = -B61
  EXPECT_LT(b(5, 0), 0.0);
  // The only other non-zeros are the kinematic ones.
  Eigen::Matrix<double, 6, 6> structure = Eigen::Matrix<double, 6, 6>::Zero();
  structure(0, 1) = structure(2, 3) = structure(4, 5) = 1;
  structure(1, 2) = a(1, 2);
  structure(3, 2) = a(3, 2);
  EXPECT_EQ((a - structure).norm(), 0.0);
}

TEST(TwoWheelModel, HandComputedA23WithSeedScriptNumbers) {
  // Seed 001 section 2.1 script: R = 0.07625, l = 0.05, m = 1.482, M = 4.886, g = 9.8,
  // I = m R^2/2 = 0.004308..., Jy = M l^2/3 = 0.0040716..., 2I/R^2 = m = 1.482.
  // Q_eq = Jy M + (Jy + M l^2)(2m + m) = 0.019894 + (0.0040716 + 0.012215)(4.446) = 0.092303
  // A23 = -M^2 l^2 g / Q_eq = -(23.873 * 0.0025 * 9.8) / 0.092303 = -6.3366
  const TwoWheelModel model(TwoWheelParams::Seed001());
  Eigen::Matrix<double, 6, 6> a;
  Eigen::Matrix<double, 6, 2> b;
  model.Linearize(&a, &b);
  EXPECT_NEAR(a(1, 2), -6.3366, 5e-4);
}

TEST(TwoWheelModel, DecoupledSubsystems) {
  const TwoWheelModel model(TwoWheelParams::Seed001());
  Eigen::Matrix<double, 6, 6> a6;
  Eigen::Matrix<double, 6, 2> b6;
  model.Linearize(&a6, &b6);
  Eigen::Matrix4d a;
  Eigen::Matrix<double, 4, 1> b29, b30;
  model.BalanceSubsystem(false, &a, &b29);
  model.BalanceSubsystem(true, &a, &b30);
  EXPECT_EQ((a - a6.topLeftCorner<4, 4>()).norm(), 0.0);
  EXPECT_NEAR(b29(1), b6(1, 0), 1e-15);  // eq. (29): B_2 = B21 with T_bal = T_L + T_R
  EXPECT_NEAR(b30(1), 2 * b6(1, 0), 1e-15);  // eq. (30): 2 B_2 with T_L = T_R
  Eigen::Matrix2d as;
  Eigen::Matrix<double, 2, 1> bs;
  model.SteeringSubsystem(&as, &bs);
  EXPECT_EQ(as(0, 1), 1.0);
  EXPECT_NEAR(bs(1), -model.SeedEntries().b61, 1e-15);  // T_yaw > 0 turns left (phi up)
  EXPECT_GT(bs(1), 0.0);
}

TEST(TwoWheelModel, DerivativesAndSymmetry) {
  const TwoWheelModel model(TwoWheelParams::Seed001());
  testing::SampleGenerator gen(5);
  double worst_j = 0.0, worst_h = 0.0;
  for (int i = 0; i < 150; ++i) {
    Eigen::VectorXd z = gen.Uniform(Eigen::VectorXd::Constant(8, -1.5), Eigen::VectorXd::Constant(8, 1.5));
    const TwoWheelState x = z.head<6>();
    const TwoWheelInput u = z.tail<2>();
    TwoWheelState f1, f2;
    model.Dynamics(x, u, &f1);
    model.Dynamics(-x, -u, &f2);
    EXPECT_LE((f1 + f2).norm(), 1e-12 * (1 + f1.norm()));
    Eigen::Matrix<double, 6, 6> fx;
    Eigen::Matrix<double, 6, 2> fu;
    model.Jacobians(x, u, nullptr, &fx, &fu);
    auto eval = [&](const Eigen::VectorXd& zz) {
      TwoWheelState out;
      model.Dynamics(zz.head<6>(), zz.tail<2>(), &out);
      return Eigen::VectorXd(out);
    };
    Eigen::MatrixXd jac(6, 8);
    jac << fx, fu;
    worst_j = std::max(worst_j, testing::MaxScaledError(jac, testing::CentralDifferenceJacobian(eval, z)));
    std::array<Eigen::Matrix<double, 8, 8>, 6> h;
    model.Hessians(x, u, &h);
    for (int r = 0; r < 6; ++r) {
      auto grad = [&](const Eigen::VectorXd& zz) {
        Eigen::Matrix<double, 6, 6> gx;
        Eigen::Matrix<double, 6, 2> gu;
        model.Jacobians(zz.head<6>(), zz.tail<2>(), nullptr, &gx, &gu);
        Eigen::VectorXd g(8);
        g << gx.row(r).transpose(), gu.row(r).transpose();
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
