// `wheelleg bench` (apps/cmd_bench.cpp): the --quick run's JSON has every key with consistent
// values (not timing thresholds: timings depend on the shared machine), the table has one row per
// configuration, --plot writes real PNG files, and bad flags give clear errors before anything
// is measured.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include "cli_runner.hpp"

namespace wheelleg {
namespace {

using testing::CliResult;
using testing::RunCli;
namespace fs = std::filesystem;

const std::string kRobot = std::string(WHEELLEG_SOURCE_DIR) + "/config/dm_balance.yaml";

fs::path PlotDir() {
  return fs::temp_directory_path() / ("wheelleg_bench_plot_" + std::to_string(::getpid()));
}

// median <= p99 <= max, all positive, and a sample count.
void ExpectTimeStats(const nlohmann::json& s, const std::string& what) {
  ASSERT_TRUE(s.is_object()) << what;
  const double median = s.at("median_s").get<double>();
  const double p99 = s.at("p99_s").get<double>();
  const double max = s.at("max_s").get<double>();
  EXPECT_GT(median, 0.0) << what;
  EXPECT_LE(median, p99) << what;
  EXPECT_LE(p99, max) << what;
  EXPECT_GE(s.at("samples").get<int>(), 1) << what;
}

void CheckTopLevelKeys(const nlohmann::json& j) {
  for (const char* key :
       {"robot", "quick", "load", "mpc", "speedup_warm_N20", "planner", "loop_step_median_s",
        "loop_step", "lqr_step", "kinematics", "codecs", "plots", "total_time_s"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["robot"], "dm_balance");
  EXPECT_EQ(j["quick"], true);
  // The machine load as /proc/loadavg has it: three non-negative averages before and after.
  for (const char* when : {"before", "after"}) {
    const auto& l = j["load"][when];
    ASSERT_EQ(l.size(), 3U) << when;
    for (const auto& v : l) EXPECT_GE(v.get<double>(), 0.0) << when;
  }
  EXPECT_GE(j["load"]["cpus"].get<int>(), 1);
}

// One entry per configuration: N in {10, 20, 40, 80} x 2 schemes x cold/warm x 2 linear solvers.
void CheckMpc(const nlohmann::json& j) {
  const auto& mpc = j["mpc"];
  ASSERT_TRUE(mpc.is_array());
  EXPECT_EQ(mpc.size(), 32U);
  std::set<std::tuple<int, std::string, std::string, std::string>> seen;
  for (const auto& e : mpc) {
    const std::string what = e.dump();
    const auto key =
        std::make_tuple(e.at("N").get<int>(), e.at("scheme").get<std::string>(),
                        e.at("start").get<std::string>(), e.at("linear_solver").get<std::string>());
    EXPECT_TRUE(seen.insert(key).second) << "duplicate " << what;
    ExpectTimeStats(e, what);
    EXPECT_GE(e.at("iterations").get<double>(), 1.0) << what;
    EXPECT_GE(e.at("max_iterations").get<int>(), e.at("iterations").get<double>()) << what;
    // Each share is a part of the whole solve (none negative, none above 1); together they are
    // the whole (the "other" share is the rest of Solve() outside Ipopt and the KKT step).
    const auto& shares = e.at("shares");
    double sum = 0.0;
    for (const char* part : {"linear_solver", "ipopt", "kkt", "callbacks", "other"}) {
      ASSERT_TRUE(shares.contains(part) && shares[part].is_number()) << part << " in " << what;
      const double v = shares[part].get<double>();
      EXPECT_GE(v, -1e-9) << part << " in " << what;
      EXPECT_LE(v, 1.0 + 1e-9) << part << " in " << what;
      sum += v;
    }
    EXPECT_NEAR(sum, 1.0, 1e-6) << what;
  }
  for (const int n : {10, 20, 40, 80}) {
    for (const char* scheme : {"trapezoidal", "hermite-simpson"}) {
      for (const char* start : {"cold", "warm"}) {
        for (const char* solver : {"mumps", "suitesparse"}) {
          EXPECT_TRUE(seen.count({n, scheme, start, solver}))
              << n << " " << scheme << " " << start << " " << solver;
        }
      }
    }
  }
}

// speedup_warm_N20 = MUMPS median / fastest median at warm N = 20 trapezoidal, recomputed here
// from the entries themselves.
void CheckSpeedup(const nlohmann::json& j) {
  double mumps = 0.0, fastest = INFINITY;
  for (const auto& e : j["mpc"]) {
    if (e["N"] != 20 || e["start"] != "warm" || e["scheme"] != "trapezoidal") continue;
    const double m = e["median_s"].get<double>();
    if (e["linear_solver"] == "mumps") mumps = m;
    if (e["available"].get<bool>()) fastest = std::min(fastest, m);
  }
  ASSERT_GT(mumps, 0.0);
  ASSERT_TRUE(std::isfinite(fastest));
  const double speedup = j["speedup_warm_N20"].get<double>();
  EXPECT_NEAR(speedup, mumps / fastest, 1e-12);
  EXPECT_GE(speedup, 1.0);  // the fastest path is at least as fast as MUMPS, by definition
}

void CheckPlanner(const nlohmann::json& j) {
  const auto& planner = j["planner"];
  ASSERT_TRUE(planner.is_array());
  std::set<std::string> solvers;
  for (const auto& p : planner) {
    const std::string what = p.dump();
    EXPECT_EQ(p.at("task"), "vertical_jump_dm_balance.yaml") << what;
    solvers.insert(p.at("linear_solver").get<std::string>());
    ASSERT_TRUE(p.at("available").get<bool>()) << what;  // both solvers are measured
    for (const char* start : {"cold", "warm"}) {
      ExpectTimeStats(p.at(start), what);
      EXPECT_GE(p.at(start).at("iterations").get<double>(), 1.0) << what;
    }
    EXPECT_GT(p.at("variables").get<int>(), 0) << what;
    EXPECT_EQ(p.at("solves").get<int>(),
              p["cold"]["samples"].get<int>() + p["warm"]["samples"].get<int>())
        << what;
  }
  EXPECT_EQ(solvers, (std::set<std::string>{"mumps", "suitesparse"}));
}

void CheckLoopAndMicro(const nlohmann::json& j) {
#ifdef WHEELLEG_HAVE_SIM
  ExpectTimeStats(j["loop_step"], "loop_step");
  EXPECT_EQ(j["loop_step_median_s"].get<double>(), j["loop_step"]["median_s"].get<double>());
  EXPECT_EQ(j["loop_step"]["mode_at_start"], "balance");  // the running loop was timed
#else
  EXPECT_TRUE(j["loop_step_median_s"].is_null());
#endif
  ExpectTimeStats(j["lqr_step"], "lqr_step");
  for (const char* k : {"forward", "inverse", "vmc"}) ExpectTimeStats(j["kinematics"][k], k);
  for (const char* c :
       {"dm_encode", "dm_decode", "dji_encode", "dji_decode", "lk_encode", "lk_decode"}) {
    ExpectTimeStats(j["codecs"][c], c);
  }
}

// --plot: one PNG per MPC (N, scheme, start) and per other distribution; each a real PNG.
void CheckPlots(const nlohmann::json& j) {
  const auto& plots = j["plots"];
  ASSERT_TRUE(plots.is_array());
  int mpc_plots = 0;
  for (const auto& p : plots) {
    const fs::path file = p.get<std::string>();
    EXPECT_EQ(file.parent_path(), PlotDir()) << file;
    std::ifstream f(file, std::ios::binary);
    ASSERT_TRUE(f) << file << " missing";
    std::array<char, 8> head{};
    f.read(head.data(), head.size());
    EXPECT_EQ(std::string(head.data(), head.size()), std::string("\x89PNG\r\n\x1a\n", 8)) << file;
    EXPECT_GT(fs::file_size(file), 1000U) << file;
    if (file.filename().string().rfind("mpc_", 0) == 0) ++mpc_plots;
  }
  EXPECT_EQ(mpc_plots, 16);
  EXPECT_TRUE(fs::exists(PlotDir() / "mpc_N20_trapezoidal_warm.png"));
  EXPECT_TRUE(fs::exists(PlotDir() / "loop_step.png") || j["loop_step_median_s"].is_null());
}

// One quick run with --json --plot (tens of seconds), checked part by part.
TEST(BenchCli, QuickJsonRunIsCompleteAndConsistent) {
  fs::remove_all(PlotDir());
  const CliResult r =
      RunCli("bench --quick --json --robot " + kRobot + " --plot " + PlotDir().string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << "stdout is not one JSON object:\n" << r.out;
  {
    SCOPED_TRACE("top level");
    CheckTopLevelKeys(j);
  }
  {
    SCOPED_TRACE("mpc");
    CheckMpc(j);
  }
  {
    SCOPED_TRACE("speedup_warm_N20");
    CheckSpeedup(j);
  }
  {
    SCOPED_TRACE("planner");
    CheckPlanner(j);
  }
  {
    SCOPED_TRACE("loop step, lqr, kinematics, codecs");
    CheckLoopAndMicro(j);
  }
  {
    SCOPED_TRACE("plots");
    CheckPlots(j);
  }
  // Progress on stderr, nothing but the JSON on stdout.
  EXPECT_NE(r.err.find("bench: [1/16] mpc N=10"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bench: [16/16] mpc N=80"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("load "), std::string::npos) << r.err;
  fs::remove_all(PlotDir());
}

// --levers-only: the warm N = 20 lever runs alone (stop 17: warm_start among them), each with the
// iterations, page faults and context switches per solve of both variants and how far apart their
// first inputs are; no MPC table, planner or loop step.
TEST(BenchCli, LeversOnlyRunsTheLeversWithTheirDetail) {
  const CliResult r = RunCli("bench --quick --levers-only --json --robot " + kRobot);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << r.out;
  EXPECT_TRUE(j["levers_only"].get<bool>());
  EXPECT_TRUE(j["mpc"].empty());
  EXPECT_TRUE(j["planner"].empty());
  EXPECT_EQ(r.err.find("bench: [1/16]"), std::string::npos) << r.err;
  std::set<std::string> names;
  for (const auto& l : j["levers"]["levers"]) {
    names.insert(l["lever"].get<std::string>());
    for (const char* side : {"with", "without"}) {
      EXPECT_GE(l[side]["iterations"].get<double>(), 0.0);
      EXPECT_GE(l[side]["minor_faults_per_solve"].get<double>(), 0.0);
      EXPECT_GE(l[side]["involuntary_switches_per_solve"].get<double>(), 0.0);
    }
    ASSERT_TRUE(l["max_du0_nm"].is_number()) << l.dump();
    // The timers and ReOptimizeTNLP do not change Ipopt's iterates: the same u0 bit for bit.
    if (l["lever"] == "ipopt_timers" || l["lever"] == "reoptimize") {
      EXPECT_EQ(l["max_du0_nm"].get<double>(), 0.0) << l["lever"];
    }
  }
  for (const char* name :
       {"ipopt_timers", "reoptimize", "fast_step_computation", "max_soc_0", "warm_start",
        "warm_mu_init_at_tol_1e-6", "suitesparse_vs_mumps_without_kmpc"}) {
    EXPECT_EQ(names.count(name), 1u) << name;
  }
  const auto warm =
      std::find_if(j["levers"]["levers"].begin(), j["levers"]["levers"].end(),
                   [](const nlohmann::json& l) { return l["lever"] == "warm_start"; });
  ASSERT_NE(warm, j["levers"]["levers"].end());
  EXPECT_LT((*warm)["with"]["iterations"].get<double>(),
            (*warm)["without"]["iterations"].get<double>());
}

// The table: one row per MPC configuration, the load in the first line.
TEST(BenchCli, TableHasARowPerConfigurationAndTheLoad) {
  const CliResult r = RunCli("bench --quick --robot " + kRobot);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  std::getline(lines, line);
  EXPECT_NE(line.find("load "), std::string::npos) << line;
  EXPECT_NE(line.find("QUICK"), std::string::npos) << line;
  int rows = 0;
  while (std::getline(lines, line)) {
    for (const char* solver : {" mumps ", " suitesparse "}) {
      if ((line.find(" trapezoidal ") != std::string::npos ||
           line.find(" hermite-simpson ") != std::string::npos) &&
          line.find(solver) != std::string::npos) {
        ++rows;
      }
    }
  }
  EXPECT_EQ(rows, 32) << r.out;
  EXPECT_NE(r.out.find("speedup warm N=20"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("vertical_jump_dm_balance.yaml"), std::string::npos) << r.out;
}

// Bad flags: a clear message naming the flag, exit 2 (usage) or 1 (configuration), and nothing
// measured (no progress line).
struct BadCase {
  std::string args;
  int exit_code;
  std::string message_part;
};

TEST(BenchCli, BadFlagsGiveClearErrorsBeforeMeasuring) {
  const std::string unwritable = "/proc/wheelleg_bench_plot";  // procfs: no directory here
  const BadCase cases[] = {
      {"bench --frobnicate", 2, "unknown flag --frobnicate"},
      {"bench --quick=3", 2, "flag --quick takes no value"},
      {"bench --json=yes", 2, "flag --json takes no value"},
      {"bench --plot", 2, "flag --plot needs a value DIR"},
      {"bench --robot", 2, "flag --robot needs a value FILE"},
      {"bench --quick --quick", 2, "flag --quick given twice"},
      {"bench extra", 2, "unexpected argument 'extra'"},
      {"bench --quick --plot " + unwritable, 2, "--plot " + unwritable + ": cannot create"},
      {"bench --quick --robot /nonexistent/robot.yaml", 1, "/nonexistent/robot.yaml"},
  };
  for (const BadCase& c : cases) {
    const CliResult r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find("wheelleg bench: "), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message_part), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(r.err.find("bench: [1/16]"), std::string::npos) << c.args << " measured anyway";
    EXPECT_TRUE(r.out.empty()) << c.args << "\n" << r.out;
  }
  // With --json the error is the JSON error object on stdout.
  const CliResult j = RunCli("bench --json --frobnicate");
  EXPECT_EQ(j.exit_code, 2);
  const nlohmann::json e = nlohmann::json::parse(j.out, nullptr, false);
  ASSERT_TRUE(e.is_object()) << j.out;
  EXPECT_EQ(e["error"]["kind"], "usage");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("--frobnicate"), std::string::npos);
}

TEST(BenchCli, HelpListsTheFlags) {
  const CliResult r = RunCli("bench --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag : {"--robot FILE", "--json", "--plot DIR", "--quick"}) {
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag << "\n" << r.out;
  }
}

}  // namespace
}  // namespace wheelleg
