#include <gtest/gtest.h>

#include "model_derivative_check.hpp"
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
  EXPECT_NEAR(b29(1), b6(1, 0), 1e-15);      // eq. (29): B_2 = B21 with T_bal = T_L + T_R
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
  std::vector<Eigen::VectorXd> samples;
  for (int i = 0; i < 150; ++i) {
    samples.push_back(
        gen.Uniform(Eigen::VectorXd::Constant(8, -1.5), Eigen::VectorXd::Constant(8, 1.5)));
    TwoWheelState f1, f2;
    model.Dynamics(samples.back().head<6>(), samples.back().tail<2>(), &f1);
    model.Dynamics(-samples.back().head<6>(), -samples.back().tail<2>(), &f2);
    EXPECT_LE((f1 + f2).norm(), 1e-12 * (1 + f1.norm()));
  }
  const auto e = testing::CheckModelDerivatives<6, 2>(model, samples);
  EXPECT_LE(e.jacobian, 1e-7);
  EXPECT_LE(e.hessian, 1e-6);
  EXPECT_LE(e.asymmetry, 1e-12);
}

}  // namespace
}  // namespace wheelleg::dynamics
