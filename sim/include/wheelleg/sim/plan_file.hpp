#pragma once
/// @file plan_file.hpp
/// A jump plan read back from the plan.json that `wheelleg plan --out` writes (apps/cmd_plan.cpp,
/// its one writer): so that a team plans offline once and executes the same plan (a scenario's
/// `planner: {plan: FILE}`, docs/sim.md "Plan files").
///
/// What is read: the nodes (time_s, phase, states P x 10, inputs P x 3, contact_forces P x 2), the
/// phase durations, accepted, the summary's apex_height_m and clearance_m; the robot it was
/// planned for ("robot": name, wheel_radius_m, total_mass_kg) and the task's geometry and start /
/// end values ("task_spec"). Numbers are JSON doubles (nlohmann writes them round-trip exact), so
/// the plan read back is the plan that was written.
///
/// Checks (each a common::ConfigError naming the file and the key): the file exists and is JSON,
/// every key above is present with the right type and size, the numbers are finite, the plan was
/// accepted, and it was planned for this robot: same name, wheel radius and total mass (the
/// masses summed as body + leg + wheel of dynamics:) within 1e-9 relative. A plan of another
/// robot would be executed with gains and feed-forward of a different machine.
/// Configuration time only.

#include <string>

#include "wheelleg/planner/jump_planner.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::sim {

struct PlanFile {
  planner::JumpPlan plan;
  /// The task it was planned for: name, grounds, obstacle (kind, x, height, depth), start / end
  /// leg length and speed from "task_spec"; the other fields keep their defaults.
  planner::JumpTask task;
  std::string robot_name;  ///< "robot.name" of the file
};

/// Reads and checks `path` against `robot` (see the file comment). Throws common::ConfigError.
PlanFile ReadPlanFile(const std::string& path, const robot::RobotConfig& robot);

}  // namespace wheelleg::sim
