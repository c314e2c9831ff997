// The binary cycle log: writer -> file -> reader round trip, dropped records, and every kind of
// bad file giving an error that names the offset.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/runtime/cycle_log.hpp"

namespace wheelleg::runtime {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/wheelleg_" + std::to_string(::getpid()) + "_" + name;
}

CycleRecord Record(std::uint64_t i) {
  CycleRecord r;
  r.cycle = i;
  r.time_s = 1e-3 * static_cast<double>(i);
  r.mode = i % 7;
  r.est_dx_mps = 0.5 + 1e-6 * static_cast<double>(i);
  r.mpc_solve_time_s = 2.5e-3;
  return r;
}

TEST(CycleLog, Crc32CheckValue) {
  // The standard CRC-32/ISO-HDLC check value of "123456789" is 0xCBF43926.
  const char* s = "123456789";
  EXPECT_EQ(Crc32({reinterpret_cast<const std::uint8_t*>(s), 9}), 0xCBF43926u);
}

TEST(CycleLog, WriterReaderRoundTrip) {
  const std::string path = TempPath("roundtrip.wlog");
  {
    LogWriter w(path);
    for (std::uint64_t i = 0; i < 3000; ++i) {
      while (!w.Push(Record(i))) {
      }  // the test may wait; the loop never would
    }
    w.Close();
    EXPECT_EQ(w.written(), 3000u);
    EXPECT_FALSE(w.write_failed());
  }
  const LogParseResult r = ReadLogFile(path);
  ASSERT_TRUE(r.ok) << r.error;
  const ParsedLog& log = r.log;
  ASSERT_EQ(log.record_count, 3000u);
  ASSERT_EQ(log.fields.size(), CycleRecordFields().size());
  EXPECT_EQ(log.fields[0].name, "cycle");
  EXPECT_EQ(log.fields[1].name, "time_s");
  EXPECT_EQ(log.fields[1].unit, "s");
  const int dx = log.FieldIndex("est_dx_mps"), mode = log.FieldIndex("mode");
  ASSERT_GE(dx, 0);
  ASSERT_GE(mode, 0);
  EXPECT_EQ(log.fields[mode].type, LogFieldType::kUint64);
  EXPECT_EQ(log.FieldIndex("no_such_field"), -1);
  for (std::size_t i = 0; i < 3000; i += 123) {
    EXPECT_EQ(log.Value(i, 0), static_cast<double>(i));
    EXPECT_EQ(log.Value(i, dx), Record(i).est_dx_mps);
    EXPECT_EQ(log.Value(i, mode), static_cast<double>(i % 7));
  }
  std::remove(path.c_str());
}

TEST(CycleLog, FullQueueDropsAndCountsWithoutBlocking) {
  const std::string path = TempPath("drops.wlog");
  LogWriter w(path);
  // Far more than the queue holds, faster than a 2 ms writer period can drain: some are
  // dropped, and written + dropped accounts for every push.
  std::uint64_t accepted = 0;
  for (std::uint64_t i = 0; i < 100000; ++i) accepted += w.Push(Record(i)) ? 1 : 0;
  w.Close();
  EXPECT_GT(w.dropped(), 0u);
  EXPECT_EQ(w.written(), accepted);
  EXPECT_EQ(w.written() + w.dropped(), 100000u);
  const LogParseResult r = ReadLogFile(path);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.log.record_count, accepted);
  std::remove(path.c_str());
}

TEST(CycleLog, PushAllocatesNothing) {
  const std::string path = TempPath("alloc.wlog");
  LogWriter w(path);
  const CycleRecord rec = Record(1);
  testing::AllocationScope scope;
  for (int i = 0; i < 1000; ++i) (void)w.Push(rec);
  EXPECT_EQ(scope.count(), 0u);
  w.Close();
  std::remove(path.c_str());
}

// A small log built with the encoder: 2 fields, 3 records.
std::vector<std::uint8_t> SmallLog() {
  std::vector<std::uint8_t> b =
      EncodeLogHeader({{"a_m", "m", LogFieldType::kFloat64}, {"n", "1", LogFieldType::kUint64}});
  for (int i = 0; i < 3; ++i) {
    std::uint8_t values[16];
    const double a = 0.25 * i;
    const std::uint64_t n = 10 + i;
    std::memcpy(values, &a, 8);
    std::memcpy(values + 8, &n, 8);
    EncodeLogRecord(values, &b);
  }
  return b;
}

// Header of SmallLog: 24 fixed bytes + (type, 3, "a_m", 1, "m") = 7 + (type, 1, "n", 1, "1") = 5.
constexpr std::size_t kSmallHeader = 24 + 7 + 5;
constexpr std::size_t kSmallRecord = 8 + 16;

TEST(CycleLog, ParsesAnEncodedLog) {
  const auto b = SmallLog();
  ASSERT_EQ(b.size(), kSmallHeader + 3 * kSmallRecord);
  const LogParseResult r = ParseLog(b);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.log.record_count, 3u);
  EXPECT_EQ(r.log.Value(2, 0), 0.5);
  EXPECT_EQ(r.log.Value(2, 1), 12.0);
}

TEST(CycleLog, TruncatedRecordNamesItsOffset) {
  auto b = SmallLog();
  b.resize(b.size() - 5);
  const LogParseResult r = ParseLog(b);
  EXPECT_FALSE(r.ok);
  const std::size_t at = kSmallHeader + 2 * kSmallRecord;  // record 2 starts here
  EXPECT_EQ(r.error_offset, at);
  EXPECT_EQ(r.error, "offset " + std::to_string(at) + ": truncated record 2: 19 of 24 bytes");
}

TEST(CycleLog, CorruptRecordNamesItsOffset) {
  auto b = SmallLog();
  b[kSmallHeader + kSmallRecord + 12] ^= 0x01;  // a bit flip inside record 1's values
  LogParseResult r = ParseLog(b);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "offset " + std::to_string(kSmallHeader + kSmallRecord) +
                         ": record 1: checksum mismatch (corrupt log)");
  b = SmallLog();
  b[kSmallHeader] = 0;  // record 0's sync word
  r = ParseLog(b);
  EXPECT_EQ(r.error,
            "offset " + std::to_string(kSmallHeader) + ": record 0: bad sync word (corrupt log)");
}

TEST(CycleLog, BadHeaders) {
  const auto good = SmallLog();
  auto b = good;
  b[0] = 'X';
  EXPECT_EQ(ParseLog(b).error, "offset 0: not a wheelleg log (bad magic)");
  b = good;
  b[8] = 2;
  EXPECT_EQ(ParseLog(b).error, "offset 8: unsupported log version 2 (expected 1)");
  b = good;
  b[16] = 99;
  EXPECT_EQ(ParseLog(b).error, "offset 16: record size 99 != 8 + 8 * field count (24)");
  b = good;
  b[24] = 'z';
  EXPECT_EQ(ParseLog(b).error, "offset 24: field 0: unknown type byte 122");
  b.assign(good.begin(), good.begin() + 30);
  EXPECT_EQ(ParseLog(b).error, "offset 30: truncated header: header size 36, file 30 bytes");
  b.assign(good.begin(), good.begin() + 10);
  EXPECT_EQ(ParseLog(b).error, "offset 10: truncated header: 10 of at least 24 bytes");
  EXPECT_FALSE(ParseLog({}).ok);
  const LogParseResult missing = ReadLogFile("/nonexistent/x.wlog");
  EXPECT_EQ(missing.error, "/nonexistent/x.wlog: cannot open: No such file or directory");
}

TEST(CycleLog, RandomCorruptionNeverCrashes) {
  // Fuzz-style: every truncation and 2000 random byte edits give either a log or an error. A
  // cut at a record boundary (a log stopped by a power loss) is a valid, shorter log.
  const auto good = SmallLog();
  for (std::size_t n = 0; n < good.size(); ++n) {
    const std::vector<std::uint8_t> b(good.begin(), good.begin() + n);
    const LogParseResult r = ParseLog(b);
    const bool boundary = n >= kSmallHeader && (n - kSmallHeader) % kSmallRecord == 0;
    EXPECT_EQ(r.ok, boundary) << n;
    EXPECT_EQ(r.error.empty(), boundary) << n;
    if (boundary) {
      EXPECT_EQ(r.log.record_count, (n - kSmallHeader) / kSmallRecord);
    }
  }
  std::mt19937 rng(5);
  int ok = 0;
  for (int i = 0; i < 2000; ++i) {
    auto b = good;
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < edits; ++k) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
    const LogParseResult r = ParseLog(b);
    if (r.ok) {
      ++ok;
    } else {
      EXPECT_LE(r.error_offset, b.size());
    }
  }
  EXPECT_LT(ok, 2000);
}

TEST(CycleLog, UnwritablePathIsAnError) {
  try {
    LogWriter w("/nonexistent-dir/x.wlog");
    FAIL() << "no error";
  } catch (const common::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("log file /nonexistent-dir/x.wlog: cannot create"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace wheelleg::runtime
