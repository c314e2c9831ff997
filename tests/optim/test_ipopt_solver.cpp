// The optimisation layer (optim/): the one Ipopt adapter on small NLPs with independently known
// answers, the structure read once, statuses as results (busy, unavailable linear solver,
// infeasible, iteration limit, deadline), bad patterns and options named, and no ipopt.opt read.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "../support/alloc_counter.hpp"
#include "wheelleg/linsolve/ipopt_linear_solver.hpp"
#include "wheelleg/optim/ipopt_solver.hpp"

namespace wheelleg::optim {
namespace {

// Hock-Schittkowski problem 71 (W. Hock, K. Schittkowski, "Test Examples for Nonlinear
// Programming Codes", Springer 1981, problem 71): min x0 x3 (x0 + x1 + x2) + x2 subject to
// x0 x1 x2 x3 >= 25, sum x_i^2 = 40, 1 <= x_i <= 5; start (1, 5, 5, 1). Published solution
// x* = (1.00000000, 4.74299963, 3.82114998, 1.37940829), f* = 17.0140173.
class Hs071 : public SparseNlp {
 public:
  NlpDimensions dimensions() const override { return {4, 2, 8, 10}; }
  void JacobianStructure(int* rows, int* cols) const override {
    ++structure_reads;
    for (int e = 0; e < 8; ++e) {
      rows[e] = e / 4;
      cols[e] = e % 4;
    }
  }
  void HessianStructure(int* rows, int* cols) const override {
    ++structure_reads;
    int e = 0;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c <= r; ++c, ++e) {
        rows[e] = r;
        cols[e] = c;
      }
    }
  }
  void Bounds(double* x_lo, double* x_hi, double* g_lo, double* g_hi) const override {
    for (int i = 0; i < 4; ++i) {
      x_lo[i] = 1.0;
      x_hi[i] = 5.0;
    }
    g_lo[0] = 25.0;
    g_hi[0] = kInfinity;
    g_lo[1] = g_hi[1] = 40.0;
  }
  void SetPoint(const double*) override { ++points; }
  bool Objective(const double* x, double* f) override {
    *f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
    return true;
  }
  bool ObjectiveGradient(const double* x, double* g) override {
    g[0] = x[3] * (2 * x[0] + x[1] + x[2]);
    g[1] = x[0] * x[3];
    g[2] = x[0] * x[3] + 1;
    g[3] = x[0] * (x[0] + x[1] + x[2]);
    return true;
  }
  bool Constraints(const double* x, double* g) override {
    g[0] = x[0] * x[1] * x[2] * x[3];
    g[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
    return true;
  }
  bool JacobianValues(const double* x, double* v) override {
    v[0] = x[1] * x[2] * x[3];
    v[1] = x[0] * x[2] * x[3];
    v[2] = x[0] * x[1] * x[3];
    v[3] = x[0] * x[1] * x[2];
    for (int i = 0; i < 4; ++i) v[4 + i] = 2 * x[i];
    return true;
  }
  bool HessianValues(const double* x, double s, const double* l, double* v) override {
    // Lower triangle, row-major: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3).
    v[0] = s * 2 * x[3] + l[1] * 2;
    v[1] = s * x[3] + l[0] * x[2] * x[3];
    v[2] = l[1] * 2;
    v[3] = s * x[3] + l[0] * x[1] * x[3];
    v[4] = l[0] * x[0] * x[3];
    v[5] = l[1] * 2;
    v[6] = s * (2 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
    v[7] = s * x[0] + l[0] * x[0] * x[2];
    v[8] = s * x[0] + l[0] * x[0] * x[1];
    v[9] = l[1] * 2;
    return true;
  }
  mutable int structure_reads = 0;
  int points = 0;
};

struct Buffers {
  std::array<double, 4> x{1, 5, 5, 1}, zl{}, zu{};
  std::array<double, 2> lambda{};
  NlpIterate iterate() { return {x.data(), zl.data(), zu.data(), lambda.data()}; }
};

TEST(IpoptSolver, SolvesHs071ToThePublishedSolution) {
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 100;
  o.tolerance = 1e-10;
  IpoptSolver solver(&nlp, o);
  Buffers b;
  const SolveResult r = solver.Solve({}, b.iterate());
  ASSERT_EQ(r.status, SolveStatus::kOptimal) << ToString(r.status);
  EXPECT_TRUE(r.has_solution && r.solution_finite);
  const std::array<double, 4> published{1.00000000, 4.74299963, 3.82114998, 1.37940829};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(b.x[i], published[i], 1e-7) << i;
  EXPECT_NEAR(r.objective, 17.0140173, 3e-7);  // the published f* is 1.6e-7 above f(x*)
  EXPECT_GT(r.iterations, 0);
  EXPECT_GT(r.ipopt_time_s, 0.0);
  EXPECT_GT(r.callback_time_s, 0.0);
  EXPECT_LE(r.callback_time_s, r.ipopt_time_s);
  // The active bound x0 >= 1 has a positive multiplier, the inactive upper bounds ~0.
  EXPECT_GT(b.zl[0], 0.1);
  EXPECT_LT(b.zu[1], 1e-6);
}

// Ipopt's own timers (IpoptTimers): libipopt's calls of Ipopt::CpuTime / SysTime reach optim's
// definitions (the counter moves only there, during the solve), and the timers change nothing in
// the solve: the same iterate, bit for bit, with the steady clock and with libipopt's getrusage.
TEST(IpoptSolver, IpoptTimersComeToOptimAndDoNotChangeTheSolve) {
  ASSERT_EQ(GetIpoptTimers(), IpoptTimers::kWallClock);  // the default
  std::array<Buffers, 2> b;
  std::array<int, 2> iterations{};
  for (int mode = 0; mode < 2; ++mode) {
    SetIpoptTimers(mode == 0 ? IpoptTimers::kWallClock : IpoptTimers::kLibrary);
    Hs071 nlp;
    IpoptOptions o;
    o.max_iterations = 100;
    IpoptSolver solver(&nlp, o);
    const std::uint64_t calls_before = IpoptTimerCalls();
    const SolveResult r = solver.Solve({}, b[mode].iterate());
    ASSERT_EQ(r.status, SolveStatus::kOptimal) << ToString(r.status);
    // Ipopt times its tasks per iteration (TimedTask::Start/End: CpuTime and SysTime each).
    EXPECT_GT(IpoptTimerCalls() - calls_before, static_cast<std::uint64_t>(4 * r.iterations));
    iterations[mode] = r.iterations;
  }
  SetIpoptTimers(IpoptTimers::kWallClock);
  EXPECT_EQ(iterations[0], iterations[1]);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b[0].x[i], b[1].x[i]) << i;
  for (int i = 0; i < 2; ++i) EXPECT_EQ(b[0].lambda[i], b[1].lambda[i]) << i;
}

TEST(IpoptSolver, ReadsTheStructureOnceAndWarmStartsFromTheIterate) {
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 100;
  IpoptSolver solver(&nlp, o);
  EXPECT_EQ(nlp.structure_reads, 2);  // Jacobian and Hessian, in the constructor
  Buffers b;
  const SolveResult cold = solver.Solve({}, b.iterate());
  ASSERT_TRUE(Succeeded(cold.status));
  SolveControl warm;
  warm.warm_start = true;
  warm.mu_init = 1e-6;
  const SolveResult again = solver.Solve(warm, b.iterate());
  ASSERT_TRUE(Succeeded(again.status));
  EXPECT_LT(again.iterations, cold.iterations);
  EXPECT_EQ(nlp.structure_reads, 2);  // never again
}

TEST(IpoptSolver, BusySlotIsAStatusAndTheIterateIsUntouched) {
  Hs071 nlp;
  IpoptSolver solver(&nlp, {});
  Buffers b;
  const IpoptSolveSlot other;
  ASSERT_TRUE(other.acquired());
  EXPECT_EQ(solver.Solve({}, b.iterate()).status, SolveStatus::kSolverBusy);
  EXPECT_EQ(b.x[1], 5.0);
  EXPECT_EQ(nlp.points, 0);
  // A caller that holds the slot passes it.
  EXPECT_TRUE(Succeeded(solver.Solve({}, b.iterate(), &other).status));
}

// linear_solver: suitesparse (linsolve/'s LDL' behind the MA27 contract) reaches Ipopt through
// optim/ and solves HS071 to the published solution, like MUMPS.
TEST(IpoptSolver, SuiteSparseSolvesHs071ToThePublishedSolution) {
  EXPECT_TRUE(LinearSolverAvailable(LinearSolver::kMumps));
  EXPECT_TRUE(LinearSolverAvailable(LinearSolver::kSuiteSparse));
  EXPECT_EQ(ParseLinearSolver("mumps"), LinearSolver::kMumps);
  EXPECT_EQ(ParseLinearSolver("suitesparse"), LinearSolver::kSuiteSparse);
  EXPECT_FALSE(ParseLinearSolver("ma27").has_value());
  EXPECT_FALSE(ParseLinearSolver("MUMPS").has_value());
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 100;
  o.tolerance = 1e-10;
  o.linear_solver = LinearSolver::kSuiteSparse;
  IpoptSolver solver(&nlp, o);
  Buffers b;
  const SolveResult r = solver.Solve({}, b.iterate());
  ASSERT_EQ(r.status, SolveStatus::kOptimal) << ToString(r.status);
  EXPECT_NEAR(r.objective, 17.0140173, 3e-7);  // the published f* (see the file comment)
  EXPECT_NEAR(b.x[0], 1.00000000, 1e-6);
  EXPECT_NEAR(b.x[1], 4.74299963, 1e-6);
  EXPECT_NEAR(b.x[2], 3.82114998, 1e-6);
  EXPECT_NEAR(b.x[3], 1.37940829, 1e-6);
}

// SolveResult::linear_solver_time_s: the wall time inside the linear solver's calls, for both
// solvers (MUMPS through the timing wrapper of dmumps_c, SuiteSparse through the MA27 routines):
// positive (a solve factorizes at least once per iteration) and part of Ipopt's own time, not of
// the callbacks'. Zero would mean the calls were not seen (e.g. Ipopt bypassing the wrapper).
TEST(IpoptSolver, LinearSolverTimeIsMeasuredForBothSolvers) {
  for (const LinearSolver ls : {LinearSolver::kMumps, LinearSolver::kSuiteSparse}) {
    SCOPED_TRACE(ToString(ls));
    Hs071 nlp;
    IpoptOptions o;
    o.max_iterations = 100;
    o.linear_solver = ls;
    IpoptSolver solver(&nlp, o);
    Buffers b;
    const SolveResult r = solver.Solve({}, b.iterate());
    ASSERT_EQ(r.status, SolveStatus::kOptimal) << ToString(r.status);
    EXPECT_GT(r.linear_solver_time_s, 0.0);
    EXPECT_LT(r.linear_solver_time_s, r.ipopt_time_s - r.callback_time_s);
    // A solve that never reaches Ipopt spends nothing in the linear solver.
    const IpoptSolveSlot other;
    ASSERT_TRUE(other.acquired());
    const SolveResult busy = solver.Solve({}, b.iterate());
    EXPECT_EQ(busy.status, SolveStatus::kSolverBusy);
    EXPECT_EQ(busy.linear_solver_time_s, 0.0);
  }
}

// Application-level fallback: a SuiteSparse solve whose factorizations all fail (forced: CAMD,
// AMD and the shim's own MUMPS fallback exhausted) ends with a failed Ipopt status; IpoptSolver
// re-runs it once from the same start with MUMPS, which reaches the published HS071 solution,
// and reports and counts it. With mumps_fallback off the failure is returned as it is.
TEST(IpoptSolver, FailedSuiteSparseSolveIsReRunWithMumps) {
  for (const bool fallback : {true, false}) {
    SCOPED_TRACE(fallback ? "mumps_fallback on" : "mumps_fallback off");
    Hs071 nlp;
    IpoptOptions o;
    o.max_iterations = 100;
    o.tolerance = 1e-10;
    o.linear_solver = LinearSolver::kSuiteSparse;
    o.mumps_fallback = fallback;
    IpoptSolver solver(&nlp, o);
    Buffers b;
    linsolve::ma27::ForceFailureForTesting(true);
    const SolveResult r = solver.Solve({}, b.iterate());
    linsolve::ma27::ForceFailureForTesting(false);
    if (!fallback) {
      EXPECT_FALSE(Succeeded(r.status)) << ToString(r.status);
      EXPECT_FALSE(r.linear_solver_fallback);
      EXPECT_EQ(solver.linear_solver_fallbacks(), 0);
      continue;
    }
    ASSERT_EQ(r.status, SolveStatus::kOptimal) << ToString(r.status);
    EXPECT_TRUE(r.linear_solver_fallback);
    EXPECT_FALSE(Succeeded(r.failed_status)) << ToString(r.failed_status);
    EXPECT_EQ(solver.linear_solver_fallbacks(), 1);
    EXPECT_NEAR(b.x[1], 4.74299963, 1e-7);
    EXPECT_NEAR(r.objective, 17.0140173, 3e-7);
    EXPECT_FALSE(r.kkt_factor_available);  // the re-run's factor is MUMPS's
    // The next solve is SuiteSparse's again (no failure forced): no new fallback.
    Buffers again;
    const SolveResult ok = solver.Solve({}, again.iterate());
    EXPECT_EQ(ok.status, SolveStatus::kOptimal);
    EXPECT_FALSE(ok.linear_solver_fallback);
    EXPECT_EQ(solver.linear_solver_fallbacks(), 1);
  }
}

// The KKT factor of the last iteration (SuiteSparse): after a successful HS071 solve its order is
// 7 = 4 variables (none fixed) + 1 slack (the inequality x0 x1 x2 x3 >= 25) + 2 constraint rows,
// back-solves with it allocate nothing and are linear (b and 2 b give x and 2 x), a wrong length is
// refused, and a MUMPS solve offers no factor. (That the factor is the right matrix is shown by the
// MPC's sensitivity against finite differences, tests/mpc/test_mpc_barrier_sensitivity.cpp.)
TEST(IpoptSolver, LastKktFactorBackSolvesWithoutAllocating) {
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 100;
  o.linear_solver = LinearSolver::kSuiteSparse;
  IpoptSolver solver(&nlp, o);
  Buffers b;
  const SolveResult r = solver.Solve({}, b.iterate());
  ASSERT_EQ(r.status, SolveStatus::kOptimal);
  ASSERT_TRUE(r.kkt_factor_available);
  ASSERT_EQ(solver.last_kkt_dimension(), 7);
  std::array<double, 7> x{1, -2, 3, 0.5, 1, -1, 2}, x2{2, -4, 6, 1, 2, -2, 4};
  {
    const testing::AllocationScope scope;
    ASSERT_TRUE(solver.SolveWithLastKktFactor(x));
    ASSERT_TRUE(solver.SolveWithLastKktFactor(x2));
    if (testing::MallocIsCounted()) {
      EXPECT_EQ(scope.count(), 0u);
    }
  }
  for (int i = 0; i < 7; ++i) {
    EXPECT_TRUE(std::isfinite(x[i]));
    EXPECT_NEAR(x2[i], 2.0 * x[i], 1e-12 * (1.0 + std::abs(x[i])));
  }
  std::array<double, 6> wrong{};
  EXPECT_FALSE(solver.SolveWithLastKktFactor(wrong));
  IpoptOptions om = o;
  om.linear_solver = LinearSolver::kMumps;
  IpoptSolver mumps(&nlp, om);
  Buffers bm;
  const SolveResult rm = mumps.Solve({}, bm.iterate());
  ASSERT_EQ(rm.status, SolveStatus::kOptimal);
  EXPECT_FALSE(rm.kkt_factor_available);
  EXPECT_EQ(mumps.last_kkt_dimension(), 0);
  EXPECT_FALSE(mumps.SolveWithLastKktFactor(x));
}

TEST(IpoptSolver, IterationLimitIsAStatus) {
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 1;
  o.acceptable_iterations = 0;
  IpoptSolver solver(&nlp, o);
  Buffers b;
  const SolveResult r = solver.Solve({}, b.iterate());
  EXPECT_EQ(r.status, SolveStatus::kMaxIterations) << ToString(r.status);
  EXPECT_EQ(r.iterations, 1);
}

// x in [0, 1] and g(x) = x in [2, 3]: infeasible.
class Infeasible : public SparseNlp {
 public:
  NlpDimensions dimensions() const override { return {1, 1, 1, 1}; }
  void JacobianStructure(int* r, int* c) const override { r[0] = c[0] = 0; }
  void HessianStructure(int* r, int* c) const override { r[0] = c[0] = 0; }
  void Bounds(double* xl, double* xu, double* gl, double* gu) const override {
    xl[0] = 0.0;
    xu[0] = 1.0;
    gl[0] = 2.0;
    gu[0] = 3.0;
  }
  void SetPoint(const double*) override {}
  bool Objective(const double* x, double* f) override {
    *f = x[0] * x[0];
    return true;
  }
  bool ObjectiveGradient(const double* x, double* g) override {
    g[0] = 2 * x[0];
    return true;
  }
  bool Constraints(const double* x, double* g) override {
    g[0] = x[0];
    return true;
  }
  bool JacobianValues(const double*, double* v) override {
    v[0] = 1.0;
    return true;
  }
  bool HessianValues(const double*, double s, const double*, double* v) override {
    v[0] = 2 * s;
    return true;
  }
};

TEST(IpoptSolver, InfeasibleProblemIsAStatus) {
  Infeasible nlp;
  IpoptOptions o;
  o.max_iterations = 200;
  IpoptSolver solver(&nlp, o);
  double x = 0.5, zl = 0, zu = 0, l = 0;
  const SolveResult r = solver.Solve({}, {&x, &zl, &zu, &l});
  EXPECT_EQ(r.status, SolveStatus::kInfeasible) << ToString(r.status);
}

constexpr std::int64_t kTickNs = 1000000;  // 1 ms per reading
std::int64_t g_fake_ns = 0;
std::chrono::steady_clock::time_point Ticking() {
  g_fake_ns += kTickNs;
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(g_fake_ns));
}

TEST(IpoptSolver, DeadlineStopsIpoptAndIsReported) {
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 100;
  o.tolerance = 1e-12;
  IpoptSolver solver(&nlp, o);
  Buffers b;
  g_fake_ns = 0;
  SolveControl c;
  c.now = &Ticking;
  c.deadline = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(4 * kTickNs));
  const SolveResult r = solver.Solve(c, b.iterate());
  EXPECT_EQ(r.status, SolveStatus::kDeadline) << ToString(r.status);
  EXPECT_TRUE(r.deadline_hit);
  EXPECT_LE(r.iterations, 3);
  // Without a deadline the same problem converges (the stop above was the deadline's).
  Buffers b2;
  c.deadline = std::chrono::steady_clock::time_point::max();
  EXPECT_TRUE(Succeeded(solver.Solve(c, b2.iterate()).status));
}

class BadHessian : public Hs071 {
 public:
  void HessianStructure(int* rows, int* cols) const override {
    Hs071::HessianStructure(rows, cols);
    rows[1] = 0;  // (0, 1): upper triangle
    cols[1] = 1;
  }
};
class BadJacobian : public Hs071 {
 public:
  void JacobianStructure(int* rows, int* cols) const override {
    Hs071::JacobianStructure(rows, cols);
    rows[7] = 2;  // only 2 constraints
  }
};

std::string ConstructionError(SparseNlp* nlp, const IpoptOptions& o) {
  try {
    IpoptSolver solver(nlp, o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(IpoptSolver, BadPatternsAndOptionsAreNamed) {
  BadHessian bad_h;
  EXPECT_NE(ConstructionError(&bad_h, {}).find("Hessian pattern entry 1 = (0, 1)"),
            std::string::npos)
      << ConstructionError(&bad_h, {});
  BadJacobian bad_j;
  EXPECT_NE(ConstructionError(&bad_j, {}).find("Jacobian pattern entry 7 = (2, 3)"),
            std::string::npos);
  Hs071 ok;
  IpoptOptions o;
  o.max_iterations = 0;
  EXPECT_NE(ConstructionError(&ok, o).find("max_iterations = 0"), std::string::npos);
  o = {};
  o.tolerance = -1.0;
  EXPECT_NE(ConstructionError(&ok, o).find("tolerance = -1"), std::string::npos);
  o = {};
  o.warm_start_push = 0.0;
  EXPECT_NE(ConstructionError(&ok, o).find("warm_start_push"), std::string::npos);
  EXPECT_EQ(ConstructionError(&ok, {}), "no error");
}

// A stray ./ipopt.opt (an unknown option, a linear solver this build lacks) changes nothing.
TEST(IpoptSolver, AStrayIpoptOptFileIsIgnored) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("wheelleg_optim_opt_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "ipopt.opt") << "linear_solver ma27\nmax_iter 1\nno_such_option 3\n";
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir);
  Hs071 nlp;
  IpoptOptions o;
  o.max_iterations = 100;
  SolveResult r;
  EXPECT_NO_THROW({
    IpoptSolver solver(&nlp, o);
    Buffers b;
    r = solver.Solve({}, b.iterate());
  });
  std::filesystem::current_path(cwd);
  std::filesystem::remove_all(dir);
  EXPECT_EQ(r.status, SolveStatus::kOptimal) << ToString(r.status);
  EXPECT_GT(r.iterations, 1);
}

}  // namespace
}  // namespace wheelleg::optim
