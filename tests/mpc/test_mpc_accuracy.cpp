// Accuracy of the MPC with bounds active, against an exact solution of the same QP
// (linearized model; exact_qp.hpp, an active-set solver independent of Ipopt and of the
// controller's KKT code): u0 and K_mpc (the latter against finite differences of exact re-solves).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "exact_qp.hpp"
#include "mpc_test_support.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"

namespace wheelleg::mpc {
namespace {

double MidLeg(const robot::RobotConfig& r) {
  return 0.5 * (r.dynamics.leg_length_min_m + r.dynamics.leg_length_max_m);
}

/// The controller's QP built by the test: same grid, weights, terminal cost, bounds, reference.
class ExactMpcQp {
 public:
  ExactMpcQp(const robot::RobotConfig& robot, const MpcOptions& o, double l0)
      : model_(robot.dynamics),
        linear_(LinearWheelLeg::Linearized(model_, l0)),
        t_(o.transcription) {
    const lqr::RiccatiResult lqr = lqr::DesignWheelLegLqr(model_, l0, robot.lqr);
    EXPECT_TRUE(lqr.ok());
    t_.SetModel(&linear_);
    t_.SetWeights(StateMatrix(robot.lqr.q_diag.asDiagonal()),
                  Eigen::Matrix2d(robot.lqr.r_diag.asDiagonal()), lqr.P);
    BoxLimits box;
    box.wheel_torque_max_nm = robot.limits.wheel_torque_max_nm;
    box.hip_torque_max_nm = robot.limits.hip_torque_max_nm;
    box.theta_max_rad = robot.limits.theta_max_rad;
    box.phi_max_rad = robot.limits.phi_max_rad;
    t_.SetLimits(box);
  }
  testing::ExactQpResult Solve(const State& x0, const MpcReference& ref,
                               const std::vector<int>* start_side = nullptr) {
    t_.SetInitialState(x0);
    for (int j = 0; j < t_.num_points(); ++j) {
      State r = State::Zero();
      r(2) = ref.position_m + ref.speed_mps * t_.PointTime(j);
      r(3) = ref.speed_mps;
      t_.SetReference(j, r);
    }
    return testing::SolveExactQp(t_, start_side);
  }
  Input U0(const State& x0, const MpcReference& ref, const std::vector<int>* start_side = nullptr) {
    const testing::ExactQpResult r = Solve(x0, ref, start_side);
    EXPECT_TRUE(r.verified);
    return r.w.segment<kNu>(kNx);
  }

 private:
  dynamics::WheelLegModel model_;
  LinearWheelLeg linear_;
  Transcription t_;
};

MpcOptions Linearized() {
  MpcOptions o;
  o.model = MpcModelKind::kLinearized;
  o.deadline_s = std::numeric_limits<double>::infinity();
  return o;
}

/// States with the torque limits active at the first node (and later in the horizon).
std::vector<std::pair<State, MpcReference>> BoundCases() {
  std::vector<std::pair<State, MpcReference>> cases;
  State x;
  x << 0.4, 1.0, 0.0, 0.0, 0.0, 0.0;
  cases.push_back({x, {}});
  x << 0.25, 0.0, 0.0, 0.0, 0.05, 0.0;
  cases.push_back({x, {}});
  x << -0.3, -0.5, 0.1, 0.3, -0.05, 0.2;
  cases.push_back({x, {}});
  x << 0.1, 0.0, 0.0, 1.0, 0.0, 0.0;
  cases.push_back({x, {0.0, 1.0}});
  x << 0.05, 0.3, 0.02, 0.0, 0.0, 0.0;
  cases.push_back({x, {0.0, 1.0}});
  x << 0.6, 2.0, 0.0, 0.0, 0.0, 0.0;
  cases.push_back({x, {}});
  x << -0.5, 0.0, 0.0, 0.0, 0.3, 1.0;
  cases.push_back({x, {}});
  return cases;
}

// Stated accuracy (docs/mpc.md section 2): |u0 - u0_exact| <= 1e-6 N*m with bounds active.
TEST(MpcAccuracy, FirstInputMatchesTheExactQpWithBoundsActive) {
  for (const auto& robot : {testing::DmBalance(), testing::RmInfantry()}) {
    const double l0 = MidLeg(robot);
    const MpcOptions o = Linearized();
    const dynamics::WheelLegModel model(robot.dynamics);
    MpcController mpc(model, robot.limits, robot.lqr, o);
    ExactMpcQp exact(robot, o, l0);
    double worst = 0.0;
    int active = 0;
    for (const auto& [x, ref] : BoundCases()) {
      const testing::ExactQpResult qp = exact.Solve(x, ref);
      ASSERT_TRUE(qp.verified) << robot.name;
      for (int i = kNx; i < static_cast<int>(qp.side.size()); ++i)
        active += qp.side[i] == 1 || qp.side[i] == -1;
      const MpcSolution& s = mpc.Solve(x, ref, l0);
      ASSERT_TRUE(MpcSucceeded(s.status)) << ToString(s.status);
      const double err = (s.u0_mpc - qp.w.segment<kNu>(kNx)).cwiseAbs().maxCoeff();
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-6) << robot.name << " x0 = " << x.transpose() << " status "
                           << ToString(s.status) << "\nmpc   " << s.u0_mpc.transpose() << "\nexact "
                           << qp.w.segment<kNu>(kNx).transpose();
    }
    EXPECT_GT(active, 0) << "the cases must exercise active bounds";
    RecordProperty(robot.name + "_u0_error_nm", std::to_string(worst));
    std::printf("%s: worst |u0 - u0_exact| = %.3g N*m\n", robot.name.c_str(), worst);
  }
}

// K_mpc = du0/dx0 against central differences of exact QP re-solves (step 1e-6: the exact QP is
// piecewise linear in x0, so the difference quotient is exact away from active-set changes; a
// case where the active set changes within the step is skipped, its one-sided differences
// disagree). Includes states whose first torque sits at its limit (sensitivity row 0).
// rm_infantry only, to keep the dense reference solves cheap under ASan (dm_balance measured
// when written: 1e-9 before and after the refinement; its saturated cases are in the nonlinear
// test below).
TEST(MpcAccuracy, SensitivityMatchesDifferencesOfExactQpSolves) {
  for (const auto& robot : {testing::RmInfantry()}) {
    const double l0 = MidLeg(robot);
    MpcOptions o = Linearized();
    o.transcription.horizon_intervals = 12;  // 0.15 s: keeps the dense reference solves cheap
    const dynamics::WheelLegModel model(robot.dynamics);
    MpcController mpc(model, robot.limits, robot.lqr, o);
    ExactMpcQp exact(robot, o, l0);
    double worst = 0.0;
    int compared = 0;
    std::vector<std::pair<State, MpcReference>> cases = BoundCases();
    // A sweep across the onset of wheel-torque saturation (near-degenerate bounds).
    for (int sample = 0; sample <= 6; ++sample) {  // theta = 0.02, 0.05, ..., 0.2 rad
      const double th = 0.02 + 0.03 * sample;
      State x = State::Zero();
      x(0) = th;
      x(1) = 0.5;
      cases.push_back({x, {}});
    }
    for (const auto& [x, ref] : cases) {
      const double step = 1e-6;
      Gain fwd, bwd;
      const testing::ExactQpResult base = exact.Solve(x, ref);
      ASSERT_TRUE(base.verified);
      const Input u = base.w.segment<kNu>(kNx);
      for (int i = 0; i < kNx; ++i) {
        State xp = x, xm = x;
        xp(i) += step;
        xm(i) -= step;
        fwd.col(i) = (exact.U0(xp, ref, &base.side) - u) / step;
        bwd.col(i) = (u - exact.U0(xm, ref, &base.side)) / step;
      }
      if ((fwd - bwd).norm() > 1e-6 * (1.0 + fwd.norm())) {  // kink within the step
        std::printf("skipped x0 = %s: |fwd - bwd| = %.3g\n", testing::Row(x).c_str(),
                    (fwd - bwd).norm());
        continue;
      }
      const MpcSolution& s = mpc.Solve(x, ref, l0);
      ASSERT_TRUE(MpcSucceeded(s.status)) << ToString(s.status);
      ASSERT_TRUE(s.has_sensitivity);
      const Gain fd = 0.5 * (fwd + bwd);
      const double err = (s.k_mpc - fd).norm() / std::max(1.0, fd.norm());
      worst = std::max(worst, err);
      ++compared;
      EXPECT_LT(err, 1e-5) << "x0 = " << x.transpose() << "\nK_mpc\n"
                           << s.k_mpc << "\nexact\n"
                           << fd;
    }
    EXPECT_GE(compared, 6);
    RecordProperty(robot.name + "_k_mpc_error", std::to_string(worst));
    std::printf("%s: worst |K_mpc - K_exact| / max(1, |K_exact|) = %.3g over %d states\n",
                robot.name.c_str(), worst, compared);
  }
}

// The nonlinear model with default options (Ipopt often stops at "acceptable"): K_mpc against
// central differences of tightly converged re-solves, across the onset of wheel-torque
// saturation at the first node (dm_balance, |T| <= 2 N*m), where a bound is active with a small
// multiplier. Before the KKT refinement a case here gave a torque row [2.4, 0.26, ...] where the
// bound is active and the derivative is 0.
TEST(MpcAccuracy, NonlinearSensitivityAcrossTheOnsetOfSaturation) {
  const robot::RobotConfig robot = testing::DmBalance();
  const double l0 = MidLeg(robot);
  const dynamics::WheelLegModel model(robot.dynamics);
  MpcOptions o;
  o.deadline_s = std::numeric_limits<double>::infinity();
  o.warm_start = false;
  MpcController mpc(model, robot.limits, robot.lqr, o);
  MpcOptions tight = o;
  tight.tolerance = 1e-10;
  tight.acceptable_tolerance = 1e-10;
  tight.max_iterations = 200;
  MpcController reference(model, robot.limits, robot.lqr, tight);
  double worst = 0.0;
  int compared = 0, at_bound = 0;
  for (int sample = 0; sample <= 2; ++sample) {  // 4, 5.5, 7 rad/s
    const double rate = 4.0 + 1.5 * sample;
    State x = State::Zero();
    x(0) = 0.3;
    x(1) = rate;
    const MpcSolution& s = mpc.Solve(x, {}, l0);
    ASSERT_TRUE(MpcSucceeded(s.status)) << ToString(s.status);
    ASSERT_TRUE(s.has_sensitivity) << ToString(s.kkt);
    const Gain k = s.k_mpc;
    const Input u = s.u0_mpc;
    const double step = 1e-6;
    Gain fwd, bwd;
    const Input u_ref = reference.Solve(x, {}, l0).u0_mpc;
    EXPECT_LT((u - u_ref).cwiseAbs().maxCoeff(), 1e-8) << "x0 = " << x.transpose();
    for (int i = 0; i < kNx; ++i) {
      State xp = x, xm = x;
      xp(i) += step;
      xm(i) -= step;
      fwd.col(i) = (reference.Solve(xp, {}, l0).u0_mpc - u_ref) / step;
      bwd.col(i) = (u_ref - reference.Solve(xm, {}, l0).u0_mpc) / step;
    }
    if ((fwd - bwd).norm() > 1e-4 * (1.0 + fwd.norm())) continue;  // kink within the step
    const Gain fd = 0.5 * (fwd + bwd);
    const double err = (k - fd).norm() / std::max(1.0, fd.norm());
    worst = std::max(worst, err);
    ++compared;
    at_bound += std::abs(u(0)) > robot.limits.wheel_torque_max_nm - 1e-9;
    EXPECT_LT(err, 1e-4) << "x0 = " << x.transpose() << "\nK_mpc\n" << k << "\nFD\n" << fd;
  }
  EXPECT_GE(compared, 2);
  EXPECT_GT(at_bound, 0) << "the sweep must include a first torque at its limit";
  RecordProperty("nonlinear_k_mpc_error", std::to_string(worst));
  std::printf(
      "nonlinear: worst |K_mpc - K_fd| / max(1, |K_fd|) = %.3g over %d states (%d at the bound)\n",
      worst, compared, at_bound);
}

// The warm start of the SuiteSparse path (issue 12, stop 17: tol 1e-8 and warm_mu_init 1e-9,
// docs/mpc.md section 3): u0 is Ipopt's own there (no KKT refinement), so the tolerance and the
// warm start's barrier parameter decide how close it comes to the optimum. Against the exact QP
// (exact_qp.hpp, independent of Ipopt), along warm-started sequences from the bound cases
// (saturated torques), per robot: the worst |u0 - u0_exact| and the mean Ipopt iterations per
// warm solve. Measured with the configuration before stop 17 (tol 1e-6, mu_init 1e-4): dm_balance
// 1.7e-5 N*m / 3.00 iterations, rm_infantry 1.4e-3 N*m / 3.51; with the new defaults 1.8e-7 /
// 2.00 and 1.6e-5 / 2.66. Bounds: dm 1e-6 N*m, 2.0 iterations; rm 5e-5 N*m, 3.0 iterations.
TEST(MpcAccuracy, WarmStartedSuiteSparseFirstInputMatchesTheExactQp) {
  if (!optim::LinearSolverAvailable(optim::LinearSolver::kSuiteSparse)) {
    GTEST_SKIP() << "SuiteSparse linear solver not available in this build";
  }
  for (const auto& robot : {testing::DmBalance(), testing::RmInfantry()}) {
    const double l0 = MidLeg(robot);
    const bool dm = robot.name == "dm_balance";
    const double max_error_nm = dm ? 1e-6 : 5e-5, max_mean_iterations = dm ? 2.0 : 3.0;
    MpcOptions o = Linearized();
    o.linear_solver = optim::LinearSolver::kSuiteSparse;
    o.solve_period_s = 0.0075;  // node 4 of the default grid (0.5 ms doubling): 7.5 ms
    const dynamics::WheelLegModel model(robot.dynamics);
    MpcController mpc(model, robot.limits, robot.lqr, o);
    ExactMpcQp exact(robot, o, l0);
    ASSERT_NEAR(mpc.transcription().PointTime(4), o.solve_period_s, 1e-12);
    double worst = 0.0;
    int warm_solves = 0, warm_iterations = 0, saturated = 0;
    for (const auto& [x_start, ref] : BoundCases()) {
      mpc.ResetWarmStart();
      State x = x_start;
      for (int step = 0; step < 6; ++step) {  // step 0 cold, then warm along the prediction
        const MpcSolution& s = mpc.Solve(x, ref, l0);
        ASSERT_TRUE(MpcSucceeded(s.status)) << robot.name << " " << ToString(s.status);
        const testing::ExactQpResult qp = exact.Solve(x, ref);
        ASSERT_TRUE(qp.verified) << robot.name;
        const Input u_exact = qp.w.segment<kNu>(kNx);
        const double err = (s.u0_mpc - u_exact).cwiseAbs().maxCoeff();
        saturated += std::abs(std::abs(u_exact(0)) - robot.limits.wheel_torque_max_nm) < 1e-9 ||
                     std::abs(std::abs(u_exact(1)) - robot.limits.hip_torque_max_nm) < 1e-9;
        if (step > 0) {
          worst = std::max(worst, err);
          ++warm_solves;
          warm_iterations += s.iterations;
          EXPECT_LT(err, max_error_nm)
              << robot.name << " x0 = " << x.transpose() << " step " << step << "\nmpc   "
              << s.u0_mpc.transpose() << "\nexact " << u_exact.transpose();
        }
        // The next measured state: the prediction one solve period ahead.
        x = s.x_pred.col(4);
      }
    }
    EXPECT_GT(saturated, 0) << "the sequences must include saturated first torques";
    const double mean_iterations = static_cast<double>(warm_iterations) / warm_solves;
    EXPECT_LE(mean_iterations, max_mean_iterations) << robot.name;
    std::printf("%s: warm SuiteSparse worst |u0 - u0_exact| = %.3g N*m, %.2f iterations\n",
                robot.name.c_str(), worst, mean_iterations);
  }
}

}  // namespace
}  // namespace wheelleg::mpc
