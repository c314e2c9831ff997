// `wheelleg leg`: five-bar leg bring-up (forward / inverse kinematics, VMC, workspace) for a
// robot configuration. Conventions: kinematics/include/wheelleg/kinematics/five_bar.hpp and
// leg_state.hpp, docs/kinematics.md.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "command_line.hpp"
#include "commands.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar_config.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::apps {
namespace {

using kinematics::FiveBar;
using kinematics::FiveBarConfig;
using kinematics::FiveBarPose;
using kinematics::FiveBarStatus;
using kinematics::JointVector;
using kinematics::LegSide;
using nlohmann::json;

constexpr double kPi = std::numbers::pi;
const common::Range kAngle = common::Range::Closed(-4.0 * kPi, 4.0 * kPi);

/// The robot file through the whole-file loader (which also rejects a dynamics.leg_length_range_m
/// the five-bar cannot reach upright, and a legs: motor missing from can:, at load time).
robot::RobotConfig LoadRobot(const std::string& path) { return robot::LoadRobotConfig(path); }

/// The hip motors (joint1, joint4) of one side, in the motor's own sense, through the drivers'
/// direction and zero_offset_rad (the one owner of that mapping).
Eigen::Vector2d MotorAngles(const robot::RobotConfig& r, LegSide side, const JointVector& q) {
  return {robot::MotorAngleFromJoint(r.motor(side, robot::LegJoint::kJoint1), q[0]),
          robot::MotorAngleFromJoint(r.motor(side, robot::LegJoint::kJoint4), q[1])};
}
JointVector JointAngles(const robot::RobotConfig& r, LegSide side, const Eigen::Vector2d& motor) {
  return {robot::JointAngleFromMotor(r.motor(side, robot::LegJoint::kJoint1), motor[0]),
          robot::JointAngleFromMotor(r.motor(side, robot::LegJoint::kJoint4), motor[1])};
}
Eigen::Vector2d MotorTorques(const robot::RobotConfig& r, LegSide side, const Eigen::Vector2d& t) {
  return {robot::MotorTorqueFromJoint(r.motor(side, robot::LegJoint::kJoint1), t[0]),
          robot::MotorTorqueFromJoint(r.motor(side, robot::LegJoint::kJoint4), t[1])};
}

std::vector<FlagSpec> CommonFlags() {
  return {{"robot", "FILE", "robot configuration, e.g. config/dm_balance.yaml", "", true},
          {"side", "left|right", "also show this leg's hip motor values (legs: and can: direction)",
           "", false},
          {"json", "", "machine-readable result on stdout", "", false}};
}

std::vector<FlagSpec> With(std::vector<FlagSpec> flags, const std::vector<FlagSpec>& more) {
  flags.insert(flags.begin() + 1, more.begin(), more.end());
  return flags;
}

std::optional<LegSide> SideOf(const CommandLine& cl) {
  if (!cl.Has("side")) return std::nullopt;
  return cl.Choice("side", {"left", "right"}, "left") == "left" ? LegSide::kLeft : LegSide::kRight;
}

/// Adds one side's motor values (angles or torques) to the JSON result and the text output.
void ReportMotor(const CommandLine& cl, const std::string& key, const std::string& label,
                 const std::string& unit, const Eigen::Vector2d& values, json* result,
                 std::ostream& out) {
  (*result)[key] = {values[0], values[1]};
  if (!cl.Has("json"))
    out << label << " = " << values[0] << ", " << values[1] << " " << unit << "\n";
}

json Matrix(const Eigen::Matrix2d& m) {
  return json::array({json::array({m(0, 0), m(0, 1)}), json::array({m(1, 0), m(1, 1)})});
}

json PoseJson(const FiveBarPose& p) {
  return {{"L0", p.leg_length_m},        {"phi0", p.phi0_rad},
          {"phi1", p.phi1_rad},          {"phi2", p.phi2_rad},
          {"phi3", p.phi3_rad},          {"phi4", p.phi4_rad},
          {"B", {p.b_m.x(), p.b_m.y()}}, {"C", {p.c_m.x(), p.c_m.y()}},
          {"D", {p.d_m.x(), p.d_m.y()}}, {"J", Matrix(p.jacobian)},
          {"knee_sin", p.knee_sin},      {"near_singular", p.near_singular}};
}

void PrintPose(const FiveBarPose& p, std::ostream& out) {
  out << std::setprecision(6) << "L0    = " << p.leg_length_m << " m\n"
      << "phi0  = " << p.phi0_rad << " rad (pi/2: vertical in the body)\n"
      << "phi1..phi4 = " << p.phi1_rad << ", " << p.phi2_rad << ", " << p.phi3_rad << ", "
      << p.phi4_rad << " rad\n"
      << "B = (" << p.b_m.x() << ", " << p.b_m.y() << ")  C = (" << p.c_m.x() << ", " << p.c_m.y()
      << ")  D = (" << p.d_m.x() << ", " << p.d_m.y() << ") m (x forward, y down)\n"
      << "J = [[" << p.jacobian(0, 0) << ", " << p.jacobian(0, 1) << "], [" << p.jacobian(1, 0)
      << ", " << p.jacobian(1, 1) << "]]   sin(phi3 - phi2) = " << p.knee_sin << "\n";
}

int Finish(FiveBarStatus status, bool as_json, json result, std::ostream& out, std::ostream& err) {
  result["status"] = std::string(kinematics::ToString(status));
  if (as_json) {
    out << result.dump(2) << "\n";
  } else {
    out << "status = " << kinematics::ToString(status) << "\n";
  }
  if (!kinematics::HasResult(status)) {
    err << "wheelleg leg: " << kinematics::ToString(status) << "\n";
    return 1;
  }
  return 0;
}

int RunFk(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl("wheelleg leg fk --robot FILE --phi1 RAD --phi4 RAD [flags]",
                 "Forward kinematics: L0, phi0, all link angles, the points B, C, D and J.\n"
                 "With --side and --motor, --phi1/--phi4 are that side's raw motor angles.",
                 With(CommonFlags(),
                      {{"phi1", "RAD", "rear joint A angle (five-bar frame)", "", true},
                       {"phi4", "RAD", "front joint E angle (five-bar frame)", "", true},
                       {"motor", "", "phi1/phi4 are motor angles of --side", "", false},
                       {"pitch", "RAD", "body pitch phi (> 0 nose-up) for theta", "0", false}}));
  if (!cl.Parse(args, out)) return 0;
  const robot::RobotConfig robot = LoadRobot(cl.Get("robot"));
  const FiveBarConfig& config = robot.five_bar;
  const FiveBar leg(config.params);
  Eigen::Vector2d input(cl.Number("phi1", kAngle), cl.Number("phi4", kAngle));
  const std::optional<LegSide> side = SideOf(cl);
  if (cl.Has("motor") && !side) throw UsageError("--motor needs --side left|right");
  const JointVector q = cl.Has("motor") ? JointAngles(robot, *side, input) : JointVector(input);
  FiveBarPose pose;
  const FiveBarStatus st = leg.Forward(q, &pose);
  json result = json::object();
  if (kinematics::HasResult(st)) {
    result = PoseJson(pose);
    const double theta =
        kinematics::ThetaFromPhi0(pose.phi0_rad, cl.NumberOr("pitch", 0.0, kAngle));
    result["theta"] = theta;
    if (!cl.Has("json")) {
      PrintPose(pose, out);
      out << "theta = " << theta << " rad (dynamics convention, > 0: hip ahead of the wheel)\n";
    }
  }
  if (side) {
    ReportMotor(cl, "motor_angle_rad", "motor angles", "rad", MotorAngles(robot, *side, q), &result,
                out);
  }
  return Finish(st, cl.Has("json"), result, out, err);
}

int RunIk(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl("wheelleg leg ik --robot FILE --length M --angle RAD [flags]",
                 "Inverse kinematics in the robot's assembly mode: the joint angles for a\n"
                 "virtual leg of length L0 and angle phi0 (pi/2 = vertical in the body).",
                 With(CommonFlags(), {{"length", "M", "virtual-leg length L0", "", true},
                                      {"angle", "RAD", "virtual-leg angle phi0", "", true}}));
  if (!cl.Parse(args, out)) return 0;
  const robot::RobotConfig robot = LoadRobot(cl.Get("robot"));
  const FiveBarConfig& config = robot.five_bar;
  const FiveBar leg(config.params);
  const double length = cl.Number("length", common::Range::Positive(5.0));
  const double angle = cl.Number("angle", kAngle);
  JointVector q;
  const FiveBarStatus st = leg.Inverse(length, angle, &q);
  json result = {{"L0", length}, {"phi0", angle}};
  if (kinematics::HasResult(st)) {
    result["phi1"] = q[0];
    result["phi4"] = q[1];
    if (!cl.Has("json")) {
      out << std::setprecision(6) << "phi1 = " << q[0] << " rad, phi4 = " << q[1] << " rad\n";
    }
    if (const auto side = SideOf(cl)) {
      ReportMotor(cl, "motor_angle_rad", "motor angles", "rad", MotorAngles(robot, *side, q),
                  &result, out);
    }
  }
  return Finish(st, cl.Has("json"), result, out, err);
}

int RunVmc(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl("wheelleg leg vmc --robot FILE --phi1 RAD --phi4 RAD --force N --torque NM",
                 "VMC: joint torques T = J^T [F; Tp] (uniformly scaled to the joint torque\n"
                 "limit, status torque_limited). F > 0 extends the leg; Tp is the dynamics\n"
                 "model's hip torque (> 0 drives theta up and the body nose-up).",
                 With(CommonFlags(), {{"phi1", "RAD", "rear joint A angle", "", true},
                                      {"phi4", "RAD", "front joint E angle", "", true},
                                      {"force", "N", "virtual force F along the leg", "", true},
                                      {"torque", "NM", "virtual hip torque Tp", "", true}}));
  if (!cl.Parse(args, out)) return 0;
  const robot::RobotConfig robot = LoadRobot(cl.Get("robot"));
  const FiveBarConfig& config = robot.five_bar;
  const FiveBar leg(config.params);
  const JointVector q(cl.Number("phi1", kAngle), cl.Number("phi4", kAngle));
  const double force = cl.Number("force", common::Range::Closed(-1e4, 1e4));
  const double torque = cl.Number("torque", common::Range::Closed(-1e3, 1e3));
  FiveBarPose pose;
  FiveBarStatus st = leg.Forward(q, &pose);
  json result = {{"phi1", q[0]}, {"phi4", q[1]}, {"F", force}, {"Tp", torque}};
  if (kinematics::HasResult(st)) {
    Eigen::Vector2d t;
    const FiveBarStatus vmc = leg.VirtualToJoint(pose, force, torque, &t);
    // joint_limit outranks torque_limited, which outranks near_singular.
    if (st != FiveBarStatus::kJointLimit && vmc != FiveBarStatus::kOk) st = vmc;
    result["L0"] = pose.leg_length_m;
    result["phi0"] = pose.phi0_rad;
    result["J"] = Matrix(pose.jacobian);
    result["T1"] = t[0];
    result["T2"] = t[1];
    if (!cl.Has("json")) {
      out << std::setprecision(6) << "T1 = " << t[0] << " N*m, T2 = " << t[1] << " N*m\n";
    }
    if (const auto side = SideOf(cl)) {
      ReportMotor(cl, "motor_torque_nm", "motor torques", "N*m", MotorTorques(robot, *side, t),
                  &result, out);
    }
  }
  return Finish(st, cl.Has("json"), result, out, err);
}

void Plot(const std::vector<kinematics::WorkspaceSample>& samples, const FiveBar& leg,
          const FiveBarConfig& config, const kinematics::LegLengthReach& reach,
          const std::string& png) {
  const std::string data = png + ".dat";
  {
    std::ofstream f(data);
    if (!f) throw std::runtime_error("cannot write " + data);
    f << std::setprecision(9);
    for (const auto& s : samples) {
      if (!kinematics::HasResult(s.status)) continue;
      FiveBarPose pose;
      (void)leg.Forward(JointVector(s.phi1_rad, s.phi4_rad), &pose);
      const bool within = leg.WithinLimits(JointVector(s.phi1_rad, s.phi4_rad));
      // columns: x forward, z up, L0, near-singular knee, within the joint limits
      f << s.x_c_m << " " << -s.y_c_m << " " << s.leg_length_m << " "
        << (pose.near_singular ? 1 : 0) << " " << (within ? 1 : 0) << "\n";
    }
  }
  const auto& g = config.params.geometry;
  std::ostringstream script;
  script << std::setprecision(4) << "set terminal pngcairo noenhanced size 900,760\n"
         << "set output '" << png << "'\n"
         << "set title \"wheel axle C of " << config.source << "  (x forward, z up)\\n"
         << "L0 reach within the joint limits " << reach.min_m << " .. " << reach.max_m
         << " m, vertical leg " << reach.vertical_min_m << " .. " << reach.vertical_max_m
         << " m\"\n"
         << "set xlabel 'x forward [m]   (hip motors: A at 0, E at " << g.l5_m << ")'\n"
         << "set ylabel 'z up [m]'\nset size ratio -1\nset grid\n"
         << "set key below\nset cblabel 'L0 [m]'\n"
         << "plot '" << data << "' using ($5 > 0 ? 1/0 : $1):2 with points pt 7 ps 0.3 "
         << "lc rgb '#c0c0c0' title 'outside the joint limits', "
         << "'' using ($5 > 0 ? $1 : 1/0):2:3 with points pt 7 ps 0.3 lc palette "
         << "title 'within the joint limits (colour: L0)', "
         << "'' using ($4 > 0 ? $1 : 1/0):2 with points pt 7 ps 0.5 lc rgb 'red' "
         << "title 'near-singular knee |sin(phi3 - phi2)| < " << config.params.singular_sin_min
         << "', '-' with linespoints lw 3 pt 7 lc rgb 'black' title 'A, E'\n0 0\n"
         << g.l5_m << " 0\ne\n";
  FILE* gp = popen("gnuplot", "w");
  if (gp == nullptr) throw std::runtime_error("cannot start gnuplot (Debian package gnuplot-nox)");
  const std::string text = script.str();
  std::fwrite(text.data(), 1, text.size(), gp);
  const int rc = pclose(gp);
  std::remove(data.c_str());
  if (rc != 0) throw std::runtime_error("gnuplot failed writing " + png);
}

int RunWorkspace(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl(
      "wheelleg leg workspace --robot FILE [--plot ws.png] [--grid N]",
      "Reachable leg length within the joint limits (whole joint box and the vertical\n"
      "leg) and the singular set on an N x N grid of the joint-limit box.",
      With(CommonFlags(), {{"plot", "PNG", "write a gnuplot figure of the workspace", "", false},
                           {"grid", "N", "grid size per joint", "121", false},
                           {"full", "",
                            "sample a full turn of each joint around its "
                            "limits (shows the singular set and the unreachable "
                            "region outside the limits)",
                            "", false}}));
  if (!cl.Parse(args, out)) return 0;
  if (cl.Has("side")) throw UsageError("--side has no meaning for workspace");
  const robot::RobotConfig robot = LoadRobot(cl.Get("robot"));
  const FiveBarConfig& config = robot.five_bar;
  const int n = static_cast<int>(cl.IntegerOr("grid", 121, 2, 1001));
  const auto reach = kinematics::ReachableLegLength(config);
  kinematics::FiveBarParams sampled = config.params;
  if (cl.Has("full")) {
    auto& sl = sampled.limits;
    const double mid1 = 0.5 * (sl.phi1_min_rad + sl.phi1_max_rad);
    const double mid4 = 0.5 * (sl.phi4_min_rad + sl.phi4_max_rad);
    sl = {mid1 - kPi, mid1 + kPi, mid4 - kPi, mid4 + kPi};
  }
  const auto samples = kinematics::SampleWorkspace(sampled, n);
  const FiveBar leg(config.params);
  json knee = json::array(), thigh = json::array();
  int unreachable = 0;
  const double s_min = config.params.singular_sin_min;
  for (const auto& s : samples) {
    if (!kinematics::HasResult(s.status)) {
      ++unreachable;
      continue;
    }
    FiveBarPose pose;
    (void)leg.Forward(JointVector(s.phi1_rad, s.phi4_rad), &pose);
    if (pose.near_singular) knee.push_back({s.phi1_rad, s.phi4_rad});
    if (std::abs(std::sin(pose.phi1_rad - pose.phi2_rad)) < s_min ||
        std::abs(std::sin(pose.phi3_rad - pose.phi4_rad)) < s_min) {
      thigh.push_back({s.phi1_rad, s.phi4_rad});
    }
  }
  const auto& l = config.params.limits;
  json result = {
      {"robot", config.source},
      {"phi1_limits", {l.phi1_min_rad, l.phi1_max_rad}},
      {"phi4_limits", {l.phi4_min_rad, l.phi4_max_rad}},
      {"L0_range", {reach.min_m, reach.max_m}},
      {"L0_vertical_range", {reach.vertical_min_m, reach.vertical_max_m}},
      {"grid", n},
      {"grid_phi1", {sampled.limits.phi1_min_rad, sampled.limits.phi1_max_rad}},
      {"grid_phi4", {sampled.limits.phi4_min_rad, sampled.limits.phi4_max_rad}},
      {"unreachable_samples", unreachable},
      {"singular", {{"knee_straight_or_folded", knee}, {"thigh_in_line_with_shank", thigh}}},
  };
  if (cl.Has("plot")) {
    Plot(samples, leg, config, reach, cl.Get("plot"));
    result["plot"] = cl.Get("plot");
  }
  if (!cl.Has("json")) {
    out << std::setprecision(6) << "L0 reach over the joint limits: " << reach.min_m << " .. "
        << reach.max_m << " m\nL0 reach with the leg vertical: " << reach.vertical_min_m << " .. "
        << reach.vertical_max_m << " m\n"
        << "grid " << n << " x " << n << ": " << unreachable << " unreachable, " << knee.size()
        << " near a straight/folded knee (|sin(phi3-phi2)| < " << s_min << "), " << thigh.size()
        << " with a thigh in line with its shank\n";
    if (cl.Has("plot")) out << "plot written to " << cl.Get("plot") << "\n";
  }
  return Finish(FiveBarStatus::kOk, cl.Has("json"), result, out, err);
}

}  // namespace

int RunLeg(Args args, std::ostream& out, std::ostream& err) {
  const std::string usage =
      "usage: wheelleg leg <fk|ik|vmc|workspace> --robot FILE [flags]   (each has --help)\n"
      "  fk         forward kinematics and Jacobian from joint (or motor) angles\n"
      "  ik         joint angles for a leg length and angle\n"
      "  vmc        joint torques for a virtual force F and hip torque Tp\n"
      "  workspace  reachable leg length and singular set (optionally a PNG plot)\n"
      "Exit code 1 when the status has no result (unreachable, invalid_input).\n";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    out << usage;
    return args.empty() ? 2 : 0;
  }
  const Args rest = args.subspan(1);
  if (args[0] == "fk") return RunFk(rest, out, err);
  if (args[0] == "ik") return RunIk(rest, out, err);
  if (args[0] == "vmc") return RunVmc(rest, out, err);
  if (args[0] == "workspace") return RunWorkspace(rest, out, err);
  throw UsageError("unknown action '" + args[0] + "' (fk, ik, vmc, workspace)");
}

}  // namespace wheelleg::apps
