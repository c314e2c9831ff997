// MPC solve times: cold and warm, N in {10, 20, 40, 80}, both collocation schemes, on
// dm_balance at mid leg length. Warm solves follow a recorded closed-loop trajectory (LQR from a
// 0.3 rad leg tilt, one state every 10 ms), so each warm start is shifted by 10 ms as in the
// 100 Hz loop. Deadline off (the real solve time is measured). Counters per configuration:
// median / p99 / max wall time of MpcController::Solve in ms, Ipopt iterations per solve, and
// the share of the solve spent in the TNLP callbacks (model and derivatives), inside Ipopt
// itself (algorithm + MUMPS linear solver, which Ipopt 3.11 does not report separately), and
// outside Ipopt (warm-start shift, KKT refinement of u0 and K_mpc with UMFPACK, bookkeeping),
// of which the KKT refinement alone (kkt_share).
// BM_MpcSolveSolver (issue 12): warm or cold N = 10..80 trapezoidal / Hermite-Simpson with
// linear_solver mumps (0) or suitesparse (1), and the levers one at a time: reoptimize
// (ReOptimizeTNLP after the first solve; 0 = OptimizeTNLP every time) and the K_mpc method
// (kmpc: 0 auto = barrier with suitesparse / active-set with mumps, 1 active-set always). Shares
// of the solve: callbacks, linear solver (MpcSolution::linear_solver_time_s), Ipopt's own rest,
// K_mpc (kkt_time_s), other.
// BM_MpcSolveDeadline: the same warm N = 20 sequence with the loop's 8 ms deadline on: how far
// the whole Solve() call goes past the deadline (max_ms, over_deadline), and how often the
// deadline stopped Ipopt or made the KKT refinement skip.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "bench_mpc_states.hpp"
#include "bench_robot.hpp"
#include "wheelleg/mpc/closed_loop.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"

namespace {

using namespace wheelleg;

const robot::RobotConfig& Config() { return wheelleg::bench::DmBalance(); }

using wheelleg::bench::MidLeg;
using wheelleg::bench::Trajectory;

/// The options both solve benchmarks share: horizon n, the scheme, warm start, no deadline.
/// Sorts the per-solve wall times [s] and sets the counters median_ms, p99_ms and max_ms.
void SetTimeCounters(benchmark::State& st, std::vector<double>* times) {
  std::sort(times->begin(), times->end());
  const std::size_t n = times->size();
  st.counters["median_ms"] = 1e3 * (*times)[n / 2];
  st.counters["p99_ms"] =
      1e3 * (*times)[std::min(n - 1, static_cast<std::size_t>(0.99 * static_cast<double>(n)))];
  st.counters["max_ms"] = 1e3 * times->back();
}

mpc::MpcOptions SolveOptions(int n, bool hermite, bool warm) {
  mpc::MpcOptions o;
  o.transcription.horizon_intervals = n;
  o.transcription.scheme =
      hermite ? mpc::CollocationScheme::kHermiteSimpson : mpc::CollocationScheme::kTrapezoidal;
  o.deadline_s = std::numeric_limits<double>::infinity();
  o.solve_period_s = 0.01;
  o.warm_start = warm;
  return o;
}

void BM_MpcSolve(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const bool hermite = st.range(1) != 0;
  const bool warm = st.range(2) != 0;
  const dynamics::WheelLegModel model(Config().dynamics);
  mpc::MpcOptions o = SolveOptions(n, hermite, warm);
  mpc::MpcController controller(model, Config().limits, Config().lqr, o);
  controller.WarmUp(MidLeg());
  const std::vector<mpc::State>& traj = Trajectory();
  std::vector<double> times;
  double iterations = 0, callbacks = 0, ipopt = 0, total = 0, kkt = 0;
  int failures = 0;
  std::size_t k = 0;
  for ([[maybe_unused]] auto _ : st) {
    if (k % traj.size() == 0) controller.ResetWarmStart();  // a new run starts cold
    const bool first_of_run = k % traj.size() == 0;
    const mpc::MpcSolution& s = controller.Solve(traj[k % traj.size()], {}, MidLeg());
    ++k;
    if (warm && first_of_run) continue;  // the cold start of each warm run is not counted
    times.push_back(s.solve_time_s);
    iterations += s.iterations;
    callbacks += s.callback_time_s;
    ipopt += s.ipopt_time_s - s.callback_time_s;
    total += s.solve_time_s;
    kkt += s.kkt_time_s;
    failures += s.fallback ? 1 : 0;
  }
  const double count = static_cast<double>(times.size());
  SetTimeCounters(st, &times);
  st.counters["iters"] = iterations / count;
  st.counters["callback_share"] = callbacks / total;
  st.counters["ipopt_mumps_share"] = ipopt / total;
  st.counters["outside_share"] = 1.0 - (callbacks + ipopt) / total;
  st.counters["kkt_share"] = kkt / total;
  st.counters["fallbacks"] = failures;
}
BENCHMARK(BM_MpcSolve)
    ->ArgNames({"N", "hermite", "warm"})
    ->ArgsProduct({{10, 20, 40, 80}, {0, 1}, {0, 1}})
    ->Iterations(150)
    ->Unit(benchmark::kMillisecond);

void BM_MpcSolveSolver(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const bool hermite = st.range(1) != 0;
  const bool warm = st.range(2) != 0;
  const dynamics::WheelLegModel model(Config().dynamics);
  mpc::MpcOptions o = SolveOptions(n, hermite, warm);
  o.linear_solver =
      st.range(3) != 0 ? optim::LinearSolver::kSuiteSparse : optim::LinearSolver::kMumps;
  o.reoptimize = st.range(4) != 0;
  o.sensitivity =
      st.range(5) != 0 ? mpc::SensitivityMethod::kActiveSet : mpc::SensitivityMethod::kAuto;
  mpc::MpcController controller(model, Config().limits, Config().lqr, o);
  controller.WarmUp(MidLeg());
  const std::vector<mpc::State>& traj = Trajectory();
  std::vector<double> times;
  double iterations = 0, callbacks = 0, linear = 0, ipopt = 0, kkt = 0, total = 0;
  int failures = 0;
  std::size_t k = 0;
  for ([[maybe_unused]] auto _ : st) {
    if (k % traj.size() == 0) controller.ResetWarmStart();
    const bool first_of_run = k % traj.size() == 0;
    const mpc::MpcSolution& s = controller.Solve(traj[k % traj.size()], {}, MidLeg());
    ++k;
    if (warm && first_of_run) continue;
    times.push_back(s.solve_time_s);
    iterations += s.iterations;
    callbacks += s.callback_time_s;
    linear += s.linear_solver_time_s;
    ipopt += s.ipopt_time_s;
    kkt += s.kkt_time_s;
    total += s.solve_time_s;
    failures += s.fallback ? 1 : 0;
  }
  const double count = static_cast<double>(times.size());
  SetTimeCounters(st, &times);
  st.counters["iters"] = iterations / count;
  st.counters["us_per_iter"] = 1e6 * total / iterations;
  st.counters["callback_share"] = callbacks / total;
  st.counters["linsolve_share"] = linear / total;
  st.counters["ipopt_own_share"] = (ipopt - callbacks - linear) / total;
  st.counters["kkt_share"] = kkt / total;
  st.counters["fallbacks"] = failures;
  st.counters["ls_fallbacks"] = controller.linear_solver_fallbacks();
}
BENCHMARK(BM_MpcSolveSolver)
    ->ArgNames({"N", "hermite", "warm", "suitesparse", "reopt", "kmpc_as"})
    ->ArgsProduct({{20, 80}, {0}, {1}, {0, 1}, {1}, {0}})
    ->Args({20, 0, 1, 0, 0, 0})
    ->Args({20, 0, 1, 1, 0, 0})
    ->Args({20, 0, 1, 1, 1, 1})
    ->Args({20, 0, 0, 0, 1, 0})
    ->Args({20, 0, 0, 1, 1, 0})
    ->Args({20, 1, 1, 0, 1, 0})
    ->Args({20, 1, 1, 1, 1, 0})
    ->Iterations(300)
    ->Unit(benchmark::kMillisecond);

void BM_MpcSolveDeadline(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  mpc::MpcOptions o;
  o.deadline_s = 1e-3 * static_cast<double>(st.range(0));
  o.solve_period_s = 0.01;
  mpc::MpcController controller(model, Config().limits, Config().lqr, o);
  controller.WarmUp(MidLeg());
  const std::vector<mpc::State>& traj = Trajectory();
  std::vector<double> times;
  int deadline_stops = 0, kkt_skipped = 0, over = 0;
  double max_outside_ipopt = 0.0, max_ipopt = 0.0;
  std::size_t k = 0;
  for ([[maybe_unused]] auto _ : st) {
    if (k % traj.size() == 0) controller.ResetWarmStart();
    const mpc::MpcSolution& s = controller.Solve(traj[k % traj.size()], {}, MidLeg());
    ++k;
    times.push_back(s.solve_time_s);
    deadline_stops += s.status == mpc::MpcStatus::kDeadline ? 1 : 0;
    kkt_skipped += s.kkt == mpc::KktStatus::kSkippedDeadline ? 1 : 0;
    over += s.solve_time_s > o.deadline_s ? 1 : 0;
    max_outside_ipopt = std::max(max_outside_ipopt, s.solve_time_s - s.ipopt_time_s);
    max_ipopt = std::max(max_ipopt, s.ipopt_time_s);
  }
  st.counters["deadline_ms"] = 1e3 * o.deadline_s;
  SetTimeCounters(st, &times);
  st.counters["over_deadline"] = over;
  st.counters["ipopt_stopped"] = deadline_stops;
  st.counters["kkt_skipped"] = kkt_skipped;
  st.counters["max_ipopt_ms"] = 1e3 * max_ipopt;
  st.counters["max_outside_ipopt_ms"] = 1e3 * max_outside_ipopt;
}
BENCHMARK(BM_MpcSolveDeadline)
    ->ArgName("deadline_ms")
    ->Arg(8)
    ->Arg(3)
    ->Iterations(300)
    ->Unit(benchmark::kMillisecond);

// Warm-start tuning (stop 17): the warm N = 20 trapezoidal SuiteSparse sequence with the warm
// mu_init 10^-range(0) and tolerance 10^-range(1), against a tight reference controller (tol
// 1e-10, u0 and K_mpc from the verified active-set KKT refinement: exact to about 1e-9) on the
// same states: iterations and the largest u0 / K_mpc differences.
void BM_MpcWarmStartTuning(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  mpc::MpcOptions o = SolveOptions(static_cast<int>(st.range(3)), st.range(2) != 0, true);
  o.linear_solver = optim::LinearSolver::kSuiteSparse;
  mpc::MpcOptions tight = o;
  tight.tolerance = 1e-10;
  tight.acceptable_tolerance = 1e-10;
  tight.sensitivity = mpc::SensitivityMethod::kActiveSet;  // u0 refined, K_mpc exact
  o.warm_mu_init = std::pow(10.0, -static_cast<double>(st.range(0)));
  o.tolerance = std::pow(10.0, -static_cast<double>(st.range(1)));
  mpc::MpcController controller(model, Config().limits, Config().lqr, o);
  mpc::MpcController reference(model, Config().limits, Config().lqr, tight);
  controller.WarmUp(MidLeg());
  reference.WarmUp(MidLeg());
  const std::vector<mpc::State>& traj = Trajectory();
  std::vector<double> times;
  double iterations = 0, worst_u = 0, worst_rel = 0, worst_k = 0;
  int max_iter = 0, fallbacks = 0, zero_iter = 0, active_set = 0;
  std::size_t k = 0;
  for ([[maybe_unused]] auto _ : st) {
    if (k % traj.size() == 0) {
      controller.ResetWarmStart();
      reference.ResetWarmStart();
    }
    const bool first_of_run = k % traj.size() == 0;
    const mpc::MpcSolution& s = controller.Solve(traj[k % traj.size()], {}, MidLeg());
    const mpc::MpcSolution& r = reference.Solve(traj[k % traj.size()], {}, MidLeg());
    ++k;
    if (first_of_run) continue;
    times.push_back(s.solve_time_s);
    iterations += s.iterations;
    max_iter = std::max(max_iter, s.iterations);
    zero_iter += s.iterations == 0 ? 1 : 0;
    active_set += s.kkt == mpc::KktStatus::kVerified ? 1 : 0;
    fallbacks += s.fallback ? 1 : 0;
    if (s.fallback || r.fallback) continue;
    const double du = (s.u0_mpc - r.u0_mpc).cwiseAbs().maxCoeff();
    worst_u = std::max(worst_u, du);
    worst_rel = std::max(worst_rel, du / std::max(1e-2, r.u0_mpc.cwiseAbs().maxCoeff()));
    worst_k = std::max(worst_k, (s.k_mpc - r.k_mpc).norm() / std::max(1.0, r.k_mpc.norm()));
  }
  SetTimeCounters(st, &times);
  st.counters["iters"] = iterations / static_cast<double>(times.size());
  st.counters["max_iters"] = max_iter;
  st.counters["du0_max_nm"] = worst_u;
  st.counters["du0_rel"] = worst_rel;
  st.counters["dK_rel"] = worst_k;
  st.counters["fallbacks"] = fallbacks;
  st.counters["zero_iter"] = zero_iter;
  st.counters["kkt_active_set"] = active_set;
}
BENCHMARK(BM_MpcWarmStartTuning)
    ->ArgNames({"mu_exp", "tol_exp", "hermite", "N"})
    ->ArgsProduct({{4, 9}, {6}, {0, 1}, {10, 20, 80}})
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond);

// The LQR law beside it for scale: u = sat(-K (x - x_ref)).
void BM_LqrStep(benchmark::State& st) {
  const dynamics::WheelLegModel model(Config().dynamics);
  mpc::MpcOptions o;
  o.transcription.horizon_intervals = 2;
  const mpc::MpcController controller(model, Config().limits, Config().lqr, o);
  mpc::State x = Trajectory()[3];
  for ([[maybe_unused]] auto _ : st) {
    benchmark::DoNotOptimize(x);
    mpc::Input u = controller.LqrInput(x, {});
    benchmark::DoNotOptimize(u);
  }
}
BENCHMARK(BM_LqrStep)->Unit(benchmark::kNanosecond);

}  // namespace
