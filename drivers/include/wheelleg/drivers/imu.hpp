#pragma once
/// @file imu.hpp
/// IMU interface and the WIT-motion serial protocol (WT901 / JY901 / HWT-series "0x55"
/// frames, public in WIT-motion's protocol manual), read from a Linux serial port with termios.
///
/// Frame: 0x55, type, 8 data bytes = four int16 little-endian, checksum = low byte of the sum
/// of the first 10 bytes. Types used: 0x51 acceleration (raw / 32768 * 16 g), 0x52 angular
/// rate (raw / 32768 * 2000 deg/s), 0x53 angle roll/pitch/yaw (raw / 32768 * 180 deg); the
/// fourth word of 0x51/0x52 is temperature (raw / 100 degC). Other types are counted and
/// skipped. A sample is complete when an angle frame follows acceleration and rate frames.
///
/// Axes and signs are the sensor's own (x forward, y left, z up on the WT901 case print);
/// roll about x, pitch about y, yaw about z, right-handed. Mounting is applied above this layer.
/// g = 9.80665 m/s^2 converts the manual's "g".

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

namespace wheelleg::drivers {

enum class ImuStatus { kNoData, kOk, kStale };

struct ImuSample {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::array<double, 3> attitude_rad{kNaN, kNaN, kNaN};        ///< roll, pitch, yaw
  std::array<double, 3> angular_rate_radps{kNaN, kNaN, kNaN};  ///< x, y, z
  std::array<double, 3> acceleration_mps2{kNaN, kNaN, kNaN};   ///< x, y, z (incl. gravity)
  double temperature_c = kNaN;
  std::int64_t timestamp_ns = 0;  ///< CLOCK_MONOTONIC when the sample completed
  ImuStatus status = ImuStatus::kNoData;
};

struct ImuStats {
  std::uint64_t frames_ok = 0;
  std::uint64_t samples = 0;
  std::uint64_t checksum_errors = 0;
  std::uint64_t skipped_bytes = 0;  ///< bytes discarded while looking for 0x55
  std::uint64_t unknown_types = 0;
  std::uint64_t incomplete_samples = 0;  ///< angle frame without accel+rate before it
  std::uint64_t read_errors = 0;
  std::uint64_t stale_events = 0;
};

enum class [[nodiscard]] ImuPollStatus{kNewSample, kNoNewSample, kStale, kReadError};

class Imu {
 public:
  virtual ~Imu() = default;
  /// Reads what the device has, waiting at most until `deadline_ns` (CLOCK_MONOTONIC) for a
  /// new sample; once the deadline has passed it stops reading even if bytes keep coming (at
  /// least one read per call). No allocation, no exceptions.
  virtual ImuPollStatus Poll(std::int64_t deadline_ns) noexcept = 0;
  [[nodiscard]] virtual const ImuSample& sample() const noexcept = 0;
  [[nodiscard]] virtual const ImuStats& stats() const noexcept = 0;
};

/// Byte-stream parser of the WIT protocol (pure: no I/O). Partial frames carry over.
class WitParser {
 public:
  /// Feeds bytes; returns the number of complete samples produced (latest in sample()).
  int Feed(const std::uint8_t* data, std::size_t size, std::int64_t now_ns) noexcept;
  [[nodiscard]] const ImuSample& sample() const noexcept { return sample_; }
  [[nodiscard]] ImuStats& stats() noexcept { return stats_; }
  [[nodiscard]] const ImuStats& stats() const noexcept { return stats_; }

  static constexpr std::size_t kFrameSize = 11;

 private:
  bool HandleFrame(std::int64_t now_ns) noexcept;
  std::array<std::uint8_t, kFrameSize> buf_{};
  std::size_t len_ = 0;
  bool have_accel_ = false;
  bool have_rate_ = false;
  ImuSample pending_;
  ImuSample sample_;
  ImuStats stats_;
};

/// Builds one WIT frame (for tests and emulators): 0x55 type w0..w3 checksum.
std::array<std::uint8_t, 11> MakeWitFrame(std::uint8_t type, std::int16_t w0, std::int16_t w1,
                                          std::int16_t w2, std::int16_t w3) noexcept;

class SerialError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A raw (non-canonical, 8N1, no flow control) non-blocking serial port.
class SerialPort {
 public:
  /// Throws SerialError naming the device and the failing call; `baud` must be one of 9600,
  /// 19200, 38400, 57600, 115200, 230400, 460800, 921600.
  static std::unique_ptr<SerialPort> Open(const std::string& device, int baud);
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;
  [[nodiscard]] int fd() const noexcept { return fd_; }
  [[nodiscard]] const std::string& device() const noexcept { return device_; }

 private:
  SerialPort(int fd, std::string device) : fd_(fd), device_(std::move(device)) {}
  int fd_;
  std::string device_;
};

/// WIT-motion IMU on a serial port.
class WitImu final : public Imu {
 public:
  /// `stale_after_s`: without a complete sample for this long the IMU reports kStale and the
  /// sample's values become NaN.
  WitImu(std::unique_ptr<SerialPort> port, double stale_after_s);
  ImuPollStatus Poll(std::int64_t deadline_ns) noexcept override;
  [[nodiscard]] const ImuSample& sample() const noexcept override { return sample_; }
  [[nodiscard]] const ImuStats& stats() const noexcept override { return parser_.stats(); }

 private:
  std::unique_ptr<SerialPort> port_;
  std::int64_t stale_after_ns_;
  std::int64_t created_ns_;
  WitParser parser_;
  ImuSample sample_;
};

}  // namespace wheelleg::drivers
