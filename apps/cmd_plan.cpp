// wheelleg plan: the offline jump planner (planner/jump_planner.hpp) from a robot file and a task
// file (config/tasks/*.yaml); the plan as JSON (--out), CSV (--csv) and a picture (--plot: the
// robot's silhouette along the motion over the terrain, and curves), a summary on stdout (--json:
// machine-readable, with the binding report). Exit 0 if the plan was accepted (max defect and
// constraint violation within the task's max_defect), 1 otherwise (status and binding say why).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "command_line.hpp"
#include "commands.hpp"
#include "json_output.hpp"
#include "plan_gains.hpp"
#include "plot.hpp"
#include "wheelleg/planner/joint_loads.hpp"
#include "wheelleg/planner/jump_planner.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::apps {

namespace {

using Json = nlohmann::ordered_json;
namespace fs = std::filesystem;
using I = planner::PlanarIndex;

const char* kPhaseNames[3] = {"push", "flight", "landing"};

/// Everything one planning run produced (what the writers below read).
struct PlanRun {
  const planner::JumpPlanner* planner = nullptr;
  const planner::JumpPlan* plan = nullptr;
  planner::JointLoads loads;
  planner::PlanarState rk4 = planner::PlanarState::Zero();
  double joint_torque_max_nm = 0.0;
};

Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

/// The --json summary (keys fixed by issue 11, plus binding).
Json Summary(const PlanRun& r) {
  const planner::JumpPlan& p = *r.plan;
  Json s;
  s["status"] = optim::ToString(p.status);
  s["solve_time_s"] = p.solve_time_s;
  s["iterations"] = p.iterations;
  s["variables"] = p.variables;
  s["constraints"] = p.constraints;
  s["apex_height_m"] = Number(p.apex_height_m);
  // Dense check (planner/clearance.hpp): the minimum over the parts, each part, and where.
  s["clearance_m"] = Number(p.clearance_m);  // null: no obstacle
  s["clearance_wheel_m"] = Number(p.clearance.wheel.clearance_m);
  s["clearance_leg_m"] = Number(p.clearance.leg.clearance_m);
  s["clearance_body_m"] = Number(p.clearance.body.clearance_m);
  Json where;
  static constexpr const char* kPhases[] = {"push", "flight", "landing"};
  for (const auto& [name, m] :
       {std::pair<const char*, const planner::PartMinimum*>{"wheel", &p.clearance.wheel},
        {"leg", &p.clearance.leg},
        {"body", &p.clearance.body}}) {
    if (m->phase_index < 0) continue;
    where[name] = {{"time_s", m->time_s}, {"phase", kPhases[m->phase_index]}};
  }
  s["clearance_at"] = where.is_null() ? Json(nullptr) : where;
  s["corner_clearance_m"] = Number(p.corner_clearance_m);
  s["collision"] = p.clearance.collision.empty() ? Json(nullptr) : Json(p.clearance.collision);
  s["peak_joint_torque_nm"] = r.loads.peak_joint_torque_nm;
  s["peak_joint_speed_radps"] = r.loads.peak_joint_speed_radps;
  s["landing_impulse_ns"] = p.landing_impulse_ns;
  s["max_defect"] = p.max_defect;
  Json binding = Json::array();
  for (const planner::BindingFamily& b : p.binding) {
    binding.push_back({{"family", b.family},
                       {"violated", b.violated},
                       {"active", b.active},
                       {"worst_violation", b.worst_violation},
                       {"worst_node", b.worst_node},
                       {"worst_time_s", b.worst_time_s}});
  }
  s["binding"] = binding;
  return s;
}

/// plan.json: the summary, the plan's scalars and its nodes. The one writer of plan.json: new
/// per-node series (e.g. tracking gains) are one more key here.
Json PlanJson(const PlanRun& r) {
  const planner::JumpPlan& p = *r.plan;
  Json j;
  j["summary"] = Summary(r);
  j["accepted"] = p.accepted;
  j["task"] = r.planner->task().name;
  j["apex_rise_m"] = p.apex_rise_m;
  j["max_violation"] = p.max_violation;
  j["peak_landing_force_mg"] = p.peak_landing_force_mg;
  j["joint_torque_max_nm"] = r.joint_torque_max_nm;
  j["durations_s"] = {p.durations_s[0], p.durations_s[1], p.durations_s[2]};
  j["rk4_max_error"] = ToJson(Eigen::MatrixXd(r.rk4.transpose()));
  j["state_names"] = {"x_m",    "z_m",    "theta_rad",    "leg_length_m",    "phi_rad",
                      "dx_mps", "dz_mps", "dtheta_radps", "dleg_length_mps", "dphi_radps"};
  j["input_names"] = {"wheel_torque_nm", "hip_torque_nm", "leg_force_n"};
  j["time_s"] = p.time_s;
  Json phases = Json::array();
  for (int ph : p.phase_index) phases.push_back(kPhaseNames[ph]);
  j["phase"] = phases;
  j["states"] = ToJson(Eigen::MatrixXd(p.states.transpose()));
  j["inputs"] = ToJson(Eigen::MatrixXd(p.inputs.transpose()));
  j["contact_forces_n"] = ToJson(Eigen::MatrixXd(p.contact_forces.transpose()));
  j["joint_angles_rad"] = ToJson(Eigen::MatrixXd(r.loads.angle_rad.transpose()));
  j["joint_torques_nm"] = ToJson(Eigen::MatrixXd(r.loads.torque_nm.transpose()));
  j["joint_speeds_radps"] = ToJson(Eigen::MatrixXd(r.loads.speed_radps.transpose()));
  return j;
}

/// What a reader of plan.json needs to execute it (sim/plan_file.hpp): the robot it was planned
/// for and the task's geometry and start / end values.
void AppendRobotAndTask(const robot::RobotConfig& robot, const std::string& task_file,
                        const planner::JumpTask& t, Json* j) {
  const auto& d = robot.dynamics;
  (*j)["robot"] = {{"name", robot.name},
                   {"file", robot.file},
                   {"wheel_radius_m", d.wheel_radius_m},
                   {"total_mass_kg", d.body_mass_kg + d.leg_mass_kg + d.wheel_mass_kg}};
  const char* kind = t.obstacle == planner::ObstacleKind::kStep    ? "step"
                     : t.obstacle == planner::ObstacleKind::kBar   ? "bar"
                     : t.obstacle == planner::ObstacleKind::kLedge ? "ledge"
                                                                   : "none";
  (*j)["task_file"] = task_file;
  (*j)["task_spec"] = {{"name", t.name},
                       {"obstacle", kind},
                       {"obstacle_x_m", t.obstacle_x_m},
                       {"obstacle_height_m", t.obstacle_height_m},
                       {"obstacle_depth_m", t.obstacle_depth_m},
                       {"push_ground_m", t.push_ground_m},
                       {"landing_ground_m", t.landing_ground_m},
                       {"start_leg_length_m", t.start_leg_length_m},
                       {"end_leg_length_m", t.end_leg_length_m},
                       {"start_speed_mps", t.start_speed_mps},
                       {"end_speed_mps", t.end_speed_mps}};
}

void WriteCsv(const std::string& path, const PlanRun& r) {
  const planner::JumpPlan& plan = *r.plan;
  std::ofstream f(path);
  if (!f) throw std::runtime_error("plan: cannot write --csv " + path);
  f << "t_s,phase,x_m,z_m,theta_rad,leg_length_m,phi_rad,dx_mps,dz_mps,dtheta_radps,"
       "dleg_length_mps,dphi_radps,wheel_torque_nm,hip_torque_nm,leg_force_n,normal_force_n,"
       "tangential_force_n,com_x_m,com_z_m,phi1_rad,phi4_rad,joint1_torque_nm,joint4_torque_nm,"
       "joint1_speed_radps,joint4_speed_radps\n";
  for (int j = 0; j < static_cast<int>(plan.time_s.size()); ++j) {
    const Eigen::Vector4d com = r.planner->model().CenterOfMass(plan.states.col(j));
    f << plan.time_s[j] << ',' << kPhaseNames[plan.phase_index[j]];
    for (int i = 0; i < planner::kNs; ++i) f << ',' << plan.states(i, j);
    for (int i = 0; i < planner::kNi; ++i) f << ',' << plan.inputs(i, j);
    f << ',' << plan.contact_forces(0, j) << ',' << plan.contact_forces(1, j) << ',' << com(0)
      << ',' << com(1) << ',' << r.loads.angle_rad(0, j) << ',' << r.loads.angle_rad(1, j) << ','
      << r.loads.torque_nm(0, j) << ',' << r.loads.torque_nm(1, j) << ','
      << r.loads.speed_radps(0, j) << ',' << r.loads.speed_radps(1, j) << '\n';
  }
}

/// The silhouette files of --plot: terrain, wheels, legs (five-bar where its IK succeeds, else
/// the virtual leg), bodies at 9 instants; polylines in world coordinates (x forward, z up).
void WriteSilhouette(const fs::path& dir, const PlanRun& r, const kinematics::FiveBar& leg,
                     const robot::RobotConfig& robot) {
  const planner::JumpPlan& plan = *r.plan;
  const planner::JumpTask& task = r.planner->task();
  const double radius = robot.dynamics.wheel_radius_m;
  const double body_l = robot.dynamics.body_com_offset_m;
  auto open = [&](const char* name) {
    std::ofstream f(dir / name);
    if (!f) throw std::runtime_error("plan: cannot write " + (dir / name).string());
    f << "x_m,z_m\n";
    return f;
  };
  std::ofstream terrain = open("terrain.csv"), wheels = open("wheels.csv"), legs = open("legs.csv"),
                bodies = open("bodies.csv");
  const int nodes = static_cast<int>(plan.time_s.size());
  const double x_lo = plan.states.row(I::kX).minCoeff() - 0.3;
  const double x_hi = plan.states.row(I::kX).maxCoeff() + 0.3;
  const double g0 = task.push_ground_m, g1 = task.landing_ground_m;
  terrain << '\n';
  switch (task.obstacle) {
    case planner::ObstacleKind::kStep:
    case planner::ObstacleKind::kLedge:
      terrain << x_lo << ',' << g0 << '\n'
              << task.obstacle_x_m << ',' << g0 << '\n'
              << task.obstacle_x_m << ',' << g1 << '\n'
              << x_hi << ',' << g1 << '\n';
      break;
    case planner::ObstacleKind::kBar: {
      const double top = g0 + task.obstacle_height_m,
                   x1 = task.obstacle_x_m + task.obstacle_depth_m;
      terrain << x_lo << ',' << g0 << '\n'
              << task.obstacle_x_m << ',' << g0 << '\n'
              << task.obstacle_x_m << ',' << top << '\n'
              << x1 << ',' << top << '\n'
              << x1 << ',' << g0 << '\n'
              << x_hi << ',' << g0 << '\n';
      break;
    }
    case planner::ObstacleKind::kNone:
      terrain << x_lo << ',' << g0 << '\n' << x_hi << ',' << g0 << '\n';
      break;
  }
  constexpr int kShots = 9;
  for (int shot = 0; shot < kShots; ++shot) {
    const int j = (nodes - 1) * shot / (kShots - 1);
    const double x = plan.states(I::kX, j), z = plan.states(I::kZ, j);
    const double th = plan.states(I::kTheta, j), l0 = plan.states(I::kLegLength, j);
    const double ph = plan.states(I::kPhi, j);
    wheels << '\n';
    for (int k = 0; k <= 24; ++k) {
      const double a = 2.0 * std::numbers::pi * k / 24.0;
      wheels << x + radius * std::cos(a) << ',' << z + radius * std::sin(a) << '\n';
    }
    const Eigen::Vector2d hip(x + l0 * std::sin(th), z + l0 * std::cos(th));
    // Five-bar frame (x forward, y down, origin at A) to world: hip + Rot(phi) (px - l5/2, -py).
    kinematics::JointVector q;
    kinematics::FiveBarPose pose;
    const double l5 = leg.params().geometry.l5_m;
    const double cp = std::cos(ph), sp = std::sin(ph);
    auto world = [&](const Eigen::Vector2d& p) {
      const double a = p.x() - 0.5 * l5, b = -p.y();
      const Eigen::Vector2d w = hip + Eigen::Vector2d(cp * a - sp * b, sp * a + cp * b);
      return std::to_string(w.x()) + "," + std::to_string(w.y()) + "\n";
    };
    legs << '\n';
    if (leg.Inverse(l0, kinematics::Phi0FromTheta(th, ph), &q) == kinematics::FiveBarStatus::kOk &&
        leg.Forward(q, &pose) == kinematics::FiveBarStatus::kOk) {
      legs << world({0.0, 0.0}) << world(pose.b_m) << world(pose.c_m) << world(pose.d_m)
           << world({l5, 0.0}) << world({0.0, 0.0});
    } else {
      legs << x << ',' << z << '\n' << hip.x() << ',' << hip.y() << '\n';
    }
    // Body: a box from the hip to twice its CoM distance, 0.6 x that long, pitched by phi.
    const double half = 0.6 * std::max(body_l, 0.05);
    const Eigen::Vector2d up(-std::sin(ph), std::cos(ph)), fwd(std::cos(ph), std::sin(ph));
    const Eigen::Vector2d c0 = hip + fwd * half, c1 = hip - fwd * half;
    const Eigen::Vector2d c2 = c1 + up * 2.0 * std::max(body_l, 0.03),
                          c3 = c0 + up * 2.0 * std::max(body_l, 0.03);
    bodies << '\n';
    for (const Eigen::Vector2d& c : {c0, c1, c2, c3, c0}) bodies << c.x() << ',' << c.y() << '\n';
  }
}

std::string RenderPlan(const fs::path& png, const PlanRun& r, const kinematics::FiveBar& leg,
                       const robot::RobotConfig& robot) {
  const fs::path dir = fs::path(png.string() + ".d");
  fs::create_directories(dir);
  const std::string csv = (dir / "plan.csv").string();
  WriteCsv(csv, r);
  WriteSilhouette(dir, r, leg, robot);
  auto shape = [&](const char* file, const char* title) {
    PlotSeries s{(dir / file).string(), "x_m", "z_m", title, false};
    s.polylines = true;
    return s;
  };
  auto curve = [&](const char* col, const char* title) {
    return PlotSeries{csv, "t_s", col, title, false};
  };
  PlotFigure fig;
  fig.png = png.string();
  fig.title = "wheelleg plan: " + r.planner->task().name + " (" + robot.name + ", " +
              optim::ToString(r.plan->status) + ")";
  fig.panel_height_px = 260;
  PlotPanel scene{"z [m]", {}, "x [m]", true};
  scene.series = {shape("terrain.csv", "terrain"),
                  shape("wheels.csv", "wheel"),
                  shape("legs.csv", "leg"),
                  shape("bodies.csv", "body"),
                  PlotSeries{csv, "x_m", "z_m", "axle path", false},
                  PlotSeries{csv, "com_x_m", "com_z_m", "CoM path", false}};
  PlotPanel heights{
      "m", {curve("z_m", "axle z"), curve("com_z_m", "CoM z"), curve("leg_length_m", "L0")}};
  PlotPanel forces{
      "N", {curve("leg_force_n", "leg force F"), curve("normal_force_n", "normal force Fn")}};
  PlotPanel joints{
      "N*m",
      {curve("joint1_torque_nm", "hip motor 1"), curve("joint4_torque_nm", "hip motor 4"),
       curve("hip_torque_nm", "Tp (both legs)")},
      "t [s]"};
  fig.panels = {scene, heights, forces, joints};
  return RenderPlots({fig}, dir / "plot.gp", dir / "gnuplot.log");
}

}  // namespace

int RunPlan(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl(
      "wheelleg plan [flags]",
      "Offline jump plan (multi-phase collocation, Ipopt) of a robot for a task file\n"
      "(config/tasks/*.yaml: vertical_jump, highest_jump, step_up, bar, ledge). Exit 0 if the\n"
      "plan was accepted (max defect and violation <= the task's max_defect), 1 otherwise\n"
      "(the summary's binding names the constraint families that bind). Joint torques and\n"
      "speeds are reported through the five-bar VMC (docs/planner.md).",
      {{"robot", "FILE", "robot file (config/*.yaml)", "", true},
       {"task", "FILE", "task file (config/tasks/*.yaml)", "", true},
       {"out", "FILE", "the plan as JSON (summary and nodes: time, phase, states, inputs, joints)",
        "", false},
       {"csv", "FILE", "the plan as CSV, one row per node", "", false},
       {"plot", "FILE", "PNG: silhouette along the motion and curves (gnuplot)", "", false},
       {"linear-solver", "NAME",
        "mumps|suitesparse (overrides the robot file's control.planner.linear_solver)",
        "robot file, else mumps", false},
       {"time-limit-s", "SECONDS",
        "wall-clock limit of the solve (overrides the task's solver.time_limit_s)", "", false},
       {"json", "", "machine-readable summary on stdout", "", false}});
  if (!cl.Parse(args, out)) return 0;
  const bool ls_flag = cl.Has("linear-solver");
  const std::string ls_flag_name = cl.GetOr("linear-solver", "");
  if (ls_flag && !optim::ParseLinearSolver(ls_flag_name)) {
    throw UsageError("--linear-solver = '" + ls_flag_name + "': must be one of mumps|suitesparse");
  }
  const robot::RobotConfig robot = robot::LoadRobotConfig(cl.Get("robot"));
  // The flag, else the robot file's control.planner.linear_solver (checked by the loader).
  const std::string ls_name = ls_flag ? ls_flag_name : robot.control.planner_linear_solver;
  const std::optional<optim::LinearSolver> ls = optim::ParseLinearSolver(ls_name);
  if (!ls) throw UsageError("linear solver '" + ls_name + "': must be one of mumps|suitesparse");
  err << "plan: linear solver " << ls_name
      << (ls_flag ? " (--linear-solver)" : " (robot file control.planner.linear_solver)") << "\n";
  planner::JumpTask task = planner::JumpTask::FromFile(cl.Get("task"));
  if (cl.Has("time-limit-s")) {
    task.time_limit_s = cl.Number("time-limit-s", common::Range::Positive(3600.0));
  }
  planner::JumpPlanner planner(robot.dynamics, robot.limits, task, &robot.five_bar.params, *ls);
  const planner::JumpPlan plan = planner.Solve();
  const kinematics::FiveBar leg(robot.five_bar.params);
  PlanRun run;
  run.planner = &planner;
  run.plan = &plan;
  run.joint_torque_max_nm = leg.params().joint_torque_max_nm;
  if (!plan.time_s.empty()) {
    run.loads = planner::ComputeJointLoads(leg, plan);
    run.rk4 = planner.Rk4Errors(plan);
  }
  const Json summary = Summary(run);
  if (cl.Has("out") && !plan.time_s.empty()) {
    std::ofstream f(cl.Get("out"));
    if (!f) throw std::runtime_error("plan: cannot write --out " + cl.Get("out"));
    Json j = PlanJson(run);
    AppendRobotAndTask(robot, cl.Get("task"), task, &j);
    AppendTrackingGains(planner.model(), plan, robot.limits, task.leg_force_max_n, &j);
    f << j.dump(1) << '\n';
  }
  if (cl.Has("csv") && !plan.time_s.empty()) WriteCsv(cl.Get("csv"), run);
  if (cl.Has("plot") && !plan.time_s.empty()) {
    const std::string e = RenderPlan(cl.Get("plot"), run, leg, robot);
    if (!e.empty()) err << "plan: --plot: " << e << '\n';
  }
  if (cl.Has("json")) {
    out << summary.dump(2) << '\n';
  } else {
    out << "status " << summary["status"].get<std::string>()
        << (plan.accepted ? " (accepted)" : " (NOT accepted)") << ", " << plan.iterations
        << " iterations, " << plan.solve_time_s << " s, " << plan.variables << " variables, "
        << plan.constraints << " constraints\n"
        << "apex " << plan.apex_rise_m << " m above the CoM standing at the longest leg; phases "
        << plan.durations_s[0] << " / " << plan.durations_s[1] << " / " << plan.durations_s[2]
        << " s; clearance " << plan.clearance_m << " m (wheel " << plan.clearance.wheel.clearance_m
        << ", leg " << plan.clearance.leg.clearance_m << ", body "
        << plan.clearance.body.clearance_m << "); landing impulse " << plan.landing_impulse_ns
        << " N*s\nmax defect " << plan.max_defect << ", max violation " << plan.max_violation
        << "; peak joint torque " << run.loads.peak_joint_torque_nm << " N*m (limit "
        << run.joint_torque_max_nm << "), peak joint speed " << run.loads.peak_joint_speed_radps
        << " rad/s\n";
    for (const planner::BindingFamily& b : plan.binding) {
      out << "  binding " << b.family << ": " << b.violated << " violated, " << b.active
          << " active, worst " << b.worst_violation << " at node " << b.worst_node
          << " (t = " << b.worst_time_s << " s)\n";
    }
  }
  if (!plan.accepted) {
    err << "plan: not accepted (" << optim::ToString(plan.status)
        << (plan.clearance.collision.empty() ? "" : "; " + plan.clearance.collision) << ")\n";
  }
  return plan.accepted ? 0 : 1;
}

}  // namespace wheelleg::apps
