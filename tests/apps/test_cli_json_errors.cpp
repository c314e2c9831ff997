// With --json, every failing `wheelleg` invocation ends its stdout with one JSON object
// {"error": {"kind": "usage|config|runtime", "message": ..., "exit_code": N}} (apps/main.cpp,
// apps/command_line.hpp RunSubcommand), for every subcommand and every kind of failure.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"

namespace wheelleg {
namespace {

using testing::RunCli;

struct Case {
  std::string args;
  std::string kind;
  int exit_code;
  std::string message_part;  // a part of the message the human-readable stderr also shows
};

// stdout as one JSON document if it is one (a result object with "error" added), else its last
// non-empty line; fails the test if that is not JSON.
nlohmann::json ErrorCarrier(const std::string& out, const std::string& args) {
  const nlohmann::json whole = nlohmann::json::parse(out, nullptr, false);
  if (!whole.is_discarded()) return whole;
  std::string text = out;
  while (!text.empty() && text.back() == '\n') text.pop_back();
  const std::size_t nl = text.rfind('\n');
  const std::string last = nl == std::string::npos ? text : text.substr(nl + 1);
  const nlohmann::json j = nlohmann::json::parse(last, nullptr, false);
  if (j.is_discarded()) ADD_FAILURE() << args << ": last stdout line is not JSON: '" << last << "'";
  return j;
}

void ExpectJsonError(const Case& c) {
  const auto r = RunCli(c.args);
  EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.err;
  const nlohmann::json j = ErrorCarrier(r.out, c.args);
  ASSERT_TRUE(j.is_object() && j.contains("error")) << c.args << "\nstdout: " << r.out;
  const nlohmann::json& e = j["error"];
  ASSERT_TRUE(e.is_object()) << c.args;
  EXPECT_EQ(e.value("kind", ""), c.kind) << c.args;
  EXPECT_EQ(e.value("exit_code", -1), c.exit_code) << c.args;
  const std::string message = e.value("message", "");
  EXPECT_NE(message.find(c.message_part), std::string::npos) << c.args << "\n message: " << message;
  // The human-readable message stays on stderr.
  EXPECT_NE(r.err.find(c.message_part), std::string::npos) << c.args << "\n stderr: " << r.err;
}

TEST(CliJsonErrors, TopLevel) {
  ExpectJsonError({"--json", "usage", 2, "missing subcommand"});
  ExpectJsonError({"frobnicate --json", "usage", 2, "unknown subcommand 'frobnicate'"});
}

TEST(CliJsonErrors, Lqr) {
  ExpectJsonError({"lqr --model cart-pole --bogus 1 --json", "usage", 2, "unknown flag --bogus"});
  ExpectJsonError({"lqr --robot config/dm_balance.yaml --leg-length abc --json", "usage", 2,
                   "--leg-length = 'abc': not a number"});
  ExpectJsonError({"lqr --robot /nonexistent.yaml --leg-length 0.1 --json", "config", 1,
                   "/nonexistent.yaml: cannot open the configuration file"});
}

TEST(CliJsonErrors, Gains) {
  ExpectJsonError({"gains --robot config/dm_balance.yaml --degree 9 --json", "usage", 2,
                   "--degree = 9: out of range"});
  ExpectJsonError({"gains --robot /nonexistent.yaml --json", "config", 1,
                   "/nonexistent.yaml: cannot open the configuration file"});
  // The subcommand returns 1 itself (no exception): its stderr message becomes the message.
  ExpectJsonError({"gains --robot config/dm_balance.yaml --step 0.1 --json", "runtime", 1,
                   "fewer than the 4 a degree-3 fit needs"});
}

TEST(CliJsonErrors, Leg) {
  ExpectJsonError({"leg fk --robot config/dm_balance.yaml --phi1 2.3 --json", "usage", 2,
                   "missing required flag --phi4"});
  ExpectJsonError({"leg --json", "usage", 2, "fk"});
  ExpectJsonError({"leg fk --robot /nonexistent.yaml --phi1 2.3 --phi4 0.84 --json", "config", 1,
                   "/nonexistent.yaml"});
  // A result object that reports failure: the error is added to that same object.
  const std::string args = "leg ik --robot config/dm_balance.yaml --length 0.3 --angle 1.57 --json";
  ExpectJsonError({args, "runtime", 1, "unreachable"});
  const auto r = RunCli(args);
  const nlohmann::json j = nlohmann::json::parse(r.out);  // one object, nothing else
  EXPECT_EQ(j.value("status", ""), "unreachable");
  EXPECT_DOUBLE_EQ(j.value("L0", 0.0), 0.3);
}

TEST(CliJsonErrors, Can) {
  ExpectJsonError({"can read-limits --bus can0 --motor dm:1 --json", "usage", 2, "MST_ID"});
  ExpectJsonError({"can budget --json", "usage", 2, "missing required flag --robot"});
  ExpectJsonError(
      {"can budget --robot /nonexistent.yaml --json", "config", 1, "/nonexistent.yaml"});
  ExpectJsonError({"can decode /nonexistent.log --robot config/dm_balance.yaml --json", "runtime",
                   1, "cannot open '/nonexistent.log'"});
  // A malformed line in a log: one JSON object per frame, then the error object.
  const std::filesystem::path log = std::filesystem::temp_directory_path() /
                                    ("wheelleg_json_err_" + std::to_string(::getpid()) + ".log");
  {
    std::ofstream f(log);
    f << "(1700000000.000000) can0 011#0180007FF7FF1A1B\n"
      << "(1700000000.000100) can0 011#0180007FF7FF1A1B\n"
      << "this is not a candump line\n";
  }
  const std::string args = "can decode " + log.string() + " --robot config/dm_balance.yaml --json";
  ExpectJsonError({args, "runtime", 1, "malformed"});
  const auto r = RunCli(args);
  const nlohmann::json first = nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
  EXPECT_EQ(first.value("motor", ""), "left_hip_front");
  EXPECT_FALSE(first.contains("error"));
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3) << r.out;  // 2 frames + error
  std::filesystem::remove(log);
}

TEST(CliJsonErrors, Mpc) {
  ExpectJsonError({"mpc --json", "usage", 2, "unknown mode"});
  ExpectJsonError({"mpc step --robot config/dm_balance.yaml --json", "usage", 2, "--"});
  ExpectJsonError(
      {"mpc step --robot /nonexistent.yaml --leg-length 0.12 --state 0.1,0,0,0,0,0 "
       "--json",
       "config", 1, "/nonexistent.yaml"});
}

TEST(CliJsonErrors, SuccessOutputIsUnchanged) {
  const auto r = RunCli("lqr --model cart-pole --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.contains("error"));
  EXPECT_TRUE(j.contains("K"));
}

TEST(CliJsonErrors, WithoutJsonStdoutStaysEmptyOnErrors) {
  for (const char* args :
       {"lqr --model cart-pole --bogus 1", "gains --robot /nonexistent.yaml", "frobnicate", ""}) {
    const auto r = RunCli(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(r.out.find("\"error\""), std::string::npos) << args << "\n" << r.out;
  }
}

}  // namespace
}  // namespace wheelleg
