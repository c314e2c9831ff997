// `wheelleg plan` as the user runs it (from the source root): the --json summary has exactly the
// keys of issue 11 (plus binding), plan.json holds time, phase, states, inputs, joint angles and
// torques per node, --csv and --plot write their files, and bad flags and files are named.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_runner.hpp"

namespace {

using wheelleg::testing::RunCli;
namespace fs = std::filesystem;

const std::string kRobot = "--robot config/dm_balance.yaml";
// No wall-clock limit: the exit code must not depend on the machine's load.
const std::string kTask = "--task config/tasks/vertical_jump_dm_balance.yaml --time-limit-s 3600";

// The issue's keys in its order, then the clearance detail per part (docs/planner.md), then the
// binding report; no other key.
TEST(PlanCli, JsonSummaryHasExactlyTheIssueKeysAndTheClearanceDetail) {
  const auto r = RunCli("plan " + kRobot + " " + kTask + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::ordered_json j = nlohmann::ordered_json::parse(r.out);
  std::vector<std::string> keys;
  for (const auto& item : j.items()) keys.push_back(item.key());
  const std::vector<std::string> expected = {"status",
                                             "solve_time_s",
                                             "iterations",
                                             "variables",
                                             "constraints",
                                             "apex_height_m",
                                             "clearance_m",
                                             "clearance_wheel_m",
                                             "clearance_leg_m",
                                             "clearance_body_m",
                                             "clearance_at",
                                             "corner_clearance_m",
                                             "collision",
                                             "peak_joint_torque_nm",
                                             "peak_joint_speed_radps",
                                             "landing_impulse_ns",
                                             "max_defect",
                                             "binding"};
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(j["status"], "optimal");
  // No obstacle in a vertical jump: no clearance of any part, no collision.
  for (const char* k : {"clearance_m", "clearance_wheel_m", "clearance_leg_m", "clearance_body_m",
                        "clearance_at", "corner_clearance_m", "collision"}) {
    EXPECT_TRUE(j[k].is_null()) << k;
  }
  EXPECT_LE(j["max_defect"].get<double>(), 1e-6);
  EXPECT_TRUE(j["binding"].is_array());
}

TEST(PlanCli, PlanJsonCsvAndPlotAreWritten) {
  const fs::path dir =
      fs::temp_directory_path() / ("wheelleg_plan_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto r = RunCli("plan " + kRobot +
                        " --task config/tasks/step_up_dm_balance.yaml --time-limit-s 3600 --out " +
                        (dir / "plan.json").string() + " --csv " + (dir / "plan.csv").string() +
                        " --plot " + (dir / "plan.png").string());
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  std::ifstream f(dir / "plan.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  const std::size_t nodes = j["time_s"].size();
  EXPECT_EQ(nodes, 63u);  // 3 phases of 20 intervals: 3 x 21 nodes (the task file)
  EXPECT_EQ(j["phase"].size(), nodes);
  EXPECT_EQ(j["phase"][0], "push");
  EXPECT_EQ(j["phase"][30], "flight");
  EXPECT_EQ(j["phase"][nodes - 1], "landing");
  for (const char* key : {"states", "inputs", "joint_angles_rad", "joint_torques_nm",
                          "joint_speeds_radps", "contact_forces_n"}) {
    ASSERT_EQ(j[key].size(), nodes) << key;
  }
  EXPECT_EQ(j["states"][0].size(), 10u);
  EXPECT_EQ(j["inputs"][0].size(), 3u);
  EXPECT_EQ(j["joint_torques_nm"][0].size(), 2u);
  EXPECT_DOUBLE_EQ(j["states"][0][5].get<double>(), 0.5);  // start speed of the task file
  EXPECT_TRUE(j["summary"].contains("binding"));
  std::ifstream csv(dir / "plan.csv");
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, 64);  // header + one row per node
  EXPECT_GT(fs::file_size(dir / "plan.png"), 10000u) << r.err;
  EXPECT_TRUE(fs::exists(dir / "plan.png.d" / "wheels.csv"));  // the silhouette's polylines
  fs::remove_all(dir);
}

TEST(PlanCli, BadFlagsAndFilesAreNamed) {
  struct Case {
    std::string args, expect;
  };
  const fs::path bad_task =
      fs::temp_directory_path() / ("wheelleg_bad_task_" + std::to_string(::getpid()) + ".yaml");
  {
    std::ifstream in("config/tasks/vertical_jump_dm_balance.yaml");
    std::ofstream out(bad_task);
    out << in.rdbuf() << "apex_height_m: 0.3\n";
  }
  for (const Case& c : {
           Case{kRobot + " " + kTask + " --linear-solver ma57",
                "--linear-solver = 'ma57': must be one of mumps|suitesparse"},
           Case{kRobot, "--task"},
           Case{kRobot + " --task nonexistent_task.yaml", "nonexistent_task.yaml"},
           Case{"--robot nonexistent_robot.yaml " + kTask, "nonexistent_robot.yaml"},
           Case{kRobot + " --task " + bad_task.string(), "apex_height_m"},
           Case{kRobot + " " + kTask + " --frobnicate", "frobnicate"},
           Case{kRobot + " --task config/tasks/vertical_jump_dm_balance.yaml --time-limit-s 0",
                "time-limit-s"},
           Case{kRobot + " --task config/tasks/vertical_jump_dm_balance.yaml --time-limit-s soon",
                "time-limit-s"},
       }) {
    const auto r = RunCli("plan " + c.args);
    EXPECT_NE(r.exit_code, 0) << c.args;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << " -> " << r.err;
  }
  fs::remove(bad_task);
}

/// config/dm_balance.yaml with its control: section's `planner:` line replaced by `planner_line`
/// (inserted if it has none), written to a temporary file (its path returned).
fs::path RobotWithPlannerLine(const std::string& name, const std::string& planner_line) {
  std::ifstream in("config/dm_balance.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string line = "\n  planner: {";
  if (const std::size_t old = text.find(line); old != std::string::npos) {
    text.erase(old + 1, text.find('\n', old + 1) - old);
  }
  const std::string key = "\ncontrol:\n";
  const std::size_t at = text.find(key);
  EXPECT_NE(at, std::string::npos);
  text.insert(at + key.size(), planner_line);
  fs::path file = fs::temp_directory_path() /
                  ("wheelleg_plan_" + name + "_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << text;
  return file;
}

// control.planner.linear_solver chooses the planner's linear solver, --linear-solver overrides
// it, and a bad value is refused naming the key. (A 10 ms time limit: only the choice, printed
// before the solve, is checked here; the solvers' plans are compared in
// tests/linsolve/test_ipopt_planner.cpp.)
TEST(PlanCli, TheRobotFileChoosesTheLinearSolverAndTheFlagOverridesIt) {
  const std::string task = " --task config/tasks/vertical_jump_dm_balance.yaml --time-limit-s 0.01";
  const fs::path ss = RobotWithPlannerLine("ss", "  planner: {linear_solver: suitesparse}\n");
  const fs::path mumps = RobotWithPlannerLine("mumps", "  planner: {linear_solver: mumps}\n");
  const fs::path bad = RobotWithPlannerLine("bad", "  planner: {linear_solver: ma57}\n");
  {  // the shipped robot file chooses SuiteSparse (faster on every task, docs/bench.md)
    const auto r = RunCli("plan --robot config/dm_balance.yaml" + task);
    EXPECT_NE(
        r.err.find("plan: linear solver suitesparse (robot file control.planner.linear_solver)"),
        std::string::npos)
        << r.err;
  }
  {
    const auto r = RunCli("plan --robot " + mumps.string() + task);
    EXPECT_NE(r.err.find("plan: linear solver mumps (robot file control.planner.linear_solver)"),
              std::string::npos)
        << r.err;
  }
  {
    const auto r = RunCli("plan --robot " + ss.string() + task);
    EXPECT_NE(
        r.err.find("plan: linear solver suitesparse (robot file control.planner.linear_solver)"),
        std::string::npos)
        << r.err;
  }
  {
    const auto r = RunCli("plan --robot " + ss.string() + task + " --linear-solver mumps");
    EXPECT_NE(r.err.find("plan: linear solver mumps (--linear-solver)"), std::string::npos)
        << r.err;
  }
  {
    const auto r = RunCli("plan --robot " + bad.string() + task);
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.err.find("control.planner.linear_solver"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("ma57"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("plan: linear solver"), std::string::npos) << r.err;
  }
  fs::remove(ss);
  fs::remove(mumps);
  fs::remove(bad);
}

}  // namespace
