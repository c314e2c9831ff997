// The real `wheelleg mpc` binary: JSON keys of step/sim/roa and the usage errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_runner.hpp"

namespace wheelleg::testing {
namespace {

TEST(MpcCli, StepPrintsTheDocumentedKeys) {
  const CliResult r = RunCli(
      "mpc step --robot config/dm_balance.yaml --state 0.1,0,0,0,0.05,0 --horizon 10 "
      "--deadline-ms 0 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"u0", "status", "iterations", "solve_time_s", "objective", "max_defect",
                          "K_mpc", "x_pred", "u_pred"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["status"], "optimal");
  EXPECT_EQ(j["x_pred"].size(), 11u);  // N + 1 nodes
  EXPECT_EQ(j["K_mpc"].size(), 2u);
  EXPECT_LE(j["max_defect"].get<double>(), 1e-6);
}

// On a fallback (here a state beyond the 0.8 rad planning bound) the JSON carries no MPC
// prediction, and both gains come with their sign convention.
TEST(MpcCli, StepFallbackHasNoPredictionAndNamesTheGainConventions) {
  const CliResult r =
      RunCli("mpc step --robot config/dm_balance.yaml --state 0.9,0,0,0,0,0 --json");
  ASSERT_EQ(r.exit_code, 1) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "state_outside_bounds");
  EXPECT_TRUE(j["fallback"].get<bool>());
  for (const char* key : {"x_pred", "u_pred", "objective", "max_defect", "K_mpc"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    EXPECT_TRUE(j[key].is_null()) << key << " = " << j[key];
  }
  EXPECT_EQ(j["u0"], j["u_lqr"]);
  EXPECT_NE(j["K_mpc_law"].get<std::string>().find("u0 + K_mpc (x - x0)"), std::string::npos);
  EXPECT_NE(j["K_mpc_law"].get<std::string>().find("du0/dx0"), std::string::npos);
  EXPECT_NE(j["K_lqr_law"].get<std::string>().find("-K_lqr (x - x_ref)"), std::string::npos);
  const CliResult help = RunCli("mpc step --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("u0 + K_mpc (x - x0)"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("-K_lqr (x - x_ref)"), std::string::npos) << help.out;
}

// `mpc step` has no deadline by default, so its result does not depend on the machine's speed:
// a Hermite-Simpson N = 80 solve (median 39 ms on this machine, far beyond the loop's 8 ms
// deadline) still solves and exits 0, twice with the same u0.
TEST(MpcCli, StepWithDefaultsDoesNotDependOnTheMachineSpeed) {
  const std::string args =
      "mpc step --robot config/dm_balance.yaml --state 0.1,0,0,0,0.05,0 --horizon 80 "
      "--scheme hermite-simpson --json";
  const CliResult a = RunCli(args), b = RunCli(args);
  ASSERT_EQ(a.exit_code, 0) << a.out << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.out << b.err;
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  EXPECT_EQ(ja["status"], "optimal");
  EXPECT_TRUE(ja["deadline_s"].is_null());
  EXPECT_EQ(ja["u0"], jb["u0"]);
  // The robot file's linear solver is suitesparse (issue 12, stop 17): K_mpc from Ipopt's factor.
  EXPECT_EQ(ja["kkt"], "barrier");
}

// The README's `mpc roa` with default limits reports region edges, not the search limit (with
// the robot file's own torque limits both controllers reach the 1.2 rad fall threshold: with
// `--torque-scale 1` this very command reports 1.2 rad at the search limit for both). Coarse
// resolution, a short horizon and 50 Hz solves keep the run to a few seconds.
TEST(MpcCli, RoaDefaultsGiveARegionEdge) {
  const CliResult r = RunCli(
      "mpc roa --robot config/dm_balance.yaml --resolution 0.4 --horizon 10 --mpc-period 0.02 "
      "--json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["mpc_at_search_limit"].get<bool>()) << j;
  EXPECT_FALSE(j["lqr_at_search_limit"].get<bool>()) << j;
  EXPECT_LT(j["lqr_max_theta0"].get<double>(), j["search_max_theta0"].get<double>());
  EXPECT_GT(j["lqr_max_theta0"].get<double>(), 0.0);
  EXPECT_EQ(j["torque_scale"].get<double>(), 0.25);
}

TEST(MpcCli, SimPrintsTheDocumentedKeysAndWritesTheLog) {
  const std::string log = "/tmp/wheelleg_mpc_cli_log_" + std::to_string(::getpid()) + ".csv";
  const CliResult r = RunCli(
      "mpc sim --robot config/rm_infantry.yaml --controller lqr "
      "--theta0 0.1 --duration 1 --json --log " +
      log);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"recovered", "max_abs_theta", "max_abs_pitch", "settle_time_s",
                          "fallbacks", "solve_time_s"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_TRUE(j["recovered"].get<bool>());
  EXPECT_TRUE(j["solve_time_s"].contains("p99"));
  std::ifstream in(log);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.substr(0, 14), "t_s,theta_rad,");
  std::remove(log.c_str());
}

// The linear solver: the robot file's control.mpc.linear_solver, overridden by --linear-solver;
// the JSON names the one used and carries the time breakdown. A bad value in either place is an
// error naming it (exit 2 for the flag, 1 for the file, as for every flag / file error).
TEST(MpcCli, LinearSolverFromTheRobotFileAndTheFlag) {
  const std::string step = "mpc step --state 0.1,0,0,0,0.05,0 --horizon 10 --json --robot ";
  const std::string dir = "/tmp/wheelleg_mpc_cli_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  auto robot_with = [&](const std::string& value) {
    std::ifstream in("config/dm_balance.yaml");
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    const std::string from = "mpc: {max_age_s: 0.05, blend_s: 0.02, linear_solver: suitesparse}";
    const std::size_t at = yaml.find(from);
    EXPECT_NE(at, std::string::npos);
    yaml.replace(at, from.size(),
                 "mpc: {max_age_s: 0.05, blend_s: 0.02, linear_solver: " + value + "}");
    std::string path = dir + "/robot_" + value + ".yaml";
    std::ofstream(path) << yaml;
    return path;
  };
  const CliResult dflt = RunCli(step + "config/dm_balance.yaml");
  ASSERT_EQ(dflt.exit_code, 0) << dflt.err;
  const auto jd = nlohmann::json::parse(dflt.out);
  EXPECT_EQ(jd["linear_solver"], "suitesparse");  // the robot file's (issue 12, stop 17)
  EXPECT_EQ(jd["kkt"], "barrier");
  for (const char* key : {"solve_time_s", "ipopt_time_s", "callback_time_s", "linear_solver_time_s",
                          "kkt_time_s", "linear_solver_fallback"}) {
    EXPECT_TRUE(jd.contains(key)) << key;
  }
  EXPECT_GT(jd["linear_solver_time_s"].get<double>(), 0.0);
  const std::string mumps = robot_with("mumps");
  const CliResult file = RunCli(step + mumps);
  ASSERT_EQ(file.exit_code, 0) << file.err;
  const auto jf = nlohmann::json::parse(file.out);
  EXPECT_EQ(jf["linear_solver"], "mumps");
  EXPECT_EQ(jf["kkt"], "verified");
  const CliResult flag = RunCli(step + mumps + " --linear-solver suitesparse");
  ASSERT_EQ(flag.exit_code, 0) << flag.err;
  EXPECT_EQ(nlohmann::json::parse(flag.out)["linear_solver"], "suitesparse");
  const CliResult bad_flag = RunCli(step + "config/dm_balance.yaml --linear-solver ma27");
  EXPECT_EQ(bad_flag.exit_code, 2);
  EXPECT_NE(bad_flag.err.find("--linear-solver"), std::string::npos) << bad_flag.err;
  EXPECT_NE(bad_flag.err.find("suitesparse"), std::string::npos) << bad_flag.err;
  EXPECT_EQ(bad_flag.out.find("\"u0\""), std::string::npos);  // no result (--json: the error)
  const CliResult bad_file = RunCli(step + robot_with("ma27"));
  EXPECT_EQ(bad_file.exit_code, 1);
  EXPECT_NE(bad_file.err.find("linear_solver"), std::string::npos) << bad_file.err;
  EXPECT_NE(bad_file.err.find("ma27"), std::string::npos) << bad_file.err;
  EXPECT_EQ(bad_file.out.find("\"u0\""), std::string::npos);
  const CliResult sim_flag = RunCli(
      "mpc sim --robot config/dm_balance.yaml --theta0 0.1 --duration 0.1 --linear-solver x");
  EXPECT_EQ(sim_flag.exit_code, 2);
  EXPECT_NE(sim_flag.err.find("--linear-solver"), std::string::npos) << sim_flag.err;
  std::filesystem::remove_all(dir);
}

TEST(MpcCli, BadInputsNameTheFlag) {
  struct Case {
    std::string args;
    std::string message;
  };
  for (const Case& c : std::vector<Case>{
           {"mpc step --robot config/dm_balance.yaml --state 0.1,0,0", "--state"},
           {"mpc step --robot config/dm_balance.yaml --state 0,0,0,0,0,0 --scheme rk4", "--scheme"},
           {"mpc step --robot config/dm_balance.yaml --state 0,0,0,0,0,0 --leg-length 0.5",
            "--leg-length"},
           {"mpc step --state 0,0,0,0,0,0", "--robot"},
           {"mpc sim --robot config/dm_balance.yaml --theta0 abc", "--theta0"},
           {"mpc roa --robot config/dm_balance.yaml --torque-scale -1", "--torque-scale"},
           {"mpc fly", "fly"},
       }) {
    const CliResult r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
  }
  const CliResult missing = RunCli("mpc step --robot /nonexistent.yaml --state 0,0,0,0,0,0");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent.yaml"), std::string::npos);
}

}  // namespace
}  // namespace wheelleg::testing
