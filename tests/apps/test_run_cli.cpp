// `wheelleg run` refusals that need no CAN bus (the running path and the motor refusals run in
// the can-vm.sh VM: run_command_vm.sh): usage errors (exit 2), an invalid robot file (exit 1,
// configuration error), missing interfaces and no IMU (exit 1, every cause named), each also as
// the --json error object.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"

namespace wheelleg::testing {
namespace {

/// The last line of stdout as JSON (the error object follows any output).
nlohmann::json LastJsonLine(const std::string& out) {
  const auto end = out.find_last_not_of('\n');
  const auto start = out.rfind('\n', end);
  return nlohmann::json::parse(out.substr(start == std::string::npos ? 0 : start + 1));
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(RunCli, UnknownFlagIsAUsageError) {
  const CliResult r = RunCli("run --robot config/dm_balance.yaml --bogus 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "unknown flag --bogus")) << r.err;
  const CliResult j = RunCli("run --robot config/dm_balance.yaml --bogus 1 --json");
  EXPECT_EQ(j.exit_code, 2);
  const auto e = LastJsonLine(j.out);
  EXPECT_EQ(e["error"]["kind"], "usage");
  EXPECT_EQ(e["error"]["exit_code"], 2);
}

TEST(RunCli, MissingRobotAndBadValuesAreUsageErrors) {
  CliResult r = RunCli("run");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "missing required flag --robot")) << r.err;
  r = RunCli("run --robot config/dm_balance.yaml --controller pid");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "--controller")) << r.err;
  r = RunCli("run --robot config/dm_balance.yaml --rt-priority 50");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "--rt-priority and --rt-required need --rt")) << r.err;
  r = RunCli("run --robot config/dm_balance.yaml --duration -1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "--duration")) << r.err;
}

TEST(RunCli, CanOverrideMustNameAConfiguredBus) {
  CliResult r = RunCli("run --robot config/dm_balance.yaml --can middle=can7");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err,
                       "--can middle=can7: the robot file has no bus 'middle' (buses: "
                       "left, right)"))
      << r.err;
  r = RunCli("run --robot config/dm_balance.yaml --can left");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "--can left: expected BUS=IFACE")) << r.err;
  r = RunCli("run --robot config/dm_balance.yaml --can");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(Contains(r.err, "flag --can needs a value")) << r.err;
}

TEST(RunCli, InvalidRobotFileIsAConfigurationError) {
  const CliResult r = RunCli("run --robot tests/robot/data/dm_broken_can.yaml --json");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, "configuration error")) << r.err;
  EXPECT_TRUE(Contains(r.err, "dm_broken_can.yaml")) << r.err;
  EXPECT_EQ(LastJsonLine(r.out)["error"]["kind"], "config");
  const CliResult missing = RunCli("run --robot config/no_such_robot.yaml");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(Contains(missing.err, "no_such_robot.yaml")) << missing.err;
}

TEST(RunCli, MissingInterfacesAndNoImuAreEachNamed) {
  // On this host there is no such interface (and possibly no SocketCAN at all): the preflight
  // reports both buses and the missing IMU, and starts nothing.
  const CliResult r = RunCli(
      "run --robot config/dm_balance.yaml --can left=wlnone0 --can right=wlnone1 "
      "--answer-timeout-ms 50");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, "refusing to start (3 problems)")) << r.err;
  EXPECT_TRUE(Contains(r.err, "bus 'left': interface wlnone0 missing")) << r.err;
  EXPECT_TRUE(Contains(r.err, "bus 'right': interface wlnone1 missing")) << r.err;
  EXPECT_TRUE(Contains(r.err, "no IMU: the robot file has no IMU section; give --imu DEVICE"))
      << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;  // no summary: nothing ran
  const CliResult j = RunCli(
      "run --robot config/dm_balance.yaml --can left=wlnone0 --can right=wlnone1 "
      "--answer-timeout-ms 50 --json");
  EXPECT_EQ(j.exit_code, 1);
  const auto e = LastJsonLine(j.out);
  EXPECT_EQ(e["error"]["kind"], "runtime");
  EXPECT_EQ(e["error"]["exit_code"], 1);
  EXPECT_TRUE(Contains(e["error"]["message"].get<std::string>(), "interface wlnone0 missing"))
      << j.out;
}

TEST(RunCli, AnImuDeviceThatCannotBeOpenedIsNamed) {
  const CliResult r = RunCli(
      "run --robot config/dm_balance.yaml --can left=wlnone0 --can right=wlnone1 "
      "--imu /dev/no_such_tty --answer-timeout-ms 50");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(Contains(r.err, "no IMU: ")) << r.err;
  EXPECT_TRUE(Contains(r.err, "/dev/no_such_tty")) << r.err;
}

TEST(RunCli, HelpNamesTheFlagsAndTheImuSource) {
  const CliResult r = RunCli("run --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag :
       {"--robot", "--can", "--imu", "--controller", "--log", "--duration", "--gamepad", "--rt"}) {
    EXPECT_TRUE(Contains(r.out, flag)) << flag;
  }
  EXPECT_TRUE(Contains(r.out, "WIT-motion")) << r.out;
}

}  // namespace
}  // namespace wheelleg::testing
