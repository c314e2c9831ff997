// `wheelleg can` through the real binary: budget numbers for both presets, decode output,
// and every kind of bad input (clear message, exit code, nothing else printed as a result).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "text_file.hpp"

namespace {

struct Result {
  int rc = -1;
  std::string out;
  std::string err;
};

Result RunCli(const std::string& args) {
  // ctest runs the tests of this file as parallel processes: one file per process.
  const std::string err_file =
      ::testing::TempDir() + "wheelleg_cli_err_" + std::to_string(getpid()) + ".txt";
  const std::string cmd = std::string(WHEELLEG_CLI_PATH) + " " + args + " 2>" + err_file;
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  std::stringstream s;
  s << in.rdbuf();
  r.err = s.str();
  std::remove(err_file.c_str());
  return r;
}

std::string WriteTemp(const std::string& name, const std::string& text) {
  std::string path = ::testing::TempDir() + std::to_string(getpid()) + "_" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(CanCli, BudgetOfBothPresets) {
  for (const auto& [robot, frames, worst] :
       {std::tuple{"config/dm_balance.yaml", 3000.0, 0.405},
        std::tuple{"tests/drivers/data/rm_infantry_c620.yaml", 3500.0, 0.4725}}) {
    const Result r = RunCli(std::string("can budget --json --robot ") + robot);
    ASSERT_EQ(r.rc, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_TRUE(j["ok"].get<bool>());
    ASSERT_EQ(j["buses"].size(), 2u);
    for (const auto& b : j["buses"]) {
      // Hand calculation in test_can_config.cpp (PresetBusLoadsByHand).
      EXPECT_DOUBLE_EQ(b["frames_per_s"].get<double>(), frames) << robot;
      EXPECT_NEAR(b["load_worst_case"].get<double>(), worst, 1e-12) << robot;
    }
  }
  const Result text = RunCli("can budget --robot config/dm_balance.yaml");
  EXPECT_EQ(text.rc, 0);
  EXPECT_NE(text.out.find("bus left (can0"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("40.5 % worst case"), std::string::npos) << text.out;
}

// A preset with one line of it replaced (every command loads the whole file, so a test file must
// be a whole robot file apart from the defect under test).
std::string PresetWith(const std::string& preset, const std::string& from, const std::string& to) {
  return wheelleg::testing::ReplaceFirst(wheelleg::testing::ReadTextFile(preset), from, to);
}

TEST(CanCli, BudgetReportsAnOverloadedBus) {
  // dm_balance at 1 kHz: 3 commands + 3 replies per cycle and bus = 6000 frames/s of 135 bits
  // (worst-case stuffing) = 810 kbit/s on a 1 Mbit/s bus = 81.0 % (by hand).
  const std::string y =
      PresetWith("config/dm_balance.yaml", "loop_rate_hz: 500", "loop_rate_hz: 1000");
  const std::string path = WriteTemp("overloaded.yaml", y);
  const Result r = RunCli("can budget --robot " + path);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.out.find("81.0 % worst case  OVERLOADED"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("above 80.0 %"), std::string::npos) << r.err;
  // Loading it for decoding (or anything else) fails with the configuration error.
  const Result d = RunCli("can decode tests/drivers/data/rm_infantry_bringup.log --robot " + path);
  EXPECT_EQ(d.rc, 1);
  EXPECT_NE(d.err.find("configuration error"), std::string::npos) << d.err;
  EXPECT_NE(d.err.find("81 %"), std::string::npos) << d.err;
  EXPECT_TRUE(d.out.empty());
}

TEST(CanCli, DecodeJsonLines) {
  const Result r = RunCli(
      "can decode tests/drivers/data/rm_infantry_bringup.log --robot "
      "tests/drivers/data/rm_infantry_c620.yaml "
      "--json");
  EXPECT_EQ(r.rc, 0) << r.err;
  std::istringstream lines(r.out);
  std::vector<nlohmann::json> rows;
  std::string line;
  while (std::getline(lines, line)) rows.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(rows.size(), 9u);
  for (const auto& j : rows) {
    for (const char* key : {"t", "bus", "id", "motor", "kind"}) EXPECT_TRUE(j.contains(key)) << j;
  }
  EXPECT_EQ(rows[0]["kind"], "dm_enable");
  EXPECT_EQ(rows[0]["motor"], "left_hip_front");
  EXPECT_EQ(rows[1]["kind"], "dm_feedback");
  EXPECT_EQ(rows[1]["status"], "enabled");
  EXPECT_EQ(rows[2]["kind"], "dji_command");
  EXPECT_DOUBLE_EQ(rows[2]["left_wheel.current_a"].get<double>(),
                   10.0);  // 0x2000 = 8192 raw = 10 A
  EXPECT_EQ(rows[3]["kind"], "dji_feedback");
  EXPECT_EQ(rows[3]["id"], "0x201");
  // 8191 -> 0: the unwrapped output angle grows by one rotor count (2 pi / 8192 / 19.2032 rad).
  const double step = rows[4]["position_rad"].get<double>() - rows[3]["position_rad"].get<double>();
  EXPECT_NEAR(step, 2 * 3.141592653589793 / 8192 / (3591.0 / 187.0), 1e-12);
  EXPECT_EQ(rows[5]["kind"], "dm_register_read");
  EXPECT_EQ(rows[6]["kind"], "dm_register_reply");
  EXPECT_DOUBLE_EQ(rows[6]["value"].get<double>(), 54.0);  // TMAX of a DM8009
  EXPECT_EQ(rows[7]["kind"], "unknown_id");
  EXPECT_TRUE(rows[7]["motor"].is_null());
  EXPECT_EQ(rows[8]["kind"], "invalid");
  EXPECT_EQ(rows[8]["bus"], "right");
  EXPECT_NE(r.err.find("9 frames, 2 unknown or invalid, 0 malformed"), std::string::npos) << r.err;
}

TEST(CanCli, DecodeReportsMalformedLinesWithLineNumbers) {
  const std::string path =
      WriteTemp("bad.log", "(1.0) can0 201#1FFF01F4FC182800\n(2.0) can0 201#1FF\n");
  const Result r =
      RunCli("can decode " + path + " --robot tests/drivers/data/rm_infantry_c620.yaml");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find(path + ":2: data '1FF' has an odd number of hex digits"), std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find("dji_feedback"), std::string::npos) << "good lines are still decoded";
}

TEST(CanCli, DecodeTakesFfx8ForAnMitCommand) {
  // FF x 8 is the MIT command with p, v, kp, kd, t at their maxima (EncodeDmMit produces it);
  // it once indexed the special-frame name table past its end (SIGSEGV).
  const std::string path = WriteTemp("ff.log",
                                     "(1.0) can0 001#FFFFFFFFFFFFFFFF\n"
                                     "(1.1) can0 001#FFFFFFFFFFFFFFFB\n");
  const Result r = RunCli("can decode " + path + " --robot config/dm_balance.yaml --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  ASSERT_TRUE(std::getline(lines, line));
  const auto mit = nlohmann::json::parse(line);
  EXPECT_EQ(mit["kind"], "dm_mit_command");
  EXPECT_DOUBLE_EQ(mit["torque_nm"].get<double>(), 10.0);  // code 4095 of 4095 = +T_MAX
  EXPECT_DOUBLE_EQ(mit["kp_nm_per_rad"].get<double>(), 500.0);
  ASSERT_TRUE(std::getline(lines, line));
  EXPECT_EQ(nlohmann::json::parse(line)["kind"], "dm_clear_error");
}

TEST(CanCli, DecodeJsonErrorFrameKeepsEveryClass) {
  // CAN_ERR_FLAG | CRTL | BUSOFF (0x20000044), data[1] = TX_PASSIVE.
  const std::string path = WriteTemp("err.log", "(1.0) can0 20000044#0020000000000000\n");
  const Result r = RunCli("can decode " + path + " --robot config/dm_balance.yaml --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["kind"], "error_frame");
  EXPECT_EQ(j["error"], "controller,bus_off");
  EXPECT_EQ(j["controller"], "tx_passive");
}

TEST(CanCli, DecodeUnreadableInputIsAnError) {
  const Result dir =
      RunCli("can decode " + ::testing::TempDir() + " --robot config/dm_balance.yaml");
  EXPECT_EQ(dir.rc, 1) << dir.err;
  EXPECT_NE(dir.err.find("read error: Is a directory"), std::string::npos) << dir.err;
  EXPECT_TRUE(dir.out.empty());
  const Result missing = RunCli("can decode /nonexistent.log --robot config/dm_balance.yaml");
  EXPECT_EQ(missing.rc, 1);
  EXPECT_NE(missing.err.find("cannot open '/nonexistent.log': No such file"), std::string::npos)
      << missing.err;
  // /dev/zero: endless bytes without a line break. Memory stays bounded (256-byte lines) and
  // it stops after 1 MiB without a line break.
  const Result zero = RunCli("can decode /dev/zero --robot config/dm_balance.yaml");
  EXPECT_EQ(zero.rc, 1);
  EXPECT_NE(zero.err.find("no line break in 1048576 bytes: not a candump log"), std::string::npos)
      << zero.err.substr(0, 2000);
  EXPECT_LT(zero.err.size(), 2000u);
}

TEST(CanCli, DecodeErrorOutputIsBoundedAndEscaped) {
  // 1000 malformed lines with control bytes (ESC, BEL, 0xFF) and one overlong line.
  std::string text;
  for (int i = 0; i < 1000; ++i) text += "(1.0) can0 2\x1b[2J\x07\xff#00\n";
  text += std::string(5000, 'A') + "\n";
  text += "(2.0) can0 201#1FFF01F4FC182800\n";
  const std::string path = WriteTemp("noise.log", text);
  const Result r =
      RunCli("can decode " + path + " --robot tests/drivers/data/rm_infantry_c620.yaml");
  EXPECT_EQ(r.rc, 1);
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << "raw bytes echoed to the terminal";
  EXPECT_EQ(r.err.find('\x07'), std::string::npos);
  EXPECT_NE(r.err.find("\\x1B[2J\\x07\\xFF"), std::string::npos) << r.err.substr(0, 500);
  EXPECT_NE(r.err.find("1001 malformed lines (first 20 shown)"), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 20u * 300u) << "20 messages of < 300 bytes and a summary";
  EXPECT_NE(r.out.find("dji_feedback"), std::string::npos) << "good lines are still decoded";
  // The overlong line alone, reported as such (not parsed).
  const std::string longer = WriteTemp("long.log", std::string(5000, 'A') + "\n");
  const Result l = RunCli("can decode " + longer + " --robot config/rm_infantry.yaml");
  EXPECT_EQ(l.rc, 1);
  EXPECT_NE(l.err.find(":1: line longer than 256 bytes: 'AAAA"), std::string::npos) << l.err;
  EXPECT_LT(l.err.size(), 400u);
}

TEST(CanCli, UsageErrorsNameTheProblem) {
  const std::pair<const char*, const char*> cases[] = {
      {"can", "usage: wheelleg can"},
      {"can frobnicate", "unknown action 'frobnicate'"},
      {"can budget", "missing required flag --robot"},
      {"can budget --robot config/dm_balance.yaml --speed 3", "unknown flag --speed"},
      {"can decode --robot config/dm_balance.yaml", "missing the candump log FILE"},
      {"can enable --bus can0 --motor m3", "expected dm:N"},
      {"can enable --bus can0 --motor dm:1", "MST_ID is unknown"},
      {"can enable --bus can0 --motor dm:5000 --master-id 17", "--motor dm:N"},
  };
  for (const auto& [args, needle] : cases) {
    const Result r = RunCli(args);
    EXPECT_EQ(r.rc, 2) << args;
    EXPECT_NE((r.err + r.out).find(needle), std::string::npos) << args << " -> " << r.err << r.out;
  }
}

TEST(CanCli, ConfigurationErrorsNameFileAndKey) {
  const Result missing = RunCli("can budget --robot /nonexistent/robot.yaml");
  EXPECT_EQ(missing.rc, 1);
  EXPECT_NE(missing.err.find("/nonexistent/robot.yaml"), std::string::npos) << missing.err;
  const std::string path =
      WriteTemp("badkey.yaml",
                PresetWith("config/dm_balance.yaml", "loop_rate_hz: 500", "loop_rate_hz: 50000"));
  const Result r = RunCli("can budget --robot " + path);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("can.loop_rate_hz = 50000"), std::string::npos) << r.err;
}

TEST(CanCli, HardwareToolsWithoutCanSayWhy) {
  // This host has no CAN (or no can9 interface): a clear error, exit 1.
  const Result r = RunCli("can read-limits --bus can9 --motor dm:1 --master-id 17");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("SocketCAN can9"), std::string::npos) << r.err;
}

}  // namespace
