#include <gtest/gtest.h>

#include <cmath>

#include "wheelleg/dynamics/cart_pole_model.hpp"
#include "wheelleg/lqr/riccati.hpp"

namespace wheelleg::lqr {
namespace {

using Eigen::MatrixXd;

MatrixXd M(std::initializer_list<std::initializer_list<double>> rows) {
  MatrixXd m(static_cast<Eigen::Index>(rows.size()),
             static_cast<Eigen::Index>(rows.begin()->size()));
  Eigen::Index i = 0;
  for (const auto& r : rows) {
    Eigen::Index j = 0;
    for (double v : r) m(i, j++) = v;
    ++i;
  }
  return m;
}

TEST(Care, CartPoleReproducesSeedMatlabOutput) {
  // Seed 001 section 1.3: K = lqr(A, B, diag([100 100 10 10]), 1) printed as
  // [-10.0000 -92.8749 -12.5438 -24.0854].
  const dynamics::CartPoleModel model(dynamics::CartPoleParams::Seed001());
  Eigen::Matrix4d a;
  Eigen::Matrix<double, 4, 1> b;
  model.SeedLinearization(&a, &b);
  const RiccatiResult r =
      SolveCare(a, b, Eigen::Vector4d(100, 100, 10, 10).asDiagonal().toDenseMatrix(),
                MatrixXd::Identity(1, 1));
  ASSERT_TRUE(r.ok()) << r.message;
  const double expected[4] = {-10.0000, -92.8749, -12.5438, -24.0854};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.K(0, i), expected[i], 0.5e-4) << "K(" << i << ")";
  EXPECT_LT(r.relative_residual, 1e-10);
}

TEST(Care, ScalarAndDoubleIntegratorByHand) {
  // dx = x + u, q = r = 1: 2P - P^2 + 1 = 0 -> P = 1 + sqrt(2) = K.
  RiccatiResult r = SolveCare(M({{1}}), M({{1}}), M({{1}}), M({{1}}));
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.P(0, 0), 1 + std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(r.closed_loop_eigenvalues[0].real(), -std::sqrt(2.0), 1e-12);
  // Double integrator, Q = I, R = 1: P = [[sqrt3, 1], [1, sqrt3]], K = [1, sqrt3]
  // (from the (1,1), (1,2), (2,2) entries of the CARE: p12^2 = 1, 2 p12 = p22^2 - 1, ...).
  r = SolveCare(M({{0, 1}, {0, 0}}), M({{0}, {1}}), MatrixXd::Identity(2, 2), M({{1}}));
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.P(0, 0), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(r.P(0, 1), 1.0, 1e-12);
  EXPECT_NEAR(r.P(1, 1), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(r.K(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(r.K(0, 1), std::sqrt(3.0), 1e-12);
}

TEST(Dare, ScalarByHand) {
  // x+ = 2x + u, q = r = 1: P = 4P/(1+P) + 1 -> P^2 - 4P - 1 = 0 -> P = 2 + sqrt(5),
  // K = 2P/(1+P).
  const RiccatiResult r = SolveDare(M({{2}}), M({{1}}), M({{1}}), M({{1}}));
  ASSERT_TRUE(r.ok()) << r.message;
  const double p = 2 + std::sqrt(5.0);
  EXPECT_NEAR(r.P(0, 0), p, 1e-12);
  EXPECT_NEAR(r.K(0, 0), 2 * p / (1 + p), 1e-12);
  EXPECT_LT(std::abs(r.closed_loop_eigenvalues[0]), 1.0);
}

TEST(Dare, ApproachesCareAsSampleTimeShrinks) {
  const dynamics::CartPoleModel model(dynamics::CartPoleParams::Seed001());
  Eigen::Matrix4d a;
  Eigen::Matrix<double, 4, 1> b;
  model.Linearize(&a, &b);
  const MatrixXd q = Eigen::Vector4d(100, 100, 10, 10).asDiagonal();
  const RiccatiResult c = SolveCare(a, b, q, MatrixXd::Identity(1, 1));
  double previous_error = INFINITY;
  for (double dt : {0.01, 0.001, 0.0001}) {
    MatrixXd ad, bd;
    DiscretizeZoh(a, b, dt, &ad, &bd);
    // The discrete cost sum x'Qx + u'Ru approximates (1/dt) * integral: scale Q, R by dt.
    const RiccatiResult d = SolveDare(ad, bd, q * dt, MatrixXd::Identity(1, 1) * dt);
    ASSERT_TRUE(d.ok()) << d.message;
    const double error = (d.K - c.K).norm() / c.K.norm();
    EXPECT_LT(error, previous_error);
    previous_error = error;
  }
  EXPECT_LT(previous_error, 1e-3);
}

TEST(Zoh, DoubleIntegratorByHand) {
  // e^{A dt} = [[1, dt], [0, 1]], Bd = [dt^2/2, dt].
  MatrixXd ad, bd;
  DiscretizeZoh(M({{0, 1}, {0, 0}}), M({{0}, {1}}), 0.1, &ad, &bd);
  EXPECT_NEAR(ad(0, 1), 0.1, 1e-15);
  EXPECT_NEAR(bd(0, 0), 0.005, 1e-15);
  EXPECT_NEAR(bd(1, 0), 0.1, 1e-15);
}

TEST(Riccati, BadInputsGiveClearStatus) {
  const MatrixXd a = M({{0, 1}, {0, 0}}), b = M({{0}, {1}}), q = MatrixXd::Identity(2, 2);
  const MatrixXd r = M({{1}});
  auto expect = [](const RiccatiResult& res, RiccatiStatus st, const std::string& text) {
    EXPECT_EQ(res.status, st);
    EXPECT_NE(res.message.find(text), std::string::npos) << res.message;
    EXPECT_EQ(res.K.size(), 0);
  };
  expect(SolveCare(a, b, q, M({{0}})), RiccatiStatus::kInvalidInput, "R is not positive definite");
  expect(SolveCare(a, b, M({{1, 0}, {0, -1}}), r), RiccatiStatus::kInvalidInput,
         "Q is not positive semidefinite");
  expect(SolveCare(a, b, M({{1, 2}, {0, 1}}), r), RiccatiStatus::kInvalidInput,
         "Q is not symmetric");
  expect(SolveCare(a, M({{0, 1}, {1, 0}, {0, 0}}), q, r), RiccatiStatus::kInvalidInput,
         "B must be 2xm");
  expect(SolveCare(M({{0, 1}}), b, q, r), RiccatiStatus::kInvalidInput, "A must be square");
  expect(SolveCare(a, b, q, M({{1, 0}, {0, 1}})), RiccatiStatus::kInvalidInput, "R must be 1x1");
  MatrixXd a_nan = a;
  a_nan(0, 0) = std::nan("");
  expect(SolveCare(a_nan, b, q, r), RiccatiStatus::kInvalidInput, "A has a NaN");
  expect(SolveDare(a_nan, b, q, r), RiccatiStatus::kInvalidInput, "A has a NaN");
  // Unstable mode (eigenvalue 1) that B cannot reach.
  expect(SolveCare(M({{1, 0}, {0, -1}}), b, q, r), RiccatiStatus::kNotStabilizable,
         "not stabilizable");
  expect(SolveDare(M({{1.5, 0}, {0, 0.5}}), b, q, r), RiccatiStatus::kNotStabilizable,
         "not stabilizable");
  // A stable uncontrollable mode is fine (stabilizable, not controllable).
  EXPECT_TRUE(SolveCare(M({{-1, 0}, {0, 1}}), b, q, r).ok());
}

}  // namespace
}  // namespace wheelleg::lqr
