// The real `wheelleg mpc` binary: JSON keys of step/sim/roa and the usage errors.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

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
