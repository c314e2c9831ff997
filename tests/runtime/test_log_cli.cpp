// `wheelleg log csv|plot`, run as the user runs it: output, exit codes and error messages.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "wheelleg/runtime/cycle_log.hpp"

namespace wheelleg::runtime {
namespace {

using wheelleg::testing::RunCli;

std::string Temp(const std::string& name) {
  return ::testing::TempDir() + "/wheelleg_cli_" + std::to_string(::getpid()) + "_" + name;
}

// A log of 5 cycles at 1 kHz with est_dx_mps = 0.1 * i.
std::string WriteLog(const std::string& name) {
  const std::string path = Temp(name);
  LogWriter w(path);
  for (int i = 0; i < 5; ++i) {
    CycleRecord r;
    r.cycle = static_cast<std::uint64_t>(i);
    r.time_s = 1e-3 * i;
    r.est_dx_mps = 0.1 * i;
    r.mode = 2;
    EXPECT_TRUE(w.Push(r));
  }
  w.Close();
  return path;
}

TEST(LogCli, CsvHasTheHeaderAndEveryRecord) {
  const std::string log = WriteLog("csv.wlog");
  const auto r = RunCli("log csv " + log);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("cycle,time_s,cycle_dt_s,mode,", 0), 0u) << header;
  std::vector<std::string> rows;
  while (std::getline(in, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[3].rfind("3,0.0030000000000000001,0,2,", 0), 0u) << rows[3];
  // --out writes a file with the same content.
  const std::string csv = Temp("out.csv");
  const auto r2 = RunCli("log csv " + log + " --out " + csv);
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  std::ifstream f(csv);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(f), {}), r.out);
  std::filesystem::remove(csv);
  std::filesystem::remove(log);
}

TEST(LogCli, PlotWritesOnePngPerGroup) {
  const std::string log = WriteLog("plot.wlog");
  const std::string dir = Temp("plots");
  const auto r = RunCli("log plot " + log + " --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* g : {"est", "imu", "left", "right", "cmd", "out", "mpc", "mode"}) {
    const std::filesystem::path png = std::filesystem::path(dir) / (std::string(g) + ".png");
    ASSERT_TRUE(std::filesystem::exists(png)) << png;
    std::ifstream f(png, std::ios::binary);
    char magic[4] = {};
    f.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
  }
  std::filesystem::remove_all(dir);
  std::filesystem::remove(log);
}

TEST(LogCli, TruncatedLogNamesTheOffset) {
  const std::string log = WriteLog("trunc.wlog");
  const auto size = std::filesystem::file_size(log);
  std::filesystem::resize_file(log, size - 10);
  const auto r = RunCli("log csv " + log);
  EXPECT_EQ(r.exit_code, 1);
  // The 5th record (index 4) starts one record (8 + 8 * field count bytes) before the old end.
  const std::size_t record = 8 + 8 * CycleRecordFields().size();
  EXPECT_NE(r.err.find("offset " + std::to_string(size - record) + ": truncated record 4"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(r.out.empty());
  std::filesystem::remove(log);
}

TEST(LogCli, UsageErrors) {
  auto r = RunCli("log csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing LOG"), std::string::npos) << r.err;
  r = RunCli("log dump x.wlog");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown action 'dump'"), std::string::npos) << r.err;
  const std::string log = WriteLog("noout.wlog");
  r = RunCli("log plot " + log);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  std::filesystem::remove(log);
  r = RunCli("log csv /nonexistent/x.wlog");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("/nonexistent/x.wlog: cannot open"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace wheelleg::runtime
