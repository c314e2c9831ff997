// The collocation NLP's own functions: sizes and sparsity (against the counts printed in
// shared/reference/mpc-solvers.md section 6), exact gradient, Jacobian and Lagrangian Hessian
// against central differences of the same functions, and hand-computed defects.
#include <gtest/gtest.h>

#include <set>
#include <utility>

#include "alloc_counter.hpp"
#include "finite_difference.hpp"
#include "mpc_test_support.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"

namespace wheelleg::mpc {
namespace {

using testing::CentralDifferenceJacobian;
using testing::MaxScaledError;
using testing::SampleGenerator;

TEST(Transcription, SizesMatchTheReferenceTable) {
  // mpc-solvers.md section 6: trapezoidal N = 20: n = 168, m = 120, nnz(J) = 1920, nnz(H) = 756;
  // N = 50: 408, 300, 4800, 1836.
  for (auto [n_int, n, m, nj, nh] : {std::array<int, 5>{20, 168, 120, 1920, 756},
                                     std::array<int, 5>{50, 408, 300, 4800, 1836}}) {
    Transcription t({n_int, 0.02, CollocationScheme::kTrapezoidal});
    EXPECT_EQ(t.num_variables(), n);
    EXPECT_EQ(t.num_constraints(), m);
    EXPECT_EQ(t.jacobian_nonzeros(), nj);
    EXPECT_EQ(t.hessian_nonzeros(), nh);
  }
  // Hermite-Simpson separated form, by hand: 2N+1 points of 8 variables, 12 rows per interval,
  // each row touching 3 points (24 columns), 36 lower-triangle entries per point.
  Transcription hs({20, 0.02, CollocationScheme::kHermiteSimpson});
  EXPECT_EQ(hs.num_variables(), 8 * 41);
  EXPECT_EQ(hs.num_constraints(), 240);
  EXPECT_EQ(hs.jacobian_nonzeros(), 240 * 24);
  EXPECT_EQ(hs.hessian_nonzeros(), 36 * 41);
}

TEST(Transcription, StructuresHaveNoDuplicatesAndHessianIsLowerTriangle) {
  for (auto scheme : {CollocationScheme::kTrapezoidal, CollocationScheme::kHermiteSimpson}) {
    Transcription t({5, 0.02, scheme});
    std::vector<int> r(t.jacobian_nonzeros()), c(t.jacobian_nonzeros());
    t.JacobianStructure(r.data(), c.data());
    std::set<std::pair<int, int>> seen;
    for (std::size_t i = 0; i < r.size(); ++i) {
      EXPECT_TRUE(seen.insert({r[i], c[i]}).second) << ToString(scheme);
      EXPECT_LT(r[i], t.num_constraints());
      EXPECT_LT(c[i], t.num_variables());
    }
    std::vector<int> hr(t.hessian_nonzeros()), hc(t.hessian_nonzeros());
    t.HessianStructure(hr.data(), hc.data());
    seen.clear();
    for (std::size_t i = 0; i < hr.size(); ++i) {
      EXPECT_GE(hr[i], hc[i]);
      EXPECT_TRUE(seen.insert({hr[i], hc[i]}).second);
    }
  }
}

TEST(Transcription, RejectsBadOptions) {
  EXPECT_THROW(Transcription({0, 0.02, CollocationScheme::kTrapezoidal}), std::invalid_argument);
  EXPECT_THROW(Transcription({10, 0.0, CollocationScheme::kTrapezoidal}), std::invalid_argument);
  EXPECT_THROW(Transcription({10, std::nan(""), CollocationScheme::kHermiteSimpson}),
               std::invalid_argument);
  EXPECT_THROW(Transcription({10, 0.02, CollocationScheme::kTrapezoidal, 0.03}),
               std::invalid_argument);
  EXPECT_THROW(Transcription({10, 0.02, CollocationScheme::kTrapezoidal, -1e-3}),
               std::invalid_argument);
}

TEST(Transcription, DefectsOfALinearModelByHand) {
  // f(x, u) = A x + B u with A = I (each state grows at rate 1), B = 0: with x_k = 1 and
  // x_{k+1} = 2 (h = 0.1) the trapezoidal defect is 2 - 1 - 0.05 (1 + 2) = 0.85.
  const LinearWheelLeg model(StateMatrix::Identity(), InputMatrix::Zero());
  Transcription t({1, 0.1, CollocationScheme::kTrapezoidal, 0.0});
  t.SetModel(&model);
  std::vector<double> w(16, 0.0);
  for (int i = 0; i < 6; ++i) {
    w[i] = 1.0;
    w[8 + i] = 2.0;
  }
  std::vector<double> c(6);
  t.Prepare(w.data());
  t.Constraints(w.data(), c.data());
  for (double v : c) EXPECT_NEAR(v, 0.85, 1e-15);
  // Hermite-Simpson with x_m = 1.5: collocation 2 - 1 - (0.1/6)(1 + 6 + 2) = 0.85;
  // interpolation 1.5 - 1.5 - (0.1/8)(1 - 2) = 0.0125.
  Transcription hs({1, 0.1, CollocationScheme::kHermiteSimpson, 0.0});
  hs.SetModel(&model);
  std::vector<double> w3(24, 0.0), c3(12);
  for (int i = 0; i < 6; ++i) {
    w3[i] = 1.0;
    w3[8 + i] = 1.5;
    w3[16 + i] = 2.0;
  }
  hs.Prepare(w3.data());
  hs.Constraints(w3.data(), c3.data());
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(c3[i], 0.85, 1e-15);
    EXPECT_NEAR(c3[6 + i], 0.0125, 1e-15);
  }
}

TEST(Transcription, GradedGridDoublesUpToTheLongestInterval) {
  // first 1 ms, longest 5 ms, N = 5: 1, 2, 4, 5, 5 ms; Hermite-Simpson midpoints halfway.
  Transcription t({5, 0.005, CollocationScheme::kHermiteSimpson, 0.001});
  const double expected[5] = {0.001, 0.002, 0.004, 0.005, 0.005};
  double time = 0.0;
  for (int k = 0; k < 5; ++k) {
    EXPECT_DOUBLE_EQ(t.IntervalLength(k), expected[k]);
    EXPECT_NEAR(t.PointTime(2 * k + 1), time + 0.5 * expected[k], 1e-15);
    time += expected[k];
    EXPECT_NEAR(t.PointTime(2 * k + 2), time, 1e-15);
  }
  EXPECT_NEAR(t.horizon_s(), 0.017, 1e-15);
  // Simpson weights sum to the horizon.
  double sum = 0.0;
  for (int j = 0; j < t.num_points(); ++j) sum += t.QuadratureWeight(j);
  EXPECT_NEAR(sum, 0.017, 1e-15);
}

class TranscriptionDerivatives : public ::testing::TestWithParam<CollocationScheme> {};

TEST_P(TranscriptionDerivatives, MatchCentralDifferencesAt50Samples) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  NonlinearWheelLeg nonlinear(model, 0.12);
  Transcription t({3, 0.03, GetParam()});
  t.SetModel(&nonlinear);
  StateMatrix p = StateMatrix::Identity();
  p(0, 4) = p(4, 0) = 0.3;  // a dense, symmetric terminal weight
  Eigen::Matrix2d r;
  r << 2.0, 0.0, 0.0, 0.5;
  t.SetWeights(robot.lqr.q_diag.asDiagonal(), r, p);
  for (int j = 0; j < t.num_points(); ++j) {
    State ref = State::Zero();
    ref(2) = 0.1 * j;
    ref(3) = 0.5;
    t.SetReference(j, ref);
  }
  const int n = t.num_variables();
  const int m = t.num_constraints();
  SampleGenerator gen(20260514);
  Eigen::VectorXd lo(n), hi(n);
  for (int j = 0; j < t.num_points(); ++j) {
    // theta, dtheta, x, dx, phi, dphi, T, Tp
    const double l[8] = {-0.6, -3, -1, -2, -0.5, -3, -2, -4};
    for (int i = 0; i < 8; ++i) {
      lo(8 * j + i) = l[i];
      hi(8 * j + i) = -l[i];
    }
  }
  double worst_grad = 0, worst_jac = 0, worst_hess = 0;
  for (int sample = 0; sample < 50; ++sample) {
    const Eigen::VectorXd w = gen.Uniform(lo, hi);
    const Eigen::VectorXd lambda =
        gen.Uniform(Eigen::VectorXd::Constant(m, -2.0), Eigen::VectorXd::Constant(m, 2.0));
    const double sigma = gen.Uniform(0.5, 2.0);
    auto objective = [&](const Eigen::VectorXd& v) {
      Eigen::VectorXd out(1);
      out(0) = t.Objective(v.data());
      return out;
    };
    auto constraints = [&](const Eigen::VectorXd& v) {
      Eigen::VectorXd c(m);
      t.Prepare(v.data());
      t.Constraints(v.data(), c.data());
      return c;
    };
    // Gradient of the Lagrangian from the analytic gradient and Jacobian.
    auto lagrangian_gradient = [&](const Eigen::VectorXd& v) {
      Eigen::VectorXd g(n);
      t.ObjectiveGradient(v.data(), g.data());
      t.Prepare(v.data());
      return Eigen::VectorXd(sigma * g + testing::DenseJacobian(t).transpose() * lambda);
    };
    Eigen::VectorXd grad(n);
    t.ObjectiveGradient(w.data(), grad.data());
    worst_grad = std::max(
        worst_grad, MaxScaledError(grad.transpose(), CentralDifferenceJacobian(objective, w)));
    const Eigen::MatrixXd jac_fd = CentralDifferenceJacobian(constraints, w);
    t.Prepare(w.data());  // the difference left the cache at a perturbed point
    worst_jac = std::max(worst_jac, MaxScaledError(testing::DenseJacobian(t), jac_fd));
    const Eigen::MatrixXd h_fd = CentralDifferenceJacobian(lagrangian_gradient, w);
    worst_hess = std::max(worst_hess, MaxScaledError(testing::DenseHessian(t, w, sigma, lambda),
                                                     0.5 * (h_fd + h_fd.transpose())));
  }
  EXPECT_LT(worst_grad, 1e-7);
  EXPECT_LT(worst_jac, 1e-7);
  EXPECT_LT(worst_hess, 1e-6);
  RecordProperty("worst_hessian_error", std::to_string(worst_hess));
}

INSTANTIATE_TEST_SUITE_P(BothSchemes, TranscriptionDerivatives,
                         ::testing::Values(CollocationScheme::kTrapezoidal,
                                           CollocationScheme::kHermiteSimpson));

TEST(Transcription, EvaluationAllocatesNothing) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  NonlinearWheelLeg nonlinear(model, 0.12);
  for (auto scheme : {CollocationScheme::kTrapezoidal, CollocationScheme::kHermiteSimpson}) {
    Transcription t({10, 0.02, scheme});
    t.SetModel(&nonlinear);
    std::vector<double> w(t.num_variables(), 0.01), g(t.num_variables()), c(t.num_constraints()),
        lambda(t.num_constraints(), 0.1), jv(t.jacobian_nonzeros()), hv(t.hessian_nonzeros()),
        lo(t.num_variables()), hi(t.num_variables());
    testing::AllocationScope scope;
    t.Bounds(lo.data(), hi.data());
    t.Prepare(w.data());
    const double f = t.Objective(w.data());
    t.ObjectiveGradient(w.data(), g.data());
    t.Constraints(w.data(), c.data());
    t.JacobianValues(jv.data());
    t.HessianValues(w.data(), 1.0, lambda.data(), hv.data());
    t.PointHessianValues(0, w.data(), 1.0, lambda.data(), hv.data());
    t.EnsurePrepared(w.data());
    const double defect = t.MaxDefect(w.data());
    EXPECT_EQ(scope.count(), 0u);
    EXPECT_TRUE(std::isfinite(f + defect));
  }
}

/// Counts the model's Jacobian evaluations (Prepare's work) and forwards to a real model.
class CountingModel final : public CollocationModel {
 public:
  explicit CountingModel(const CollocationModel* model) : model_(model) {}
  void Dynamics(const State& x, const Input& u, State* xdot) const override {
    model_->Dynamics(x, u, xdot);
  }
  void Jacobians(const State& x, const Input& u, State* xdot, StateMatrix* fx,
                 InputMatrix* fu) const override {
    ++jacobians;
    model_->Jacobians(x, u, xdot, fx, fu);
  }
  void WeightedHessian(const State& x, const Input& u, const State& weights,
                       ZMatrix* hessian) const override {
    model_->WeightedHessian(x, u, weights, hessian);
  }
  mutable int jacobians = 0;

 private:
  const CollocationModel* model_;
};

// EnsurePrepared re-evaluates the model only for a new point or after SetModel, and leaves the
// same cache as Prepare (the defects and Jacobian bit for bit).
TEST(Transcription, EnsurePreparedSkipsOnlyTheSamePointOfTheSameModel) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  const NonlinearWheelLeg short_legs(model, 0.1), long_legs(model, 0.16);
  CountingModel counted(&short_legs), other(&long_legs);
  Transcription t({6, 0.02, CollocationScheme::kTrapezoidal});
  const int points = t.num_points();
  std::vector<double> w(t.num_variables());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = 0.01 * static_cast<double>(i % 7) - 0.02;
  std::vector<double> c_prepare(t.num_constraints()), c_ensure(t.num_constraints());
  std::vector<double> j_prepare(t.jacobian_nonzeros()), j_ensure(t.jacobian_nonzeros());
  t.SetModel(&counted);
  t.EnsurePrepared(w.data());  // nothing cached yet
  EXPECT_EQ(counted.jacobians, points);
  t.Prepare(w.data());
  EXPECT_EQ(counted.jacobians, 2 * points);
  t.Constraints(w.data(), c_prepare.data());
  t.JacobianValues(j_prepare.data());
  t.EnsurePrepared(w.data());
  (void)t.MaxDefect(w.data());
  EXPECT_EQ(counted.jacobians, 2 * points) << "the same point was evaluated again";
  t.Constraints(w.data(), c_ensure.data());
  t.JacobianValues(j_ensure.data());
  EXPECT_EQ(c_ensure, c_prepare);
  EXPECT_EQ(j_ensure, j_prepare);
  std::vector<double> w2 = w;
  w2.back() += 1e-12;  // any change of the point re-evaluates
  t.EnsurePrepared(w2.data());
  EXPECT_EQ(counted.jacobians, 3 * points);
  // A new model at the same point: evaluated with the new model.
  t.SetModel(&other);
  t.EnsurePrepared(w2.data());
  EXPECT_EQ(other.jacobians, points);
  t.Constraints(w2.data(), c_ensure.data());
  Transcription fresh({6, 0.02, CollocationScheme::kTrapezoidal});
  fresh.SetModel(&long_legs);
  fresh.Prepare(w2.data());
  fresh.Constraints(w2.data(), c_prepare.data());
  EXPECT_EQ(c_ensure, c_prepare);
}

// PointHessianValues(j) writes exactly HessianValues' entries of point j and nothing else.
TEST(Transcription, PointHessianValuesAreTheBlockOfHessianValues) {
  const robot::RobotConfig robot = testing::DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  const NonlinearWheelLeg nonlinear(model, 0.12);
  for (auto scheme : {CollocationScheme::kTrapezoidal, CollocationScheme::kHermiteSimpson}) {
    Transcription t({5, 0.02, scheme});
    t.SetModel(&nonlinear);
    t.SetWeights(StateMatrix::Identity(), Eigen::Matrix2d::Identity(),
                 2.0 * StateMatrix::Identity());
    std::vector<double> w(t.num_variables()), lambda(t.num_constraints());
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = 0.03 * static_cast<double>(i % 5) - 0.05;
    for (std::size_t i = 0; i < lambda.size(); ++i) {
      lambda[i] = 0.2 * static_cast<double>(i % 3) - 0.1;
    }
    std::vector<double> all(t.hessian_nonzeros());
    t.HessianValues(w.data(), 0.7, lambda.data(), all.data());
    const int per_point = Transcription::kPointHessianNonzeros;
    ASSERT_EQ(per_point * t.num_points(), t.hessian_nonzeros());
    for (int j : {0, 1, t.num_points() - 1}) {
      std::vector<double> one(t.hessian_nonzeros(), -1234.5);
      t.PointHessianValues(j, w.data(), 0.7, lambda.data(), one.data());
      for (int e = 0; e < t.hessian_nonzeros(); ++e) {
        const bool in_block = e / per_point == j;
        EXPECT_EQ(one[e], in_block ? all[e] : -1234.5) << ToString(scheme) << " point " << j;
      }
    }
  }
}

}  // namespace
}  // namespace wheelleg::mpc
