#include "wheelleg/sim/plan_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "wheelleg/common/config_section.hpp"

namespace wheelleg::sim {
namespace {

using Json = nlohmann::json;
using common::ConfigError;

/// Reads keys of one JSON file; every error names the file and the dotted key.
class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const {
    throw ConfigError(path_ + ": plan file: " + key + ": " + problem);
  }
  const Json& At(const Json& obj, const std::string& parent, const std::string& key) const {
    const std::string name = parent.empty() ? key : parent + "." + key;
    if (!obj.is_object() || !obj.contains(key)) Fail(name, "missing");
    return obj.at(key);
  }
  double Number(const Json& v, const std::string& key) const {
    if (!v.is_number()) Fail(key, "not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) Fail(key, "not finite");
    return d;
  }
  double Number(const Json& obj, const std::string& parent, const std::string& key) const {
    return Number(At(obj, parent, key), parent.empty() ? key : parent + "." + key);
  }
  std::string String(const Json& obj, const std::string& parent, const std::string& key) const {
    const Json& v = At(obj, parent, key);
    if (!v.is_string()) Fail(parent.empty() ? key : parent + "." + key, "not a string");
    return v.get<std::string>();
  }
  /// An array of `rows` rows of `cols` finite numbers as a cols x rows matrix (one column per
  /// node, the planner's layout).
  Eigen::MatrixXd Nodes(const Json& obj, const std::string& key, std::size_t rows,
                        Eigen::Index cols) const {
    const Json& v = At(obj, "", key);
    if (!v.is_array() || v.size() != rows) {
      Fail(key, "must be an array of " + std::to_string(rows) + " rows (one per node)");
    }
    Eigen::MatrixXd m(cols, static_cast<Eigen::Index>(rows));
    for (std::size_t j = 0; j < rows; ++j) {
      const Json& row = v[j];
      const std::string where = key + "[" + std::to_string(j) + "]";
      if (!row.is_array() || row.size() != static_cast<std::size_t>(cols)) {
        Fail(where, "must be an array of " + std::to_string(cols) + " numbers");
      }
      for (Eigen::Index i = 0; i < cols; ++i) {
        m(i, static_cast<Eigen::Index>(j)) =
            Number(row[static_cast<std::size_t>(i)], where + "[" + std::to_string(i) + "]");
      }
    }
    return m;
  }

 private:
  std::string path_;
};

bool SameValue(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

}  // namespace

PlanFile ReadPlanFile(const std::string& path, const robot::RobotConfig& robot) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path + ": plan file: cannot read it (no such file?)");
  std::ostringstream text;
  text << f.rdbuf();
  Json j;
  try {
    j = Json::parse(text.str());
  } catch (const Json::exception& e) {
    throw ConfigError(path + ": plan file: malformed JSON (" + e.what() + ")");
  }
  const Reader r(path);
  if (!j.is_object()) r.Fail("(top level)", "must be a JSON object (wheelleg plan --out)");
  PlanFile out;
  // The robot it was planned for.
  const Json& rb = r.At(j, "", "robot");
  out.robot_name = r.String(rb, "robot", "name");
  if (out.robot_name != robot.name) {
    r.Fail("robot.name", "planned for robot '" + out.robot_name + "', not for '" + robot.name +
                             "' (" + robot.file + "): plan it for this robot");
  }
  const auto& d = robot.dynamics;
  const double radius = r.Number(rb, "robot", "wheel_radius_m");
  const double mass = r.Number(rb, "robot", "total_mass_kg");
  const double own_mass = d.body_mass_kg + d.leg_mass_kg + d.wheel_mass_kg;
  if (!SameValue(radius, d.wheel_radius_m) || !SameValue(mass, own_mass)) {
    r.Fail("robot", "planned with wheel radius " + common::FormatNumber(radius) +
                        " m and total mass " + common::FormatNumber(mass) + " kg; " + robot.file +
                        " has " + common::FormatNumber(d.wheel_radius_m) + " m and " +
                        common::FormatNumber(own_mass) + " kg (re-plan after a robot change)");
  }
  // The task.
  const Json& ts = r.At(j, "", "task_spec");
  planner::JumpTask& t = out.task;
  t.name = r.String(ts, "task_spec", "name");
  const std::string kind = r.String(ts, "task_spec", "obstacle");
  if (kind == "none") {
    t.obstacle = planner::ObstacleKind::kNone;
  } else if (kind == "step") {
    t.obstacle = planner::ObstacleKind::kStep;
  } else if (kind == "bar") {
    t.obstacle = planner::ObstacleKind::kBar;
  } else if (kind == "ledge") {
    t.obstacle = planner::ObstacleKind::kLedge;
  } else {
    r.Fail("task_spec.obstacle", "'" + kind + "' is not one of none|step|bar|ledge");
  }
  t.obstacle_x_m = r.Number(ts, "task_spec", "obstacle_x_m");
  t.obstacle_height_m = r.Number(ts, "task_spec", "obstacle_height_m");
  t.obstacle_depth_m = r.Number(ts, "task_spec", "obstacle_depth_m");
  t.push_ground_m = r.Number(ts, "task_spec", "push_ground_m");
  t.landing_ground_m = r.Number(ts, "task_spec", "landing_ground_m");
  t.start_leg_length_m = r.Number(ts, "task_spec", "start_leg_length_m");
  t.end_leg_length_m = r.Number(ts, "task_spec", "end_leg_length_m");
  t.start_speed_mps = r.Number(ts, "task_spec", "start_speed_mps");
  t.end_speed_mps = r.Number(ts, "task_spec", "end_speed_mps");
  // The plan.
  planner::JumpPlan& p = out.plan;
  const Json& accepted = r.At(j, "", "accepted");
  if (!accepted.is_boolean()) r.Fail("accepted", "not true/false");
  p.accepted = accepted.get<bool>();
  if (!p.accepted) r.Fail("accepted", "false: the planner did not accept this plan");
  const std::string status = r.String(r.At(j, "", "summary"), "summary", "status");
  bool known = false;
  for (int k = 0; k < optim::kNumSolveStatus; ++k) {
    const auto st = static_cast<optim::SolveStatus>(k);
    if (status == optim::ToString(st)) {
      p.status = st;
      known = true;
    }
  }
  if (!known) r.Fail("summary.status", "'" + status + "' is not a solver status");
  const Json& times = r.At(j, "", "time_s");
  if (!times.is_array() || times.size() < 2) r.Fail("time_s", "must be an array of >= 2 numbers");
  const std::size_t nodes = times.size();
  for (std::size_t k = 0; k < nodes; ++k) {
    p.time_s.push_back(r.Number(times[k], "time_s[" + std::to_string(k) + "]"));
  }
  const Json& phases = r.At(j, "", "phase");
  if (!phases.is_array() || phases.size() != nodes) {
    r.Fail("phase", "must be an array of " + std::to_string(nodes) + " phase names (one per node)");
  }
  for (std::size_t k = 0; k < nodes; ++k) {
    const Json& ph = phases[k];
    const std::string name = ph.is_string() ? ph.get<std::string>() : std::string();
    const int index = name == "push" ? 0 : name == "flight" ? 1 : name == "landing" ? 2 : -1;
    if (index < 0) {
      r.Fail("phase[" + std::to_string(k) + "]", "must be one of push|flight|landing");
    }
    p.phase_index.push_back(index);
    p.phase.push_back(index == 1 ? planner::Phase::kFlight : planner::Phase::kStance);
  }
  p.states = r.Nodes(j, "states", nodes, planner::kNs);
  p.inputs = r.Nodes(j, "inputs", nodes, planner::kNi);
  p.contact_forces = r.Nodes(j, "contact_forces_n", nodes, 2);
  const Json& dur = r.At(j, "", "durations_s");
  if (!dur.is_array() || dur.size() != 3) r.Fail("durations_s", "must be 3 numbers");
  for (std::size_t k = 0; k < 3; ++k) {
    p.durations_s[k] = r.Number(dur[k], "durations_s[" + std::to_string(k) + "]");
  }
  const Json& summary = r.At(j, "", "summary");
  p.apex_height_m = r.Number(summary, "summary", "apex_height_m");
  const Json& clearance = r.At(summary, "summary", "clearance_m");
  p.clearance_m = clearance.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                      : r.Number(clearance, "summary.clearance_m");
  p.apex_rise_m = r.Number(j, "", "apex_rise_m");
  p.max_defect = r.Number(summary, "summary", "max_defect");
  return out;
}

}  // namespace wheelleg::sim
