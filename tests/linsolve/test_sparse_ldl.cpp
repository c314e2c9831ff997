// SparseLdlSolver against dense linear algebra (Eigen): solutions against a dense LU solve,
// inertia against the signs of Eigen::SelfAdjointEigenSolver's eigenvalues, on random KKT
// systems [H A'; A -delta I] (H indefinite); singular systems, bad input, allocations.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/linsolve/sparse_ldl.hpp"

namespace wheelleg::linsolve {
namespace {

struct Triplets {
  int n = 0;
  std::vector<int> rows, cols;
  std::vector<double> values;
  void Add(int r, int c, double v) {
    rows.push_back(r);
    cols.push_back(c);
    values.push_back(v);
  }
  // The symmetric matrix the triplets denote: (r, c) and (c, r) are one element, repeats sum.
  [[nodiscard]] Eigen::MatrixXd Dense() const {
    Eigen::MatrixXd k = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      k(rows[i], cols[i]) += values[i];
      if (rows[i] != cols[i]) k(cols[i], rows[i]) += values[i];
    }
    return k;
  }
};

// A random KKT matrix with nx primal rows and m <= nx constraint rows, in Ipopt's triplet style:
// H in the lower triangle (a few off-diagonals given in the upper one, a few diagonals split
// into two triplets), A as (nx + r, c) with A(r, r) != 0 (full row rank generically), and the
// diagonal -delta of every constraint row present even when delta = 0.
Triplets RandomKkt(std::mt19937* rng, int nx, int m, double delta) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), prob(0.0, 1.0);
  Triplets t;
  t.n = nx + m;
  for (int i = 0; i < nx; ++i) {
    // Indefinite: diagonal of either sign, magnitude in [0.5, 2].
    const double d = (prob(*rng) < 0.4 ? -1.0 : 1.0) * (0.5 + 1.5 * prob(*rng));
    if (prob(*rng) < 0.3) {
      t.Add(i, i, 0.25 * d);
      t.Add(i, i, 0.75 * d);
    } else {
      t.Add(i, i, d);
    }
    for (int j = 0; j < i; ++j) {
      if (prob(*rng) < 0.15) {
        if (prob(*rng) < 0.5) {
          t.Add(i, j, 0.4 * unit(*rng));
        } else {
          t.Add(j, i, 0.4 * unit(*rng));
        }
      }
    }
  }
  for (int r = 0; r < m; ++r) {
    t.Add(nx + r, r, 1.0 + prob(*rng));
    for (int c = 0; c < nx; ++c) {
      if (c != r && prob(*rng) < 0.2) t.Add(nx + r, c, unit(*rng));
    }
    t.Add(nx + r, nx + r, -delta);
  }
  return t;
}

int DenseNegativeEigenvalues(const Eigen::MatrixXd& k, double* min_abs_eigenvalue) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(k);
  int negative = 0;
  *min_abs_eigenvalue = eig.eigenvalues().cwiseAbs().minCoeff();
  for (int i = 0; i < k.rows(); ++i) negative += eig.eigenvalues()(i) < 0.0 ? 1 : 0;
  return negative;
}

struct RandomCase {
  LdlOrdering ordering;
  double delta;
};

class RandomKktTest : public ::testing::TestWithParam<RandomCase> {};

TEST_P(RandomKktTest, SolutionAndInertiaMatchDenseAlgebra) {
  const RandomCase param = GetParam();
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> nx_dist(1, 30);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int checked = 0, max_neg = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int nx = nx_dist(rng);
    const int m = std::uniform_int_distribution<int>(0, nx)(rng);
    const Triplets t = RandomKkt(&rng, nx, m, param.delta);
    const Eigen::MatrixXd k = t.Dense();
    double min_abs_eig = 0.0;
    const int negative = DenseNegativeEigenvalues(k, &min_abs_eig);
    // Dense reference conditioning: skip (and count) nearly singular draws.
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(k);
    const double cond = svd.singularValues()(0) / svd.singularValues()(k.rows() - 1);
    if (!(min_abs_eig > 1e-6) || cond > 1e8) continue;
    SparseLdlSolver solver;
    ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, param.ordering, nx), LdlStatus::kOk);
    const LdlFactorResult f = solver.Factor(t.values);
    ASSERT_EQ(f.status, LdlStatus::kOk) << "trial " << trial << " nx " << nx << " m " << m;
    EXPECT_EQ(f.negative_eigenvalues, negative) << "trial " << trial;
    EXPECT_EQ(f.positive_eigenvalues, t.n - negative) << "trial " << trial;
    Eigen::VectorXd b(t.n);
    for (int i = 0; i < t.n; ++i) b(i) = unit(rng);
    const Eigen::VectorXd x_dense = k.fullPivLu().solve(b);
    Eigen::VectorXd x = b;
    ASSERT_EQ(solver.Solve(std::span<double>(x.data(), x.size())), LdlStatus::kOk);
    // Forward-error bound of a backward-stable solve, with slack for the unpivoted LDL'.
    EXPECT_LE((x - x_dense).norm(), 1e-12 * cond * (1.0 + x_dense.norm())) << "trial " << trial;
    EXPECT_LE((k * x - b).norm(), 1e-9 * (k.norm() * x.norm() + b.norm())) << "trial " << trial;
    max_neg = std::max(max_neg, negative);
    ++checked;
  }
  EXPECT_GE(checked, 250);  // the skip above is for rare draws only
  EXPECT_GE(max_neg, 5);    // indefinite systems were exercised
}

INSTANTIATE_TEST_SUITE_P(Orderings, RandomKktTest,
                         ::testing::Values(RandomCase{LdlOrdering::kConstrainedCamd, 0.0},
                                           RandomCase{LdlOrdering::kConstrainedCamd, 1e-8},
                                           RandomCase{LdlOrdering::kConstrainedCamd, 0.1},
                                           RandomCase{LdlOrdering::kAmd, 0.5}));

TEST(SparseLdl, ConstrainedOrderingEliminatesPrimalRowsFirst) {
  std::mt19937 rng(7);
  const Triplets t = RandomKkt(&rng, 12, 7, 0.0);
  SparseLdlSolver solver;
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kConstrainedCamd, 12), LdlStatus::kOk);
  for (int k = 0; k < 12; ++k) EXPECT_LT(solver.perm()[k], 12) << "step " << k;
  for (int k = 12; k < t.n; ++k) EXPECT_GE(solver.perm()[k], 12) << "step " << k;
  // With delta = 0 every constraint row has a zero diagonal: factorable only in this order.
  EXPECT_TRUE(solver.Factor(t.values).ok());
}

TEST(SparseLdl, RefactorizesWithNewValuesOnTheSamePattern) {
  std::mt19937 rng(99);
  Triplets t = RandomKkt(&rng, 10, 4, 1e-8);
  SparseLdlSolver solver;
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kConstrainedCamd, 10), LdlStatus::kOk);
  for (int round = 0; round < 5; ++round) {
    for (double& v : t.values) v *= 1.0 + 0.1 * round;
    ASSERT_TRUE(solver.Factor(t.values).ok());
    Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(t.n, -1.0, 2.0);
    const Eigen::VectorXd expected = t.Dense().fullPivLu().solve(b);
    ASSERT_EQ(solver.Solve(std::span<double>(b.data(), b.size())), LdlStatus::kOk);
    EXPECT_LE((b - expected).norm(), 1e-10 * expected.norm());
  }
  EXPECT_EQ(solver.factorizations(), 5u);
}

// K = [I a' a'; a 0 0; a 0 0] with integer a: the second constraint duplicates the first, and
// the elimination is exact in floating point (hand calculation: after x, the constraint block
// is -|a|^2 [1 1; 1 1], whose second pivot is -|a|^2 + |a|^2 = 0 exactly).
TEST(SparseLdl, DuplicateConstraintIsReportedSingular) {
  Triplets t;
  t.n = 5;
  for (int i = 0; i < 3; ++i) t.Add(i, i, 1.0);
  const double a[3] = {1.0, 2.0, -1.0};
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) t.Add(3 + r, c, a[c]);
    t.Add(3 + r, 3 + r, 0.0);
  }
  double min_abs = 0.0;
  (void)DenseNegativeEigenvalues(t.Dense(), &min_abs);
  ASSERT_LT(min_abs, 1e-12);  // the dense reference agrees it is singular
  SparseLdlSolver solver;
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kConstrainedCamd, 3), LdlStatus::kOk);
  const LdlFactorResult f = solver.Factor(t.values);
  EXPECT_EQ(f.status, LdlStatus::kSingular);
  EXPECT_EQ(f.zero_pivot, 4);
  std::vector<double> rhs(5, 1.0);
  EXPECT_EQ(solver.Solve(rhs), LdlStatus::kNotFactored);
}

TEST(SparseLdl, EmptyRowIsSingularAndTinyPivotFollowsTheTolerance) {
  Triplets t;
  t.n = 3;
  t.Add(0, 0, 2.0);
  t.Add(1, 0, 1.0);
  t.Add(1, 1, 1e-12 + 0.5);  // pivot 2: 1e-12 + 0.5 - 1 * 1 / 2 = 1e-12 (to rounding)
  SparseLdlSolver solver;
  // Row 2 has no entry at all: a structural zero pivot.
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kAmd), LdlStatus::kOk);
  EXPECT_EQ(solver.Factor(t.values).status, LdlStatus::kSingular);
  t.Add(2, 2, -3.0);
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kAmd), LdlStatus::kOk);
  const LdlFactorResult exact = solver.Factor(t.values);
  ASSERT_TRUE(exact.ok());  // default: only exact zeros are singular
  EXPECT_EQ(exact.negative_eigenvalues, 1);
  EXPECT_NEAR(exact.min_abs_pivot, 1e-12, 1e-15);
  solver.set_options({.singular_pivot_tolerance = 1e-10});
  EXPECT_EQ(solver.Factor(t.values).status, LdlStatus::kSingular);
}

TEST(SparseLdl, NonFiniteValueIsReported) {
  Triplets t;
  t.n = 2;
  t.Add(0, 0, 1.0);
  t.Add(1, 0, std::numeric_limits<double>::quiet_NaN());
  t.Add(1, 1, 1.0);
  SparseLdlSolver solver;
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kAmd), LdlStatus::kOk);
  EXPECT_EQ(solver.Factor(t.values).status, LdlStatus::kNonFinite);
}

TEST(SparseLdl, BadInputIsRejectedAndChangesNothing) {
  Triplets t;
  t.n = 2;
  t.Add(0, 0, 4.0);
  t.Add(1, 0, 1.0);
  t.Add(1, 1, -2.0);
  SparseLdlSolver solver;
  std::vector<double> rhs = {1.0, 0.0};
  EXPECT_EQ(solver.Factor(t.values).status, LdlStatus::kNotAnalysed);
  EXPECT_EQ(solver.Solve(rhs), LdlStatus::kNotFactored);
  ASSERT_EQ(solver.Analyse(2, t.rows, t.cols, LdlOrdering::kAmd), LdlStatus::kOk);
  ASSERT_TRUE(solver.Factor(t.values).ok());
  const std::vector<int> short_cols = {0, 0};
  EXPECT_EQ(solver.Analyse(2, t.rows, short_cols, LdlOrdering::kAmd), LdlStatus::kSizeMismatch);
  EXPECT_EQ(solver.Analyse(0, t.rows, t.cols, LdlOrdering::kAmd), LdlStatus::kInvalidDimension);
  EXPECT_EQ(solver.Analyse(2, t.rows, t.cols, LdlOrdering::kConstrainedCamd, 3),
            LdlStatus::kInvalidDimension);
  const std::vector<int> bad_rows = {0, 2, 1};
  EXPECT_EQ(solver.Analyse(2, bad_rows, t.cols, LdlOrdering::kAmd), LdlStatus::kIndexOutOfRange);
  // 1-based: index 0 is out of range.
  EXPECT_EQ(solver.Analyse(2, t.rows, t.cols, LdlOrdering::kAmd, 0, 1),
            LdlStatus::kIndexOutOfRange);
  const std::vector<double> short_values = {1.0, 2.0};
  EXPECT_EQ(solver.Factor(short_values).status, LdlStatus::kSizeMismatch);
  std::vector<double> long_rhs = {1.0, 0.0, 0.0};
  EXPECT_EQ(solver.Solve(long_rhs), LdlStatus::kSizeMismatch);
  // The analysis and factor of before are intact: K x = (1, 0) -> x = (2, 1) / 9.
  ASSERT_EQ(solver.Solve(rhs), LdlStatus::kOk);
  EXPECT_NEAR(rhs[0], 2.0 / 9.0, 1e-15);
  EXPECT_NEAR(rhs[1], 1.0 / 9.0, 1e-15);
}

TEST(SparseLdl, OneBasedTripletsGiveTheSameFactor) {
  std::mt19937 rng(3);
  Triplets t = RandomKkt(&rng, 8, 3, 1e-8);
  std::vector<int> r1(t.rows), c1(t.cols);
  for (int& v : r1) ++v;
  for (int& v : c1) ++v;
  SparseLdlSolver zero_based, one_based;
  ASSERT_EQ(zero_based.Analyse(t.n, t.rows, t.cols, LdlOrdering::kConstrainedCamd, 8),
            LdlStatus::kOk);
  ASSERT_EQ(one_based.Analyse(t.n, r1, c1, LdlOrdering::kConstrainedCamd, 8, 1), LdlStatus::kOk);
  ASSERT_TRUE(zero_based.Factor(t.values).ok());
  ASSERT_TRUE(one_based.Factor(t.values).ok());
  std::vector<double> a(t.n, 1.0), b(t.n, 1.0);
  ASSERT_EQ(zero_based.Solve(a), LdlStatus::kOk);
  ASSERT_EQ(one_based.Solve(b), LdlStatus::kOk);
  for (int i = 0; i < t.n; ++i) EXPECT_DOUBLE_EQ(a[i], b[i]);
}

TEST(SparseLdl, TrailingDiagonalBlockOfAKktPattern) {
  std::mt19937 rng(11);
  const Triplets t = RandomKkt(&rng, 9, 4, 0.0);
  // The largest primal index with a later neighbour decides: at most nx.
  const int s = TrailingDiagonalBlockStart(t.n, t.rows, t.cols);
  EXPECT_LE(s, 9);
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    if (t.rows[k] != t.cols[k]) {
      EXPECT_LT(std::min(t.rows[k], t.cols[k]), s);
    }
  }
  // Hand example: [x0 x1 c] with c coupled to x1 only, x0-x1 coupled: s = 2.
  const std::vector<int> rows = {0, 1, 1, 2, 2}, cols = {0, 0, 1, 1, 2};
  EXPECT_EQ(TrailingDiagonalBlockStart(3, rows, cols), 2);
  const std::vector<int> diag = {0, 1, 2};
  EXPECT_EQ(TrailingDiagonalBlockStart(3, diag, diag), 0);
}

TEST(SparseLdl, FactorAndSolveAllocateNothingAfterAnalyse) {
  std::mt19937 rng(5);
  Triplets t = RandomKkt(&rng, 30, 12, 1e-8);
  SparseLdlSolver solver;
  ASSERT_EQ(solver.Analyse(t.n, t.rows, t.cols, LdlOrdering::kConstrainedCamd, 30), LdlStatus::kOk);
  std::vector<double> rhs(t.n, 1.0);
  ASSERT_TRUE(solver.Factor(t.values).ok());
  ASSERT_EQ(solver.Solve(rhs), LdlStatus::kOk);
  const testing::AllocationScope scope;
  for (int round = 0; round < 3; ++round) {
    const LdlFactorResult f = solver.Factor(t.values);
    ASSERT_TRUE(f.ok());
    ASSERT_EQ(solver.Solve(rhs), LdlStatus::kOk);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::linsolve
