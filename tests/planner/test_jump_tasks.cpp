// Every task file of config/tasks/ (both presets) through the one multi-phase planner: accepted
// with max defect <= 1e-6 and every constraint re-checked here from the plan's own numbers by
// independent formulas (contact and friction from the model's ground force, the start and final
// states, the placement, the wheel's clearance from the obstacle by exact geometry, the hip
// motors through the five-bar report), the landing impulse against the momentum balance, and the
// plan reproduced by RK4 of its own model. The infeasible task ends within its time limit with a
// binding report. Task-file errors are named.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/leg_state.hpp"
#include "wheelleg/optim/sparse_nlp.hpp"
#include "wheelleg/planner/joint_constraints.hpp"
#include "wheelleg/planner/joint_loads.hpp"
#include "wheelleg/planner/jump_planner.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::planner {
namespace {

using I = PlanarIndex;

/// Distance from point p to the closed rectangle [x0, x1] x [z0, z1] (0 inside): the exact
/// geometry of the obstacles, independent of the planner's smooth corner rows.
double DistanceToBox(double px, double pz, double x0, double x1, double z0, double z1) {
  const double dx = std::max({x0 - px, 0.0, px - x1});
  const double dz = std::max({z0 - pz, 0.0, pz - z1});
  return std::hypot(dx, dz);
}

/// The obstacle's solid part as a box (the step and the ledge reach far to one side).
void ObstacleBox(const JumpTask& t, double* x0, double* x1, double* z0, double* z1) {
  constexpr double kFar = 100.0;
  *z0 = -kFar;
  switch (t.obstacle) {
    case ObstacleKind::kStep:
      *x0 = t.obstacle_x_m, *x1 = kFar, *z1 = t.landing_ground_m;
      break;
    case ObstacleKind::kBar:
      *x0 = t.obstacle_x_m, *x1 = t.obstacle_x_m + t.obstacle_depth_m;
      *z1 = t.push_ground_m + t.obstacle_height_m;
      break;
    case ObstacleKind::kLedge:
      *x0 = -kFar, *x1 = t.obstacle_x_m, *z1 = t.push_ground_m;
      break;
    case ObstacleKind::kNone:
      *x0 = *x1 = *z1 = -kFar;
      break;
  }
}

/// The flight is ballistic at every node: the CoM (CenterOfMass, the model's CoM formula) on
/// the parabola of the lift-off node, z_c(t) = z_c0 + v_z0 t - g t^2 / 2, x_c(t) = x_c0 + v_x0 t,
/// its velocity the parabola's, and the angular momentum about the CoM that of the lift-off
/// (FlightInvariants, its conservation tested in test_planar_model.cpp). Returns the worst CoM
/// position / velocity deviation (m, m/s).
double ExpectBallisticFlight(const JumpPlanner& planner, const JumpPlan& plan, double g) {
  constexpr double kTol = 1e-6;
  const int nodes = static_cast<int>(plan.time_s.size());
  int lo = 0;
  while (lo < nodes && plan.phase_index[lo] != 1) ++lo;
  const Eigen::Vector4d c0 = planner.model().CenterOfMass(plan.states.col(lo));
  std::array<double, 5> inv0{}, inv{};
  planner.model().FlightInvariants(plan.states.col(lo).data(), inv0.data(), nullptr);
  double worst = 0.0;
  for (int j = lo; j < nodes && plan.phase_index[j] == 1; ++j) {
    const double t = plan.time_s[j] - plan.time_s[lo];
    const PlanarState s = plan.states.col(j);
    const Eigen::Vector4d c = planner.model().CenterOfMass(s);
    const Eigen::Vector4d parabola(c0(0) + c0(2) * t, c0(1) + c0(3) * t - 0.5 * g * t * t, c0(2),
                                   c0(3) - g * t);
    worst = std::max(worst, (c - parabola).cwiseAbs().maxCoeff());
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(c(i), parabola(i), kTol) << "CoM " << i << " node " << j;
    planner.model().FlightInvariants(s.data(), inv.data(), nullptr);
    EXPECT_NEAR(inv[4], inv0[4], kTol) << "angular momentum node " << j;
  }
  std::printf("  flight CoM off the parabola by %.2e (m, m/s)\n", worst);
  return worst;
}

struct Case {
  const char* task;
  const char* robot;
};

constexpr Case kCases[] = {
    {"vertical_jump", "rm_infantry"}, {"vertical_jump", "dm_balance"},
    {"highest_jump", "rm_infantry"},  {"highest_jump", "dm_balance"},
    {"step_up", "rm_infantry"},       {"step_up", "dm_balance"},
    {"bar", "rm_infantry"},           {"bar", "dm_balance"},
    {"ledge", "rm_infantry"},         {"ledge", "dm_balance"},
};

class JumpTasks : public ::testing::TestWithParam<Case> {};

TEST_P(JumpTasks, TaskFileIsSolvedAndEveryConstraintHolds) {
  const Case c = GetParam();
  const std::string robot_file = std::string("config/") + c.robot + ".yaml";
  const std::string task_file = std::string("config/tasks/") + c.task + "_" + c.robot + ".yaml";
  const robot::RobotConfig robot = robot::LoadRobotConfig(robot_file);
  JumpTask file_task = JumpTask::FromFile(task_file);
  // Results must not depend on the machine's load (the suite also runs under ASan on 2 shared
  // cores): no wall-clock limit here; InfeasibleTaskEndsInTime... tests the limit itself.
  file_task.time_limit_s = 3600.0;
  JumpPlanner planner(robot.dynamics, robot.limits, file_task, &robot.five_bar.params);
  const JumpTask& task = planner.task();  // with the placement defaults resolved
  const JumpPlan plan = planner.Solve();
  const kinematics::FiveBar leg(robot.five_bar.params);
  const JointLoads loads = plan.time_s.empty() ? JointLoads{} : ComputeJointLoads(leg, plan);
  const PlanarState rk4 = plan.time_s.empty() ? PlanarState::Zero() : planner.Rk4Errors(plan);
  std::printf(
      "%s %s: %s, %d it, %.2f s, n %d m %d, defect %.1e, viol %.1e, apex rise %.4f m, "
      "clearance %.4f m, joint torque %.2f N*m, joint speed %.1f rad/s, impulse %.2f N*s, "
      "Fn peak %.2f mg, RK4 pos %.1e rate %.1e\n",
      c.task, c.robot, optim::ToString(plan.status), plan.iterations, plan.solve_time_s,
      plan.variables, plan.constraints, plan.max_defect, plan.max_violation, plan.apex_rise_m,
      plan.clearance_m, loads.peak_joint_torque_nm, loads.peak_joint_speed_radps,
      plan.landing_impulse_ns, plan.peak_landing_force_mg, rk4.head<kNq>().maxCoeff(),
      rk4.tail<kNs - kNq>().maxCoeff());
  for (int ph = 0; ph < 3 && !plan.time_s.empty(); ++ph) {
    const PlanarState e = planner.Rk4Errors(plan, ph);
    std::printf("  RK4 phase %d (%d intervals, %.3f s): pos %.1e rate %.1e\n", ph,
                task.intervals[ph], plan.durations_s[ph], e.head<kNq>().maxCoeff(),
                e.tail<kNs - kNq>().maxCoeff());
  }
  ASSERT_TRUE(plan.accepted) << optim::ToString(plan.status);
  EXPECT_LE(plan.max_defect, 1e-6);
  EXPECT_LE(plan.max_violation, 1e-6);
  constexpr double kTol = 1e-6;
  const double r = robot.dynamics.wheel_radius_m;
  const double mg = planner.model().params().total_mass_kg() * robot.dynamics.gravity_mps2;
  const int nodes = static_cast<int>(plan.time_s.size());
  // Start and final states (the balance controller takes over upright at the commanded speed).
  EXPECT_NEAR(plan.states(I::kXDot, 0), task.start_speed_mps, kTol);
  EXPECT_NEAR(plan.states(I::kLegLength, 0), task.start_leg_length_m, kTol);
  EXPECT_NEAR(plan.states(I::kXDot, nodes - 1), task.end_speed_mps, kTol);
  EXPECT_NEAR(plan.states(I::kLegLength, nodes - 1), task.end_leg_length_m, kTol);
  for (int i : {I::kTheta, I::kPhi, I::kThetaDot, I::kPhiDot, I::kLegLengthDot, I::kZDot}) {
    EXPECT_NEAR(plan.states(i, nodes - 1), 0.0, kTol) << "final state " << i;
  }
  double box_x0 = 0.0, box_x1 = 0.0, box_z0 = 0.0, box_z1 = 0.0;
  ObstacleBox(task, &box_x0, &box_x1, &box_z0, &box_z1);
  for (int j = 0; j < nodes; ++j) {
    const double x = plan.states(I::kX, j), z = plan.states(I::kZ, j);
    const double fn = plan.contact_forces(0, j), ft = plan.contact_forces(1, j);
    if (plan.phase[j] == Phase::kStance) {
      const double ground = plan.phase_index[j] == 0 ? task.push_ground_m : task.landing_ground_m;
      EXPECT_NEAR(z, r + ground, kTol) << "node " << j;  // on its ground
      EXPECT_GE(fn, task.min_normal_force_n - kTol) << "node " << j;
      EXPECT_LE(std::abs(ft), task.friction_coefficient * fn + kTol) << "node " << j;
      EXPECT_LE(fn, task.max_normal_force_mg * mg + kTol) << "node " << j;
      if (plan.phase_index[j] == 0 && std::isfinite(task.liftoff_x_max_m)) {
        EXPECT_LE(x, task.liftoff_x_max_m + kTol) << "node " << j;
      }
      if (plan.phase_index[j] == 2 && std::isfinite(task.touchdown_x_min_m)) {
        EXPECT_GE(x, task.touchdown_x_min_m - kTol) << "node " << j;
      }
    } else {
      EXPECT_GE(z, r + std::min(task.push_ground_m, task.landing_ground_m) - kTol);
      EXPECT_EQ(fn, 0.0);
      if (task.obstacle != ObstacleKind::kNone) {
        // No penetration of the obstacle (exact box distance), and the corner margin.
        EXPECT_GE(DistanceToBox(x, z, box_x0, box_x1, box_z0, box_z1), r - kTol) << "node " << j;
        for (const Eigen::Vector2d& k : planner.Corners()) {
          EXPECT_GE(std::hypot(x - k(0), z - k(1)), r + task.clearance_margin_m - kTol)
              << "node " << j;
        }
      }
    }
    EXPECT_LE(std::abs(plan.states(I::kTheta, j)), robot.limits.theta_max_rad + kTol);
    EXPECT_LE(std::abs(plan.states(I::kPhi, j)), robot.limits.phi_max_rad + kTol);
    EXPECT_GE(plan.states(I::kLegLength, j), robot.dynamics.leg_length_min_m - kTol);
    EXPECT_LE(plan.states(I::kLegLength, j), robot.dynamics.leg_length_max_m + kTol);
    EXPECT_LE(std::abs(plan.inputs(I::kHipTorque, j)), robot.limits.hip_torque_max_nm + kTol);
    EXPECT_LE(std::abs(plan.inputs(I::kLegForce, j)), task.leg_force_max_n + kTol);
  }
  if (task.obstacle != ObstacleKind::kNone) {
    EXPECT_GE(plan.corner_clearance_m, task.clearance_margin_m - kTol);
  }
  ExpectBallisticFlight(planner, plan, robot.dynamics.gravity_mps2);
  // Hip motors (the rows of joint_constraints.hpp, re-evaluated by the report): within the
  // torque limit and inside the torque-speed line at every node.
  // Poses the five-bar reports as not kOk (outside the joint-angle limits, which rows 4-5 of
  // joint_constraints.hpp bound, or near a singular knee, which the limits and the leg-length
  // range keep away: docs/robots.md "Joint-angle limits"): counted and printed.
  int not_ok = 0;
  for (int j = 0; j < nodes; ++j) {
    kinematics::JointVector q;
    const kinematics::FiveBarStatus st = leg.Inverse(
        plan.states(I::kLegLength, j),
        kinematics::Phi0FromTheta(plan.states(I::kTheta, j), plan.states(I::kPhi, j)), &q);
    if (st != kinematics::FiveBarStatus::kOk) {
      if (not_ok++ == 0)
        std::printf("  node %d: five-bar %s\n", j, std::string(ToString(st)).c_str());
    }
  }
  std::printf("  %d nodes outside the five-bar's kOk poses\n", not_ok);
  // Every node's hip-motor rows within their bounds (the NLP's rows at the returned plan).
  const JointConstraints joints(leg, JointMotorLimitsOf(leg.params()));
  for (int j = 0; j < nodes; ++j) {
    std::array<double, kNzp> zj{};
    for (int i = 0; i < kNs; ++i) zj[i] = plan.states(i, j);
    for (int i = 0; i < kNi; ++i) zj[kNs + i] = plan.inputs(i, j);
    std::array<double, JointConstraints::kRows> g{}, lo{}, hi{};
    ASSERT_TRUE(joints.Evaluate(zj.data(), g.data(), nullptr)) << "node " << j;
    joints.Bounds(lo.data(), hi.data());
    for (int rr = 0; rr < JointConstraints::kRows; ++rr) {
      EXPECT_GE(g[rr], lo[rr] - kTol) << JointConstraints::RowName(rr) << " node " << j;
      EXPECT_LE(g[rr], hi[rr] + kTol) << JointConstraints::RowName(rr) << " node " << j;
    }
  }
  EXPECT_LE(loads.peak_joint_torque_nm, leg.params().joint_torque_max_nm + kTol);
  EXPECT_EQ(loads.nodes_over_torque_limit, 0);
  EXPECT_EQ(loads.nodes_over_speed_line, 0);
  // Landing impulse = m |dz_com(touch-down)| must equal the vertical impulse the absorb phase's
  // ground force delivers beyond the weight, integral (Fn - m g) dt (momentum balance, the CoM at
  // rest vertically at the end), here by the trapezoid over the landing nodes: within 3 %.
  double impulse = 0.0;
  for (int j = 0; j + 1 < nodes; ++j) {
    if (plan.phase_index[j] != 2 || plan.phase_index[j + 1] != 2) continue;
    impulse += 0.5 * (plan.time_s[j + 1] - plan.time_s[j]) *
               (plan.contact_forces(0, j) + plan.contact_forces(0, j + 1) - 2.0 * mg);
  }
  EXPECT_NEAR(impulse, plan.landing_impulse_ns, 0.03 * plan.landing_impulse_ns + 1e-3);
  // RK4 re-integration of the plan's own model (20 sub-steps per interval, the trapezoid's linear
  // input) from every node to the next. Stated tolerance: positions within 5e-3 m (rad), rates
  // within 0.1 m/s (rad/s). Measured with the ballistic flight rows (docs/planner.md): worst
  // 2.3e-3 / 3.8e-2 (step_up and bar dm_balance); the tasks whose fast phases needed it have more
  // intervals there (bar: flight 40, bar dm_balance landing 40, ledge dm_balance landing 60; at
  // 20 they gave up to 2.9e-2 / 0.68). The error is the trapezoid's local error on the leg-angle
  // rate in the landing transient and the leg swing (the same model integrates both).
  for (int i = 0; i < kNq; ++i) EXPECT_LE(rk4(i), 5e-3) << "state " << i;
  for (int i = kNq; i < kNs; ++i) EXPECT_LE(rk4(i), 0.1) << "state " << i;
}

INSTANTIATE_TEST_SUITE_P(AllTaskFiles, JumpTasks, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           return std::string(i.param.task) + "_" + i.param.robot;
                         });

// Vertical jump: the ballistic apex of the plan within 1 cm of the target (issue 11); checked by
// the ballistic formula from the lift-off state computed here, not by the planner's own row.
TEST(JumpTaskGoldens, VerticalJumpApexIsTheBallisticApexOfTheLiftOffState) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/rm_infantry.yaml");
  const JumpTask task = JumpTask::FromFile("config/tasks/vertical_jump_rm_infantry.yaml");
  JumpPlanner planner(robot.dynamics, robot.limits, task, &robot.five_bar.params);
  const JumpPlan plan = planner.Solve();
  ASSERT_TRUE(plan.accepted);
  int liftoff = 0;
  while (plan.phase_index[liftoff] != 1) ++liftoff;
  const Eigen::Vector4d com = planner.model().CenterOfMass(plan.states.col(liftoff));
  const double g = robot.dynamics.gravity_mps2;
  PlanarState standing = PlanarState::Zero();
  standing(I::kZ) = robot.dynamics.wheel_radius_m;
  standing(I::kLegLength) = robot.dynamics.leg_length_max_m;
  const double reference = planner.model().CenterOfMass(standing)(1);
  const double apex = com(1) + com(3) * com(3) / (2.0 * g);  // z + v^2 / (2 g)
  EXPECT_NEAR(apex - reference, 0.15, 0.01);
}

// Highest jump: the maximum is at least the vertical-jump task's feasible 0.15 m (rm_infantry)
// and 0.05 m (dm_balance), and is reported against jump-planning.md section 7's table. Its
// rm-class row (13.4 kg, 20 N*m, 40 rad/s: 19.0 cm as computed in 7.2, 29.8 cm after the 7.3
// correction, an ideal model: massless legs, stroke 0.12-0.34 m) bounds it from above: the plan
// must not exceed the corrected 29.8 cm (the ideal model's massless legs, unlimited power below
// the speed line and the longer stroke all favour it). dm_balance has no row in that table.
TEST(JumpTaskGoldens, HighestJumpIsAtLeastAFeasibleJump) {
  for (const Case& c : {Case{"0.15", "rm_infantry"}, Case{"0.05", "dm_balance"}}) {
    const robot::RobotConfig robot =
        robot::LoadRobotConfig(std::string("config/") + c.robot + ".yaml");
    JumpPlanner planner(
        robot.dynamics, robot.limits,
        JumpTask::FromFile(std::string("config/tasks/highest_jump_") + c.robot + ".yaml"),
        &robot.five_bar.params);
    const JumpPlan plan = planner.Solve();
    ASSERT_TRUE(plan.accepted) << c.robot << " " << optim::ToString(plan.status);
    EXPECT_GE(plan.apex_rise_m, std::stod(c.task) - 1e-6) << c.robot;
    if (std::string(c.robot) == "rm_infantry") {
      EXPECT_LE(plan.apex_rise_m, 0.298) << c.robot;
    }
    std::printf("highest jump %s: CoM rise %.3f m (%s)\n", c.robot, plan.apex_rise_m,
                optim::ToString(plan.status));
  }
}

// The 1.0 m step has no plan, whatever the machine's speed: without a wall-clock limit and with
// 600 iterations, the solve ends not accepted. Before the flight was held ballistic at every
// node it ended "optimal" after 503 iterations (max defect 7.8e-9), the flight climbing 1.2 m
// between trapezoid nodes with bang-bang leg forces.
TEST(JumpTaskGoldens, OneMetreStepHasNoPlan) {
#if defined(__SANITIZE_ADDRESS__)
  // 600 iterations take about 170 s under ASan on the CI's 2 cores; the test checks the solve's
  // outcome (Release), the same code paths run under ASan in the time-limited test below.
  GTEST_SKIP() << "an outcome check of a 600-iteration solve: Release only";
#endif
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/rm_infantry.yaml");
  JumpTask task = JumpTask::FromFile("config/tasks/step_up_infeasible_rm_infantry.yaml");
  task.time_limit_s = 3600.0;
  task.max_iterations = 600;
  JumpPlanner planner(robot.dynamics, robot.limits, task, &robot.five_bar.params);
  const JumpPlan plan = planner.Solve();
  std::printf("1.0 m step without a time limit: %s after %d iterations, %.2f s, max defect %.2g\n",
              optim::ToString(plan.status), plan.iterations, plan.solve_time_s, plan.max_defect);
  EXPECT_FALSE(plan.accepted) << optim::ToString(plan.status);
  EXPECT_FALSE(optim::Succeeded(plan.status)) << optim::ToString(plan.status);
}

// An infeasible task (rm_infantry onto a 1.0 m step) ends within its time limit (10 s, plus 2 s
// for the set-up and the report) with a failure and a binding report whose worst entry is the
// plan's largest residual (on an idle machine it ended "optimal" in 7 s before the flight was
// held ballistic at every node; OneMetreStepHasNoPlan tests that independently of the load).
TEST(JumpTaskGoldens, InfeasibleTaskEndsInTimeWithTheBindingConstraints) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/rm_infantry.yaml");
  const JumpTask task = JumpTask::FromFile("config/tasks/step_up_infeasible_rm_infantry.yaml");
  JumpPlanner planner(robot.dynamics, robot.limits, task, &robot.five_bar.params);
  const JumpPlan plan = planner.Solve();
  EXPECT_FALSE(plan.accepted);
  EXPECT_LE(plan.solve_time_s, task.time_limit_s + 2.0);
  ASSERT_FALSE(plan.binding.empty()) << optim::ToString(plan.status);
  double worst = 0.0;
  int violated_families = 0;
  for (const BindingFamily& b : plan.binding) {
    std::printf("binding %s: %d violated, %d active, worst %.3g at node %d (t = %.3f s)\n",
                b.family.c_str(), b.violated, b.active, b.worst_violation, b.worst_node,
                b.worst_time_s);
    worst = std::max(worst, b.worst_violation);
    violated_families += b.violated > 0 ? 1 : 0;
    EXPECT_GE(b.worst_node, 0);
    EXPECT_LT(b.worst_node, static_cast<int>(plan.time_s.size()));
  }
  EXPECT_GE(violated_families, 1);
  EXPECT_DOUBLE_EQ(worst, std::max(plan.max_defect, plan.max_violation));
  std::printf("infeasible: %s after %d iterations, %.2f s\n", optim::ToString(plan.status),
              plan.iterations, plan.solve_time_s);
}

// The NLP's exact derivatives (Jacobian and Lagrangian Hessian, with the ballistic flight rows,
// their lift-off and flight-duration terms, the clearance and joint rows) against central
// differences of its own constraint values and gradients, at a solved step-up plan (with a bend
// so that no inequality is exactly at its kink), on the columns of a push node, the lift-off
// node, a mid-flight node, the touch-down node and the three durations.
TEST(JumpTaskGoldens, NlpDerivativesMatchCentralDifferences) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/rm_infantry.yaml");
  JumpTask task = JumpTask::FromFile("config/tasks/step_up_rm_infantry.yaml");
  task.time_limit_s = 3600.0;
  JumpPlanner planner(robot.dynamics, robot.limits, task, &robot.five_bar.params);
  const JumpPlan plan = planner.Solve();
  ASSERT_TRUE(plan.accepted);
  optim::SparseNlp& nlp = planner.nlp();
  const optim::NlpDimensions d = nlp.dimensions();
  const int nodes = static_cast<int>(plan.time_s.size());
  ASSERT_EQ(d.num_variables, kNzp * nodes + 3);
  std::vector<double> x(d.num_variables);
  for (int j = 0; j < nodes; ++j) {
    for (int i = 0; i < kNs; ++i) x[kNzp * j + i] = plan.states(i, j);
    for (int i = 0; i < kNi; ++i) x[kNzp * j + kNs + i] = plan.inputs(i, j);
  }
  for (int p = 0; p < 3; ++p) x[kNzp * nodes + p] = plan.durations_s[p];
  std::vector<double> lambda(d.num_constraints);
  for (int r = 0; r < d.num_constraints; ++r) lambda[r] = std::sin(0.7 * r + 0.3);
  const double sigma = 0.8;
  std::vector<int> jr(d.jacobian_nonzeros), jc(d.jacobian_nonzeros), hr(d.hessian_nonzeros),
      hc(d.hessian_nonzeros);
  nlp.JacobianStructure(jr.data(), jc.data());
  nlp.HessianStructure(hr.data(), hc.data());
  auto constraints = [&](const std::vector<double>& v) {
    std::vector<double> g(d.num_constraints);
    nlp.SetPoint(v.data());
    EXPECT_TRUE(nlp.Constraints(v.data(), g.data()));
    return g;
  };
  auto lagrangian_gradient = [&](const std::vector<double>& v) {
    std::vector<double> g(d.num_variables), jv(d.jacobian_nonzeros);
    nlp.SetPoint(v.data());
    EXPECT_TRUE(nlp.ObjectiveGradient(v.data(), g.data()));
    EXPECT_TRUE(nlp.JacobianValues(v.data(), jv.data()));
    for (double& e : g) e *= sigma;
    for (int k = 0; k < d.jacobian_nonzeros; ++k) g[jc[k]] += lambda[jr[k]] * jv[k];
    return g;
  };
  // Dense columns of the analytic Jacobian and Hessian (symmetrised from the lower triangle).
  std::vector<double> jv(d.jacobian_nonzeros), hv(d.hessian_nonzeros);
  nlp.SetPoint(x.data());
  ASSERT_TRUE(nlp.JacobianValues(x.data(), jv.data()));
  ASSERT_TRUE(nlp.HessianValues(x.data(), sigma, lambda.data(), hv.data()));
  int liftoff = 0;
  while (plan.phase_index[liftoff] != 1) ++liftoff;
  int touchdown = liftoff;
  while (plan.phase_index[touchdown + 1] == 1) ++touchdown;
  std::vector<int> columns;
  for (int j : {5, liftoff, (liftoff + touchdown) / 2, touchdown}) {
    for (int i = 0; i < kNzp; ++i) columns.push_back(kNzp * j + i);
  }
  for (int p = 0; p < 3; ++p) columns.push_back(kNzp * nodes + p);
  double worst_j = 0.0, worst_h = 0.0;
  int ballistic_entries = 0;
  for (int c : columns) {
    std::vector<double> ja(d.num_constraints, 0.0), ha(d.num_variables, 0.0);
    for (int k = 0; k < d.jacobian_nonzeros; ++k) {
      if (jc[k] == c) ja[jr[k]] += jv[k];
    }
    for (int k = 0; k < d.hessian_nonzeros; ++k) {
      if (hc[k] == c) ha[hr[k]] += hv[k];
      if (hr[k] == c && hc[k] != c) ha[hc[k]] += hv[k];
    }
    const double h = 1e-6 * std::max(1.0, std::abs(x[c]));
    std::vector<double> xp = x, xm = x;
    xp[c] += h;
    xm[c] -= h;
    const std::vector<double> gp = constraints(xp), gm = constraints(xm);
    for (int r = 0; r < d.num_constraints; ++r) {
      const double fd = (gp[r] - gm[r]) / (2.0 * h);
      worst_j = std::max(worst_j, std::abs(fd - ja[r]) / std::max(1.0, std::abs(fd)));
      // The flight's ballistic rows: rows kNs * n_push .. kNs * (n_push + n_flight), states
      // x, z, dx, dz, dphi of each interval (n_push = liftoff - 1 intervals before them).
      const int interval = r / kNs, state = r % kNs;
      const bool ballistic = r < kNs * (touchdown - 1) && interval >= liftoff - 1 &&
                             (state == 0 || state == 1 || state == 5 || state == 6 || state == 9);
      if (ballistic && ja[r] != 0.0) ++ballistic_entries;
    }
    const std::vector<double> lp = lagrangian_gradient(xp), lm = lagrangian_gradient(xm);
    for (int r = 0; r < d.num_variables; ++r) {
      const double fd = (lp[r] - lm[r]) / (2.0 * h);
      worst_h = std::max(worst_h, std::abs(fd - ha[r]) / std::max(1.0, std::abs(fd)));
    }
  }
  std::printf("NLP derivatives: worst scaled error Jacobian %.1e, Hessian %.1e (%zu columns)\n",
              worst_j, worst_h, columns.size());
  EXPECT_GT(ballistic_entries, 0);
  EXPECT_LT(worst_j, 1e-5);
  EXPECT_LT(worst_h, 1e-4);
}

std::string TaskError(const std::string& yaml) {
  try {
    (void)JumpTask::FromString(yaml, "task.yaml");
  } catch (const common::ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(JumpTaskFiles, BadValuesAreNamedWithFileKeyAndValue) {
  const std::string ok =
      "task: step_up\napex: {mode: none}\nstart: {leg_length_m: 0.2, speed_mps: 1.0}\n"
      "end: {leg_length_m: 0.2, speed_mps: 0.5}\nground: {push_m: 0.0, landing_m: 0.2}\n"
      "obstacle: {kind: step, x_m: 0.6}\n"
      "phases:\n  push: {intervals: 10, duration_s: [0.05, 0.6]}\n"
      "  flight: {intervals: 10, duration_s: [0.05, 1.0]}\n"
      "  landing: {intervals: 10, duration_s: [0.05, 1.0]}\n"
      "friction_coefficient: 0.6\nleg_force_max_n: 600\n";
  EXPECT_EQ(TaskError(ok), "no error");
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = ok;
    s.replace(s.find(from), from.size(), to);
    return TaskError(s);
  };
  struct Bad {
    std::string from, to, expect;
  };
  for (const Bad& b : {
           Bad{"apex: {mode: none}", "apex: {mode: none, rise: 1}", "apex.rise"},
           Bad{"apex: {mode: none}", "apex: {mode: highest}", "apex.mode"},
           Bad{"speed_mps: 1.0", "speed_mps: 9", "start.speed_mps"},
           Bad{"landing_m: 0.2", "landing_m: -0.2", "obstacle.kind"},
           Bad{"kind: step", "kind: wall", "obstacle.kind"},
           Bad{"kind: step, x_m: 0.6", "kind: bar, x_m: 0.6", "obstacle.height_m"},
           Bad{"[0.05, 0.6]", "[0.6, 0.05]", "phases.push.duration_s"},
           Bad{"intervals: 10, duration_s: [0.05, 0.6]", "intervals: 1, duration_s: [0.05, 0.6]",
               "phases.push.intervals"},
           Bad{"friction_coefficient: 0.6", "friction_coefficient: -1", "friction_coefficient"},
           Bad{"leg_force_max_n: 600", "leg_force_max_n: 600\njoint_limits: maybe", "joint_limits"},
           Bad{"leg_force_max_n: 600", "leg_force_max_n: 600\nleg_length_range_m: [0.3, 0.2]",
               "leg_length_range_m"},
           Bad{"leg_force_max_n: 600", "leg_force_max_n: 600\nsolver: {time_limit_s: 0}",
               "solver.time_limit_s"},
           Bad{"leg_force_max_n: 600", "leg_force_max_n: 600\napex_rise_m: 0.1", "apex_rise_m"},
       }) {
    const std::string e = with(b.from, b.to);
    EXPECT_NE(e.find("task.yaml"), std::string::npos) << e;
    EXPECT_NE(e.find(b.expect), std::string::npos) << b.to << " -> " << e;
  }
  // A value out of range names the value and the range.
  const std::string e = with("speed_mps: 1.0", "speed_mps: 9");
  EXPECT_NE(e.find('9'), std::string::npos) << e;
  EXPECT_NE(e.find('5'), std::string::npos) << e;  // the range [-5, 5]
}

TEST(JumpTaskFiles, TasksTheRobotCannotTakeAreNamedByThePlanner) {
  const robot::RobotConfig robot = robot::LoadRobotConfig("config/rm_infantry.yaml");
  JumpTask t = JumpTask::FromFile("config/tasks/step_up_rm_infantry.yaml");
  t.leg_length_min_m = 0.25;  // above the start leg length 0.20
  try {
    JumpPlanner planner(robot.dynamics, robot.limits, t);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("leg_length_range_m"), std::string::npos) << e.what();
  }
  t = JumpTask::FromFile("config/tasks/step_up_rm_infantry.yaml");
  t.landing_ground_m = -0.1;  // a "step" down
  EXPECT_THROW(JumpPlanner(robot.dynamics, robot.limits, t), std::invalid_argument);
}

}  // namespace
}  // namespace wheelleg::planner
