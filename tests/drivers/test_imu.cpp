// WIT-motion IMU: the parser on byte streams, and the real serial path through a
// pseudo-terminal pair (openpty), including checksum errors, partial frames, a silent sensor.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "alloc_counter.hpp"
#include "wheelleg/drivers/can_transport.hpp"
#include "wheelleg/drivers/imu.hpp"

namespace wheelleg::drivers {
namespace {

std::vector<std::uint8_t> SampleBytes(std::int16_t accel_x, std::int16_t rate_z,
                                      std::int16_t pitch) {
  std::vector<std::uint8_t> out;
  for (const auto& f :
       {MakeWitFrame(0x51, accel_x, 0, 2048, 2500), MakeWitFrame(0x52, 0, 0, rate_z, 0),
        MakeWitFrame(0x53, 0, pitch, -16384, 0)}) {
    out.insert(out.end(), f.begin(), f.end());
  }
  return out;
}

TEST(WitParser, FrameLayoutAndChecksum) {
  // 0x55 0x53, words 0x1000 (LE 00 10), 0, 0, 0: checksum = 0x55 + 0x53 + 0x10 = 0xB8.
  const auto f = MakeWitFrame(0x53, 0x1000, 0, 0, 0);
  EXPECT_EQ(f[0], 0x55);
  EXPECT_EQ(f[1], 0x53);
  EXPECT_EQ(f[2], 0x00);
  EXPECT_EQ(f[3], 0x10);
  EXPECT_EQ(f[10], 0xB8);
}

TEST(WitParser, ScalesFromTheWitManual) {
  WitParser p;
  const auto bytes = SampleBytes(2048, 16384, 8192);
  ASSERT_EQ(p.Feed(bytes.data(), bytes.size(), 5), 1);
  const ImuSample& s = p.sample();
  EXPECT_EQ(s.status, ImuStatus::kOk);
  EXPECT_EQ(s.timestamp_ns, 5);
  // accel: raw / 32768 * 16 g: 2048 -> 1 g = 9.80665 m/s^2.
  EXPECT_NEAR(s.acceleration_mps2[0], 9.80665, 1e-9);
  EXPECT_NEAR(s.acceleration_mps2[2], 9.80665, 1e-9);
  EXPECT_NEAR(s.temperature_c, 25.0, 1e-12);  // 2500 / 100
  // rate: raw / 32768 * 2000 deg/s: 16384 -> 1000 deg/s = 17.4533 rad/s.
  EXPECT_NEAR(s.angular_rate_radps[2], 1000.0 * std::numbers::pi / 180.0, 1e-9);
  // angle: raw / 32768 * 180 deg: 8192 -> 45 deg; -16384 -> -90 deg.
  EXPECT_NEAR(s.attitude_rad[1], std::numbers::pi / 4, 1e-12);
  EXPECT_NEAR(s.attitude_rad[2], -std::numbers::pi / 2, 1e-12);
  EXPECT_EQ(p.stats().frames_ok, 3u);
}

TEST(WitParser, PartialFramesAcrossReads) {
  WitParser p;
  const auto bytes = SampleBytes(100, 200, 300);
  int samples = 0;
  for (std::uint8_t b : bytes) samples += p.Feed(&b, 1, 0);  // one byte per read
  EXPECT_EQ(samples, 1);
  EXPECT_EQ(p.stats().checksum_errors, 0u);
}

TEST(WitParser, ChecksumErrorIsCountedAndResynchronised) {
  WitParser p;
  auto bytes = SampleBytes(100, 200, 300);
  bytes[5] ^= 0x01;  // corrupt the acceleration frame
  const auto good = SampleBytes(100, 200, 300);
  std::vector<std::uint8_t> stream = {0x00, 0x12};  // line noise before the first frame
  stream.insert(stream.end(), bytes.begin(), bytes.end());
  stream.insert(stream.end(), good.begin(), good.end());
  EXPECT_EQ(p.Feed(stream.data(), stream.size(), 0), 1);
  EXPECT_EQ(p.stats().checksum_errors, 1u);
  EXPECT_EQ(p.stats().incomplete_samples, 1u)
      << "the angle frame after a lost accel frame is not a sample";
  EXPECT_EQ(p.stats().samples, 1u);
  EXPECT_GE(p.stats().skipped_bytes, 2u);
}

TEST(WitParser, UnknownTypeCounted) {
  WitParser p;
  const auto f = MakeWitFrame(0x54, 1, 2, 3, 4);  // magnetometer: not used
  EXPECT_EQ(p.Feed(f.data(), f.size(), 0), 0);
  EXPECT_EQ(p.stats().unknown_types, 1u);
}

TEST(WitParser, FeedAllocatesNothing) {
  WitParser p;
  const auto bytes = SampleBytes(1, 2, 3);
  int samples = 0;
  testing::AllocationScope scope;
  for (int i = 0; i < 100; ++i) samples += p.Feed(bytes.data(), bytes.size(), i);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(samples, 100);
}

class PtyImu : public ::testing::Test {
 protected:
  void SetUp() override {
    char name[128] = {};
    ASSERT_EQ(openpty(&master_, &slave_, name, nullptr, nullptr), 0) << "openpty failed";
    slave_name_ = name;
  }
  void TearDown() override {
    if (master_ >= 0) ::close(master_);
    if (slave_ >= 0) ::close(slave_);
  }
  void Write(const std::vector<std::uint8_t>& b) {
    ASSERT_EQ(::write(master_, b.data(), b.size()), static_cast<ssize_t>(b.size()));
  }
  int master_ = -1;
  int slave_ = -1;
  std::string slave_name_;
};

TEST_F(PtyImu, ReadsSamplesThroughTheSerialPort) {
  WitImu imu(SerialPort::Open(slave_name_, 115200), 0.05);
  Write(SampleBytes(2048, 0, 8192));
  ImuPollStatus s = imu.Poll(MonotonicNowNs() + 200'000'000);
  ASSERT_EQ(s, ImuPollStatus::kNewSample);
  EXPECT_NEAR(imu.sample().acceleration_mps2[0], 9.80665, 1e-9);
  EXPECT_NEAR(imu.sample().attitude_rad[1], std::numbers::pi / 4, 1e-12);
  EXPECT_EQ(imu.sample().status, ImuStatus::kOk);
  // Half a sample: no new sample, no guess.
  auto bytes = SampleBytes(0, 0, 0);
  Write(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + 17));
  EXPECT_EQ(imu.Poll(MonotonicNowNs() + 5'000'000), ImuPollStatus::kNoNewSample);
  Write(std::vector<std::uint8_t>(bytes.begin() + 17, bytes.end()));
  EXPECT_EQ(imu.Poll(MonotonicNowNs() + 200'000'000), ImuPollStatus::kNewSample);
  EXPECT_NEAR(imu.sample().attitude_rad[1], 0.0, 1e-12);
}

TEST_F(PtyImu, ChecksumErrorsAreReportedNotDecoded) {
  WitImu imu(SerialPort::Open(slave_name_, 115200), 0.05);
  auto bad = SampleBytes(2048, 0, 8192);
  bad[30] ^= 0xFF;  // angle frame checksum byte (index 32 is its last byte; corrupt data)
  Write(bad);
  EXPECT_NE(imu.Poll(MonotonicNowNs() + 20'000'000), ImuPollStatus::kNewSample);
  EXPECT_EQ(imu.stats().checksum_errors, 1u);
  EXPECT_EQ(imu.sample().status, ImuStatus::kNoData);
  EXPECT_TRUE(std::isnan(imu.sample().attitude_rad[1]));
}

TEST_F(PtyImu, SilentSensorBecomesStale) {
  WitImu imu(SerialPort::Open(slave_name_, 115200), 0.02);
  Write(SampleBytes(2048, 0, 8192));
  ASSERT_EQ(imu.Poll(MonotonicNowNs() + 200'000'000), ImuPollStatus::kNewSample);
  // Nothing more arrives: within 20 ms + polling the IMU says stale and forgets the values.
  ImuPollStatus s = ImuPollStatus::kNoNewSample;
  for (int i = 0; i < 20 && s != ImuPollStatus::kStale; ++i)
    s = imu.Poll(MonotonicNowNs() + 5'000'000);
  EXPECT_EQ(s, ImuPollStatus::kStale);
  EXPECT_EQ(imu.sample().status, ImuStatus::kStale);
  EXPECT_TRUE(std::isnan(imu.sample().acceleration_mps2[0]));
  EXPECT_EQ(imu.stats().stale_events, 1u);
}

TEST(SerialPort, BadDeviceAndBaudAreClearErrors) {
  try {
    (void)SerialPort::Open("/dev/does-not-exist-imu", 115200);
    FAIL();
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/does-not-exist-imu"), std::string::npos);
  }
  try {
    (void)SerialPort::Open("/dev/null", 12345);
    FAIL();
  } catch (const SerialError& e) {
    EXPECT_NE(std::string(e.what()).find("12345"), std::string::npos);
  }
}

}  // namespace
}  // namespace wheelleg::drivers

namespace wheelleg::drivers {
namespace {

TEST_F(PtyImu, PollStopsAtItsDeadlineWhileBytesKeepComing) {
  // A device that sends faster than it is read: the pty holds far more than one poll may
  // take once the deadline has passed (one 256-byte read).
  WitImu imu(SerialPort::Open(slave_name_, 115200), 0.05);
  ASSERT_EQ(::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK), 0);
  const auto sample = SampleBytes(2048, 0, 8192);
  std::size_t written = 0;
  while (written < 1'000'000) {
    const ssize_t n = ::write(master_, sample.data(), sample.size());
    if (n <= 0) break;
    written += static_cast<std::size_t>(n);
  }
  // The tty layer moves the bytes to the slave side asynchronously: wait (bounded) for them.
  int pending_before = 0;
  for (int i = 0; i < 200 && pending_before <= 1024; ++i) {
    usleep(5'000);
    ASSERT_EQ(::ioctl(slave_, FIONREAD, &pending_before), 0);
  }
  ASSERT_GT(pending_before, 1024) << "the pty must hold a backlog for this test";
  testing::AllocationScope scope;
  const ImuPollStatus s = imu.Poll(MonotonicNowNs() - 1);  // deadline already passed
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(s, ImuPollStatus::kNewSample) << "256 bytes hold 7 frames = 2 complete samples";
  int pending_after = 0;
  ASSERT_EQ(::ioctl(slave_, FIONREAD, &pending_after), 0);
  EXPECT_GE(pending_after, pending_before - 256) << "read on past the deadline";
  EXPECT_LE(imu.stats().frames_ok, 256u / 11u);
}

}  // namespace
}  // namespace wheelleg::drivers
