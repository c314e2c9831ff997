// The MPC thread with the real MPC (dm_balance): a small-tilt request gives a usable plan whose
// u0 is a direct Solve's and, independently, the LQR's -K x (the MPC's terminal cost is the LQR,
// so near upright with no bound active they agree: mpc tests state 5 % for the default grid);
// forced failures give usable == false with the status; the thread answers and stops.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/robot_config.hpp"
#include "wheelleg/runtime/mpc_worker.hpp"
#include "wheelleg/runtime/runtime.hpp"

namespace wheelleg::runtime {
namespace {

using std::chrono::seconds;

robot::RobotConfig DmBalance() { return robot::LoadRobotConfig("config/dm_balance.yaml"); }

double MidLeg(const robot::RobotConfig& r) {
  return 0.5 * (r.dynamics.leg_length_min_m + r.dynamics.leg_length_max_m);
}

/// No wall-clock deadline: the result does not depend on the machine's speed.
MpcWorkerOptions Deterministic() {
  MpcWorkerOptions o;
  o.mpc.deadline_s = std::numeric_limits<double>::infinity();
  o.mpc.max_iterations = 100;
  return o;
}

MpcRequest SmallTilt(const robot::RobotConfig& r, std::uint64_t cycle = 7) {
  mpc::State x;
  x << 0.01, 0.0, 0.0, 0.0, 0.005, 0.0;  // leg 0.01 rad ahead, body 0.005 rad nose-up
  return MakeMpcRequest(cycle, 123'000'000, x, {}, MidLeg(r));
}

TEST(MpcWorker, SmallTiltGivesAUsablePlanMatchingADirectSolveAndTheLqr) {
  const robot::RobotConfig r = DmBalance();
  MpcWorker worker(r.dynamics, r.limits, r.lqr, Deterministic());
  worker.WarmUp();
  const MpcRequest req = SmallTilt(r);
  const MpcPlan plan = worker.SolveOnce(req, 555'000'000);
  ASSERT_TRUE(plan.usable) << mpc::ToString(plan.status);
  EXPECT_TRUE(mpc::MpcSucceeded(plan.status));
  EXPECT_EQ(plan.request_cycle, 7u);
  EXPECT_EQ(plan.request_stamp_ns, 123'000'000);
  EXPECT_EQ(plan.done_ns, 555'000'000);  // the caller's (simulated) time
  EXPECT_EQ(plan.x0, req.x);
  EXPECT_DOUBLE_EQ(plan.leg_length_m, MidLeg(r));

  // A direct Solve with the same options (another controller, same warm-up): the same u0.
  const dynamics::WheelLegModel model(r.dynamics);
  mpc::MpcOptions direct_options = Deterministic().mpc;
  direct_options.solve_period_s = worker.options().solve_period_s;
  mpc::MpcController direct(model, r.limits, r.lqr, direct_options);
  direct.WarmUp(MidLeg(r));
  const mpc::MpcSolution& s = direct.Solve(AsState(req.x), req.reference, req.leg_length_m);
  ASSERT_FALSE(s.fallback);
  for (int i = 0; i < 2; ++i)
    EXPECT_NEAR(plan.u0[i], s.u0_mpc(i), 1e-9 * (1 + std::abs(s.u0_mpc(i))));
  EXPECT_LT((AsGain(plan.k_mpc) - s.k_mpc).norm(), 1e-9 * s.k_mpc.norm());

  // Independent: the LQR of the same design, u = -K x, and K_mpc ~ -K (5 %).
  const lqr::RiccatiResult lqr = lqr::DesignWheelLegLqr(model, MidLeg(r), r.lqr);
  ASSERT_TRUE(lqr.ok());
  const Eigen::Vector2d u_lqr = -lqr.K * AsState(req.x);
  EXPECT_LT((AsInput(plan.u0) - u_lqr).norm() / u_lqr.norm(), 0.05)
      << AsInput(plan.u0).transpose() << " vs " << u_lqr.transpose();
  EXPECT_LT((AsGain(plan.k_mpc) + lqr.K).norm() / lqr.K.norm(), 0.05);

  const MpcWorkerStats st = worker.stats();
  EXPECT_TRUE(st.warmed_up);
  EXPECT_EQ(st.requests_taken, 1u);
  EXPECT_EQ(st.usable_plans, 1u);
  EXPECT_EQ(st.fallbacks, 0u);
  EXPECT_EQ(st.solve_time.count(), 1u);
  EXPECT_GT(st.solve_time.max_ns(), 0);
}

TEST(MpcWorker, ForcedFailuresGiveUnusablePlansWithTheirStatus) {
  const robot::RobotConfig r = DmBalance();
  MpcWorkerOptions o = Deterministic();
  MpcWorker worker(r.dynamics, r.limits, r.lqr, o);
  // A state beyond the planning bound |phi| <= 0.5 rad (limits.phi_max_rad): refused before
  // solving.
  mpc::State x;
  x << 0.0, 0.0, 0.0, 0.0, 0.9, 0.0;
  const MpcPlan outside = worker.SolveOnce(MakeMpcRequest(1, 0, x, {}, MidLeg(r)), 10);
  EXPECT_FALSE(outside.usable);
  EXPECT_EQ(outside.status, mpc::MpcStatus::kStateOutsideBounds);
  EXPECT_EQ(AsInput(outside.u0), mpc::Input::Zero());  // the loop runs its LQR instead
  EXPECT_EQ(outside.x0, MakeMpcRequest(1, 0, x, {}, MidLeg(r)).x);
  // A NaN in the state.
  x << std::numeric_limits<double>::quiet_NaN(), 0, 0, 0, 0, 0;
  const MpcPlan nan = worker.SolveOnce(MakeMpcRequest(2, 0, x, {}, MidLeg(r)), 20);
  EXPECT_FALSE(nan.usable);
  EXPECT_EQ(nan.status, mpc::MpcStatus::kInvalidState);
  const MpcWorkerStats st = worker.stats();
  EXPECT_EQ(st.requests_taken, 2u);
  EXPECT_EQ(st.fallbacks, 2u);
  EXPECT_EQ(st.usable_plans, 0u);
  EXPECT_EQ(st.status_counts[static_cast<int>(mpc::MpcStatus::kStateOutsideBounds)], 1u);
  EXPECT_EQ(st.status_counts[static_cast<int>(mpc::MpcStatus::kInvalidState)], 1u);
}

TEST(MpcWorker, ATinyDeadlineGivesADeadlineFallback) {
  const robot::RobotConfig r = DmBalance();
  MpcWorkerOptions o;
  o.mpc.deadline_s = 1e-7;  // 100 ns: no Ipopt iteration fits
  MpcWorker worker(r.dynamics, r.limits, r.lqr, o);
  worker.WarmUp();
  const MpcPlan p = worker.SolveOnce(SmallTilt(r), 1);
  EXPECT_FALSE(p.usable);
  EXPECT_EQ(p.status, mpc::MpcStatus::kDeadline) << mpc::ToString(p.status);
  EXPECT_EQ(worker.stats().status_counts[static_cast<int>(mpc::MpcStatus::kDeadline)], 1u);
}

TEST(MpcWorker, ThreadAnswersTheNewestRequestAndStopsCleanly) {
  const robot::RobotConfig r = DmBalance();
  MpcWorkerOptions o = Deterministic();
  o.solve_period_s = 0.005;
  MpcWorker worker(r.dynamics, r.limits, r.lqr, o);
  Mailbox<MpcRequest> requests;
  Mailbox<MpcPlan> plans;
  worker.Start(&requests, &plans);
  EXPECT_TRUE(worker.stats().warmed_up);  // Start returns after the warm-up
  // Two requests in a row: the mailbox keeps the newest, so the worker solves cycle 2 (and
  // cycle 1 only if it happened to look in between); the last plan answers cycle 2.
  requests.Publish(SmallTilt(r, 1));
  requests.Publish(SmallTilt(r, 2));
  MpcPlan plan;
  bool got = false;
  const auto give_up = std::chrono::steady_clock::now() + seconds(60);
  while (std::chrono::steady_clock::now() < give_up) {
    MpcPlan p;
    if (plans.TakeLatest(&p)) {
      plan = p;
      if (p.request_cycle == 2) {
        got = true;
        break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(got) << "no plan for the request within 60 s";
  EXPECT_TRUE(plan.usable) << mpc::ToString(plan.status);
  EXPECT_GT(plan.done_ns, plan.request_stamp_ns);  // monotonic time after the solve
  worker.RequestStop();
  EXPECT_TRUE(worker.Join(seconds(30)));
  const MpcWorkerStats st = worker.stats();
  EXPECT_GE(st.requests_taken, 1u);
  EXPECT_LE(st.requests_taken, 2u);
  EXPECT_EQ(st.plans_published, st.requests_taken);
  EXPECT_EQ(plans.published(), st.plans_published);
}

TEST(MpcWorker, StopsWithoutAnyRequest) {
  const robot::RobotConfig r = DmBalance();
  MpcWorker worker(r.dynamics, r.limits, r.lqr, Deterministic());
  Mailbox<MpcRequest> requests;
  Mailbox<MpcPlan> plans;
  worker.Start(&requests, &plans);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  worker.RequestStop();
  EXPECT_TRUE(worker.Join(seconds(10)));
  EXPECT_EQ(worker.stats().requests_taken, 0u);
  EXPECT_EQ(plans.published(), 0u);
}

TEST(MpcWorker, BadOptionsNameTheOption) {
  const robot::RobotConfig r = DmBalance();
  MpcWorkerOptions o;
  o.solve_period_s = 0.0;
  try {
    MpcWorker w(r.dynamics, r.limits, r.lqr, o);
    ADD_FAILURE() << "solve_period_s 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("solve_period_s"), std::string::npos) << e.what();
  }
  o = {};
  o.poll_period_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(MpcWorker(r.dynamics, r.limits, r.lqr, o), std::invalid_argument);
}

}  // namespace
}  // namespace wheelleg::runtime

namespace wheelleg::runtime {
namespace {

// The robot file's control.mpc.linear_solver reaches the worker's controller (it used to reach
// only the `mpc` CLI), with the period and the warm-up leg length of the same file.
TEST(MpcWorkerOptionsFor, TakesTheLinearSolverPeriodAndWarmUpFromTheRobotFile) {
  robot::RobotConfig robot = robot::LoadRobotConfig("config/dm_balance.yaml");
  // The robot files choose the SuiteSparse path (issue 12, stop 17); the key reaches the worker.
  EXPECT_EQ(MpcWorkerOptionsFor(robot, 0.02).mpc.linear_solver, optim::LinearSolver::kSuiteSparse);
  robot.control.mpc_linear_solver = "mumps";
  EXPECT_EQ(MpcWorkerOptionsFor(robot, 0.02).mpc.linear_solver, optim::LinearSolver::kMumps);
  robot.control.mpc_linear_solver = "suitesparse";
  const MpcWorkerOptions wo = MpcWorkerOptionsFor(robot, 0.025);
  EXPECT_EQ(wo.mpc.linear_solver, optim::LinearSolver::kSuiteSparse);
  EXPECT_EQ(wo.solve_period_s, 0.025);
  EXPECT_EQ(wo.warm_up_leg_length_m, robot.control.stand_leg_length_m);
  const MpcWorker worker(robot.dynamics, robot.limits, BalanceDesign(robot), wo);
  EXPECT_EQ(worker.options().mpc.linear_solver, optim::LinearSolver::kSuiteSparse);
}

}  // namespace
}  // namespace wheelleg::runtime
