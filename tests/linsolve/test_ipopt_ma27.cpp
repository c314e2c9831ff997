// The MA27-contract routines: driven directly with Ipopt 3.11.9's calling sequence
// (IpMa27TSolverInterface.cpp: ma27id, ma27ad with LIW = 2 (2 NZ + 3 N + 1), IW / A sized from
// INFO(6) / INFO(5), ma27bd, ma27cd per right-hand side; re-calls on IFLAG -3 / -4), then inside
// Ipopt on the project's MPC against MUMPS: the reference is Ipopt + MUMPS itself.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/linsolve/ipopt_linear_solver.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/mpc/closed_loop.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"
#include "wheelleg/mpc/transcription.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::linsolve {
namespace {

// A 1-based triplet KKT matrix in Ipopt's layout: primal rows first, constraint rows last.
struct Kkt {
  int n = 0;
  std::vector<int> irn, icn;
  std::vector<double> a;
  void Add(int r, int c, double v) {
    irn.push_back(r + 1);
    icn.push_back(c + 1);
    a.push_back(v);
  }
  [[nodiscard]] Eigen::MatrixXd Dense() const {
    Eigen::MatrixXd k = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t i = 0; i < a.size(); ++i) {
      k(irn[i] - 1, icn[i] - 1) += a[i];
      if (irn[i] != icn[i]) k(icn[i] - 1, irn[i] - 1) += a[i];
    }
    return k;
  }
};

Kkt RandomKkt(std::mt19937* rng, int nx, int m, double delta) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), prob(0.0, 1.0);
  Kkt k;
  k.n = nx + m;
  for (int i = 0; i < nx; ++i) {
    k.Add(i, i, (prob(*rng) < 0.4 ? -1.0 : 1.0) * (0.5 + prob(*rng)));
    k.Add(i, i, 0.1);  // a second diagonal term (Ipopt adds D_x + delta_x separately)
    for (int j = 0; j < i; ++j) {
      if (prob(*rng) < 0.2) k.Add(i, j, 0.3 * unit(*rng));
    }
  }
  for (int r = 0; r < m; ++r) {
    k.Add(nx + r, r, 1.0 + prob(*rng));
    for (int c = 0; c < nx; ++c) {
      if (c != r && prob(*rng) < 0.2) k.Add(nx + r, c, unit(*rng));
    }
    k.Add(nx + r, nx + r, -delta);
  }
  return k;
}

// Ipopt's MA27 interface, reduced to its calls (same sizes and re-call rule).
struct Ma27Caller {
  int icntl[30] = {};
  double cntl[5] = {};
  int n = 0, nz = 0, nsteps = 0, maxfrt = 0, liw = 0, la = 0;
  std::vector<int> iw, ikeep;
  std::vector<double> a;
  int info[20] = {};
  int recalls = 0;
  double pivtol = 1e-8;  // CNTL(1) as Ipopt sets it before each MA27BD (ma27_pivtol)

  Ma27Caller() { ma27::Initialize(icntl, cntl); }
  int Analyse(const Kkt& k) {
    n = k.n;
    nz = static_cast<int>(k.a.size());
    liw = 2 * (2 * nz + 3 * n + 1);
    iw.assign(liw, 0);
    ikeep.assign(3 * n, 0);
    std::vector<int> iw1(2 * n);
    int iflag = 0;
    double ops = 0.0;
    ma27::Analyse(&n, &nz, k.irn.data(), k.icn.data(), iw.data(), &liw, ikeep.data(), iw1.data(),
                  &nsteps, &iflag, icntl, cntl, info, &ops);
    if (info[0] != 0) return info[0];
    liw = 5 * info[5];
    iw.assign(liw, 0);
    la = std::max(nz, 5 * info[4]);
    a.assign(la, 0.0);
    return 0;
  }
  // Returns INFO(1) of the last MA27BD call; re-calls on -3 / -4 as Ipopt does.
  int Factor(const Kkt& k) {
    for (int attempt = 0; attempt < 10; ++attempt) {
      std::copy(k.a.begin(), k.a.end(), a.begin());
      std::vector<int> iw1(2 * n);
      cntl[0] = pivtol;
      ma27::Factor(&n, &nz, k.irn.data(), k.icn.data(), a.data(), &la, iw.data(), &liw,
                   ikeep.data(), &nsteps, &maxfrt, iw1.data(), icntl, cntl, info);
      if (info[0] == -3) {
        liw = 2 * info[1];
        iw.assign(liw, 0);
        ++recalls;
      } else if (info[0] == -4) {
        la = 2 * info[1];
        a.assign(la, 0.0);
        ++recalls;
      } else {
        return info[0];
      }
    }
    return info[0];
  }
  void Solve(std::vector<double>* rhs) {
    std::vector<double> w(std::max(maxfrt, 1));
    std::vector<int> iw1(std::max(nsteps, 1));
    ma27::Solve(&n, a.data(), &la, iw.data(), &liw, w.data(), &maxfrt, rhs->data(), iw1.data(),
                &nsteps, icntl, cntl);
  }
};

TEST(Ma27Contract, InertiaAndSolutionMatchDenseAlgebra) {
  std::mt19937 rng(2024);
  int checked = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const int nx = std::uniform_int_distribution<int>(2, 25)(rng);
    const int m = std::uniform_int_distribution<int>(1, nx)(rng);
    const Kkt k = RandomKkt(&rng, nx, m, trial % 2 == 0 ? 0.0 : 1e-8);
    const Eigen::MatrixXd dense = k.Dense();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense);
    if (!(eig.eigenvalues().cwiseAbs().minCoeff() > 1e-6)) continue;
    int negative = 0;
    for (int i = 0; i < k.n; ++i) negative += eig.eigenvalues()(i) < 0.0 ? 1 : 0;
    Ma27Caller c;
    ASSERT_EQ(c.Analyse(k), 0);
    ASSERT_EQ(c.Factor(k), 0) << "trial " << trial;
    EXPECT_EQ(c.info[14], negative) << "INFO(15), trial " << trial;
    std::vector<double> rhs(k.n);
    for (int i = 0; i < k.n; ++i) rhs[i] = std::sin(1.0 + i);
    const Eigen::VectorXd b = Eigen::Map<Eigen::VectorXd>(rhs.data(), k.n);
    const Eigen::VectorXd expected = dense.fullPivLu().solve(b);
    c.Solve(&rhs);
    const Eigen::VectorXd x = Eigen::Map<Eigen::VectorXd>(rhs.data(), k.n);
    EXPECT_LE((dense * x - b).norm(), 1e-10 * (dense.norm() * x.norm() + b.norm()));
    EXPECT_LE((x - expected).norm(), 1e-7 * (1.0 + expected.norm())) << "trial " << trial;
    ++checked;
  }
  EXPECT_GE(checked, 80);
}

TEST(Ma27Contract, WorkspaceTooSmallAsksForMoreThenSucceeds) {
  std::mt19937 rng(1);
  const Kkt k = RandomKkt(&rng, 6, 3, 1e-8);
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);
  EXPECT_EQ(c.info[5], ma27::kIwHeader);
  c.liw = 2;  // smaller than the IW header
  c.iw.assign(2, 0);
  const Ma27Statistics before = GetMa27Statistics();
  ASSERT_EQ(c.Factor(k), 0);
  EXPECT_EQ(c.recalls, 1);
  c.la = static_cast<int>(k.a.size()) - 1;  // A cannot hold the values
  c.recalls = 0;
  ASSERT_EQ(c.Factor(k), 0);
  EXPECT_EQ(c.recalls, 1);
  EXPECT_EQ(GetMa27Statistics().workspace_requests - before.workspace_requests, 2u);
}

TEST(Ma27Contract, SingularMatrixGivesIflagMinus5) {
  // [1 0 1; 0 1 1; 1 1 0] plus a duplicate of constraint row 3 (hand calculation as in
  // test_sparse_ldl: the second copy's pivot is exactly 0 in every elimination order).
  Kkt k;
  k.n = 4;
  k.Add(0, 0, 1.0);
  k.Add(1, 1, 1.0);
  for (int r = 2; r < 4; ++r) {
    k.Add(r, 0, 1.0);
    k.Add(r, 1, 1.0);
    k.Add(r, r, 0.0);
  }
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);
  const Ma27Statistics before = GetMa27Statistics();
  EXPECT_EQ(c.Factor(k), -5);
  const Ma27Statistics after = GetMa27Statistics();
  EXPECT_EQ(after.singular - before.singular, 1u);
  // Retried once with AMD, then confirmed by MUMPS (with pivoting) before reporting.
  EXPECT_EQ(after.amd_retries - before.amd_retries, 1u);
  EXPECT_EQ(after.mumps_fallbacks - before.mumps_fallbacks, 1u);
  EXPECT_EQ(after.mumps_fallback_successes - before.mumps_fallback_successes, 0u);
}

TEST(Ma27Contract, ZeroPivotUnderCamdIsRetriedWithAmd) {
  // x1 enters only linearly (zero Hessian diagonal) and is coupled to nothing but the
  // constraint: eliminated among the primal rows first (CAMD), its pivot is exactly 0; K itself
  // is nonsingular (det = -1, hand calculation), so another order factorizes it.
  Kkt k;
  k.n = 3;
  k.Add(0, 0, 1.0);
  k.Add(1, 1, 0.0);
  k.Add(2, 0, 1.0);
  k.Add(2, 1, 1.0);
  k.Add(2, 2, 0.0);
  ASSERT_NEAR(k.Dense().determinant(), -1.0, 1e-15);
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);
  const Ma27Statistics before = GetMa27Statistics();
  const int iflag = c.Factor(k);
  const Ma27Statistics after = GetMa27Statistics();
  EXPECT_EQ(after.amd_retries - before.amd_retries, 1u);
  // Whichever order AMD picks for this 3x3, either it or the MUMPS fallback factorizes K.
  ASSERT_EQ(iflag, 0);
  EXPECT_EQ((after.amd_retry_successes - before.amd_retry_successes) +
                (after.mumps_fallback_successes - before.mumps_fallback_successes),
            1u);
  EXPECT_EQ(c.info[14], 1);  // det < 0 with a positive 1x1 minor: signs +, +, -
  std::vector<double> rhs = {1.0, 2.0, 3.0};
  c.Solve(&rhs);
  // K x = (1, 2, 3): x0 + x2 = 1, x2 = 2, x0 + x1 = 3 -> x = (-1, 4, 2).
  EXPECT_NEAR(rhs[0], -1.0, 1e-14);
  EXPECT_NEAR(rhs[1], 4.0, 1e-14);
  EXPECT_NEAR(rhs[2], 2.0, 1e-14);
}

// [0 1; 1 0]: nonsingular (eigenvalues +1, -1) but without a 1x1 pivot in any order: both LDL'
// orderings fail and MUMPS (2x2 pivots) factorizes it.
TEST(Ma27Contract, NoOneByOnePivotFallsBackToMumps) {
  Kkt k;
  k.n = 2;
  k.Add(0, 0, 0.0);
  k.Add(1, 0, 1.0);
  k.Add(1, 1, 0.0);
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);
  const Ma27Statistics before = GetMa27Statistics();
  ASSERT_EQ(c.Factor(k), 0);
  const Ma27Statistics after = GetMa27Statistics();
  EXPECT_EQ(after.amd_retries - before.amd_retries, 1u);
  EXPECT_EQ(after.mumps_fallbacks - before.mumps_fallbacks, 1u);
  EXPECT_EQ(after.mumps_fallback_successes - before.mumps_fallback_successes, 1u);
  EXPECT_EQ(c.info[14], 1);
  std::vector<double> rhs = {1.0, 2.0};
  c.Solve(&rhs);  // x1 = 1, x0 = 2
  EXPECT_NEAR(rhs[0], 2.0, 1e-15);
  EXPECT_NEAR(rhs[1], 1.0, 1e-15);
}

// Ipopt raises CNTL(1) (IncreaseQuality) after a failed residual test: MUMPS factorizes.
TEST(Ma27Contract, RaisedPivotToleranceGoesToMumps) {
  std::mt19937 rng(21);
  const Kkt k = RandomKkt(&rng, 12, 6, 1e-8);
  const Eigen::MatrixXd dense = k.Dense();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense);
  int negative = 0;
  for (int i = 0; i < k.n; ++i) negative += eig.eigenvalues()(i) < 0.0 ? 1 : 0;
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);
  c.pivtol = 1e-6;
  const Ma27Statistics before = GetMa27Statistics();
  ASSERT_EQ(c.Factor(k), 0);
  const Ma27Statistics after = GetMa27Statistics();
  EXPECT_EQ(after.quality_requests - before.quality_requests, 1u);
  EXPECT_EQ(after.mumps_fallback_successes - before.mumps_fallback_successes, 1u);
  EXPECT_EQ(c.info[14], negative);
  std::vector<double> rhs(k.n, 1.0);
  c.Solve(&rhs);
  const Eigen::VectorXd x = Eigen::Map<Eigen::VectorXd>(rhs.data(), k.n);
  const Eigen::VectorXd expected = dense.fullPivLu().solve(Eigen::VectorXd::Ones(k.n));
  EXPECT_LE((x - expected).norm(), 1e-9 * (1.0 + expected.norm()));
}

TEST(Ma27Contract, AnalysisIsCachedByPatternAndBadInputIsReported) {
  std::mt19937 rng(77);
  const Kkt k = RandomKkt(&rng, 9, 4, 0.0);
  Ma27Caller first, second;
  ASSERT_EQ(first.Analyse(k), 0);
  const Ma27Statistics before = GetMa27Statistics();
  ASSERT_EQ(second.Analyse(k), 0);
  EXPECT_EQ(GetMa27Statistics().analysis_cache_hits - before.analysis_cache_hits, 1u);
  Kkt bad = k;
  bad.irn[3] = k.n + 1;
  Ma27Caller c;
  EXPECT_EQ(c.Analyse(bad), 1);  // MA27's out-of-range code; Ipopt treats it as fatal
  EXPECT_EQ(c.info[1], 1);
  Kkt empty;
  EXPECT_EQ(c.Analyse(empty), -1);  // N < 1
}

TEST(Ma27Contract, TwoCallersWithOnePatternKeepTheirOwnFactors) {
  std::mt19937 rng(8);
  Kkt k1 = RandomKkt(&rng, 10, 5, 1e-8);
  Kkt k2 = k1;
  for (double& v : k2.a) v *= 1.7;
  Ma27Caller c1, c2;
  ASSERT_EQ(c1.Analyse(k1), 0);
  ASSERT_EQ(c2.Analyse(k2), 0);
  ASSERT_EQ(c1.Factor(k1), 0);
  ASSERT_EQ(c2.Factor(k2), 0);  // replaces the shared factor of the pattern
  const Ma27Statistics before = GetMa27Statistics();
  std::vector<double> r1(k1.n, 1.0), r2(k2.n, 1.0);
  c1.Solve(&r1);  // must re-factorize from its own values
  c2.Solve(&r2);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(k1.n);
  const Eigen::VectorXd x1 = k1.Dense().fullPivLu().solve(ones);
  for (int i = 0; i < k1.n; ++i) {
    EXPECT_NEAR(r1[i], x1(i), 1e-10 * (1.0 + x1.norm()));
    EXPECT_NEAR(r2[i], x1(i) / 1.7, 1e-10 * (1.0 + x1.norm()));
  }
  EXPECT_EQ(GetMa27Statistics().solve_refactorizations - before.solve_refactorizations, 2u);
}

// After the first factorization of a pattern, MA27BD and MA27CD allocate nothing (the caller's
// arrays given, as Ipopt's interface holds them; its own IW1 / W allocations are not ours).
TEST(Ma27Contract, FactorAndSolveAllocateNothingAfterTheFirst) {
  std::mt19937 rng(31);
  const Kkt k = RandomKkt(&rng, 40, 20, 1e-8);
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);
  ASSERT_EQ(c.Factor(k), 0);
  std::vector<double> rhs(k.n, 1.0), w(1);
  std::vector<int> iw1(2 * k.n);
  c.Solve(&rhs);
  std::copy(k.a.begin(), k.a.end(), c.a.begin());
  const testing::AllocationScope scope;
  for (int round = 0; round < 3; ++round) {
    ma27::Factor(&c.n, &c.nz, k.irn.data(), k.icn.data(), c.a.data(), &c.la, c.iw.data(), &c.liw,
                 c.ikeep.data(), &c.nsteps, &c.maxfrt, iw1.data(), c.icntl, c.cntl, c.info);
    ASSERT_EQ(c.info[0], 0);
    ma27::Solve(&c.n, c.a.data(), &c.la, c.iw.data(), &c.liw, w.data(), &c.maxfrt, rhs.data(),
                iw1.data(), &c.nsteps, c.icntl, c.cntl);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(std::isfinite(rhs[0]));
}

TEST(Ma27Contract, SolveWithoutAFactorReturnsNan) {
  std::mt19937 rng(4);
  const Kkt k = RandomKkt(&rng, 4, 2, 0.0);
  Ma27Caller c;
  ASSERT_EQ(c.Analyse(k), 0);  // no Factor: IW holds no factor header
  std::vector<double> rhs(k.n, 1.0);
  c.Solve(&rhs);
  for (double v : rhs) EXPECT_TRUE(std::isnan(v));
}

TEST(IpoptLinearSolverChoice, ParsesNamesAndRegisters) {
  EXPECT_EQ(ParseIpoptLinearSolver("mumps"), IpoptLinearSolver::kMumps);
  EXPECT_EQ(ParseIpoptLinearSolver("suitesparse"), IpoptLinearSolver::kSuiteSparse);
  EXPECT_FALSE(ParseIpoptLinearSolver("ma27").has_value());
  EXPECT_FALSE(ParseIpoptLinearSolver("").has_value());
  EXPECT_STREQ(ToString(IpoptLinearSolver::kSuiteSparse), "suitesparse");
  EXPECT_TRUE(RegisterSuiteSparseMa27());
  EXPECT_FALSE(ConfigureIpoptLinearSolver(nullptr, IpoptLinearSolver::kMumps));
}

// ---- Inside Ipopt, on the project's MPC --------------------------------------------------------

robot::RobotConfig DmBalance() { return robot::LoadRobotConfig("config/dm_balance.yaml"); }

// The MPC's NLP (mpc::Transcription) as a TNLP, with the options of MpcController's Ipopt
// application (mpc_controller.cpp MakeIpoptApplication); solution and all multipliers kept.
class TranscriptionTnlp final : public Ipopt::TNLP {
 public:
  explicit TranscriptionTnlp(mpc::Transcription* t, std::vector<double> start)
      : t_(t), start_(std::move(start)) {}
  std::vector<double> x, z_l, z_u, lambda;
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_j, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = t_->num_variables();
    m = t_->num_constraints();
    nnz_j = t_->jacobian_nonzeros();
    nnz_h = t_->hessian_nonzeros();
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    t_->Bounds(x_l, x_u);
    std::fill(g_l, g_l + m, 0.0);
    std::fill(g_u, g_u + m, 0.0);
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x0, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    std::copy(start_.begin(), start_.begin() + n, x0);
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Number& f) override {
    t_->Prepare(w);
    f = t_->Objective(w);
    return true;
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Number* g) override {
    t_->Prepare(w);
    t_->ObjectiveGradient(w, g);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Index, Ipopt::Number* c) override {
    t_->Prepare(w);
    t_->Constraints(w, c);
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* r, Ipopt::Index* c, Ipopt::Number* v) override {
    if (v == nullptr) {
      t_->JacobianStructure(r, c);
      return true;
    }
    t_->Prepare(w);
    t_->JacobianValues(v);
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number* w, bool, Ipopt::Number sigma, Ipopt::Index,
              const Ipopt::Number* l, bool, Ipopt::Index, Ipopt::Index* r, Ipopt::Index* c,
              Ipopt::Number* v) override {
    if (v == nullptr) {
      t_->HessianStructure(r, c);
      return true;
    }
    t_->Prepare(w);
    t_->HessianValues(w, sigma, l, v);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* w,
                         const Ipopt::Number* zl, const Ipopt::Number* zu, Ipopt::Index m,
                         const Ipopt::Number*, const Ipopt::Number* l, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x.assign(w, w + n);
    z_l.assign(zl, zl + n);
    z_u.assign(zu, zu + n);
    lambda.assign(l, l + m);
  }

 private:
  mpc::Transcription* t_;
  std::vector<double> start_;
};

struct IpoptRun {
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  int iterations = -1;
  std::vector<double> x, z_l, z_u, lambda;
};

IpoptRun SolveWith(IpoptLinearSolver solver, mpc::Transcription* t,
                   const std::vector<double>& start) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *app->Options();
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("sb", "yes");
  EXPECT_TRUE(ConfigureIpoptLinearSolver(&o, solver));
  o.SetStringValue("hessian_approximation", "exact");
  o.SetStringValue("mu_strategy", "monotone");
  o.SetStringValue("nlp_scaling_method", "none");
  o.SetStringValue("fixed_variable_treatment", "make_parameter");
  o.SetNumericValue("tol", 1e-10);  // tight: the two runs are compared to 1e-6
  o.SetIntegerValue("max_iter", 200);
  o.SetIntegerValue("mumps_mem_percent", 5);
  o.SetIntegerValue("mumps_scaling", 0);
  o.SetIntegerValue("mumps_permuting_scaling", 0);
  EXPECT_EQ(app->Initialize(std::string()), Ipopt::Solve_Succeeded);
  Ipopt::SmartPtr<TranscriptionTnlp> nlp = new TranscriptionTnlp(t, start);
  IpoptRun run;
  run.status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(nlp));
  run.iterations = app->Statistics()->IterationCount();
  run.x = nlp->x;
  run.z_l = nlp->z_l;
  run.z_u = nlp->z_u;
  run.lambda = nlp->lambda;
  return run;
}

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0.0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    d = std::max(d, std::abs(a[i] - b[i]));
  }
  return d;
}

class MpcInsideIpopt : public ::testing::TestWithParam<mpc::CollocationScheme> {};

TEST_P(MpcInsideIpopt, SameSolutionAndMultipliersAsMumps) {
  const robot::RobotConfig robot = DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  const double l0 = 0.5 * (robot.dynamics.leg_length_min_m + robot.dynamics.leg_length_max_m);
  const lqr::RiccatiResult lqr = lqr::DesignWheelLegLqr(model, l0, robot.lqr, 0.0);
  ASSERT_TRUE(lqr.ok());
  mpc::NonlinearWheelLeg nonlinear(model, l0);
  mpc::Transcription t({20, 0.02, GetParam()});
  t.SetModel(&nonlinear);
  t.SetWeights(robot.lqr.q_diag.asDiagonal(), robot.lqr.r_diag.asDiagonal(), lqr.P);
  t.SetLimits(mpc::BoxLimits::From(robot.limits));
  int compared = 0;
  for (const double tilt_rad : {0.05, 0.2, -0.35}) {
    mpc::State x0 = mpc::State::Zero();
    x0(0) = tilt_rad;
    x0(5) = 0.5 * tilt_rad;
    t.SetInitialState(x0);
    std::vector<double> start(t.num_variables(), 0.0);
    for (int j = 0; j < t.num_points(); ++j) {
      for (int i = 0; i < mpc::kNx; ++i) start[mpc::Transcription::Offset(j) + i] = x0(i);
    }
    const IpoptRun mumps = SolveWith(IpoptLinearSolver::kMumps, &t, start);
    // The fallback path end to end: every factorization of the shim through its MUMPS.
    ma27::ForceMumpsFallbackForTesting(true);
    const Ma27Statistics before_forced = GetMa27Statistics();
    const IpoptRun forced = SolveWith(IpoptLinearSolver::kSuiteSparse, &t, start);
    const Ma27Statistics after_forced = GetMa27Statistics();
    ma27::ForceMumpsFallbackForTesting(false);
    ASSERT_EQ(forced.status, Ipopt::Solve_Succeeded) << "tilt " << tilt_rad;
    EXPECT_EQ(after_forced.mumps_fallback_successes - before_forced.mumps_fallback_successes,
              after_forced.factorizations - before_forced.factorizations);
    EXPECT_EQ(forced.iterations, mumps.iterations);
    EXPECT_LE(MaxAbsDiff(forced.x, mumps.x), 1e-6) << "forced fallback, tilt " << tilt_rad;
    EXPECT_LE(MaxAbsDiff(forced.lambda, mumps.lambda), 1e-6) << "forced, tilt " << tilt_rad;
    const Ma27Statistics before = GetMa27Statistics();
    const IpoptRun ldl = SolveWith(IpoptLinearSolver::kSuiteSparse, &t, start);
    const Ma27Statistics after = GetMa27Statistics();
    ASSERT_EQ(mumps.status, Ipopt::Solve_Succeeded) << "tilt " << tilt_rad;
    ASSERT_EQ(ldl.status, Ipopt::Solve_Succeeded) << "tilt " << tilt_rad;
    EXPECT_GT(after.factorizations - before.factorizations, 0u);  // it really ran through us
    EXPECT_EQ(after.failures - before.failures, 0u);
    EXPECT_LE(ldl.iterations, mumps.iterations) << "tilt " << tilt_rad;
    EXPECT_LE(MaxAbsDiff(ldl.x, mumps.x), 1e-6) << "primal, tilt " << tilt_rad;
    EXPECT_LE(MaxAbsDiff(ldl.lambda, mumps.lambda), 1e-6) << "defect duals, tilt " << tilt_rad;
    EXPECT_LE(MaxAbsDiff(ldl.z_l, mumps.z_l), 1e-6) << "lower bound duals, tilt " << tilt_rad;
    EXPECT_LE(MaxAbsDiff(ldl.z_u, mumps.z_u), 1e-6) << "upper bound duals, tilt " << tilt_rad;
    // u0: the inputs at the first node.
    for (int i = 0; i < mpc::kNu; ++i) {
      EXPECT_NEAR(ldl.x[mpc::kNx + i], mumps.x[mpc::kNx + i], 1e-6) << "u0, tilt " << tilt_rad;
    }
    ++compared;
  }
  EXPECT_EQ(compared, 3);
}

INSTANTIATE_TEST_SUITE_P(Schemes, MpcInsideIpopt,
                         ::testing::Values(mpc::CollocationScheme::kTrapezoidal,
                                           mpc::CollocationScheme::kHermiteSimpson));

// The controller with MpcOptions::linear_solver: warm solves along a closed-loop trajectory
// (as bench/mpc_bench.cpp), the same outputs as the MUMPS controller.
TEST(MpcControllerLinearSolver, SuiteSparseGivesTheMumpsOutputsOnAWarmTrajectory) {
  const robot::RobotConfig robot = DmBalance();
  const dynamics::WheelLegModel model(robot.dynamics);
  const double l0 = 0.5 * (robot.dynamics.leg_length_min_m + robot.dynamics.leg_length_max_m);
  mpc::ClosedLoopOptions lo;
  lo.controller = mpc::ControllerKind::kLqr;
  lo.duration_s = 0.6;
  lo.keep_log = true;
  mpc::State start = mpc::State::Zero();
  start(0) = 0.3;
  const mpc::ClosedLoopResult path = mpc::RunClosedLoop(model, robot.limits, robot.lqr, start, lo);
  mpc::MpcOptions o;
  o.deadline_s = std::numeric_limits<double>::infinity();
  o.solve_period_s = 0.01;
  mpc::MpcController mumps(model, robot.limits, robot.lqr, o);
  o.linear_solver = IpoptLinearSolver::kSuiteSparse;
  mpc::MpcController ldl(model, robot.limits, robot.lqr, o);
  int solves = 0, iterations_mumps = 0, iterations_ldl = 0;
  for (std::size_t i = 0; i < path.log.size(); i += 10) {
    const mpc::State& x = path.log[i].x;
    const mpc::MpcSolution a = mumps.Solve(x, {}, l0);
    const mpc::MpcSolution& b = ldl.Solve(x, {}, l0);
    ASSERT_FALSE(a.fallback) << "solve " << solves;
    ASSERT_FALSE(b.fallback) << "solve " << solves << ": " << mpc::ToString(b.status);
    EXPECT_LE(b.iterations, a.iterations) << "solve " << solves;
    EXPECT_LE((b.u0_mpc - a.u0_mpc).cwiseAbs().maxCoeff(), 1e-6) << "solve " << solves;
    EXPECT_LE((b.k_mpc - a.k_mpc).cwiseAbs().maxCoeff(), 1e-6) << "solve " << solves;
    iterations_mumps += a.iterations;
    iterations_ldl += b.iterations;
    ++solves;
  }
  EXPECT_GE(solves, 5);
  EXPECT_LE(iterations_ldl, iterations_mumps);
}

}  // namespace
}  // namespace wheelleg::linsolve
