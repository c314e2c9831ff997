#include "wheelleg/drivers/imu.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <numbers>

#include "wheelleg/drivers/can_transport.hpp"

namespace wheelleg::drivers {
namespace {

constexpr double kStandardGravity = 9.80665;
constexpr double kDegToRad = std::numbers::pi / 180.0;

std::int16_t Word(const std::array<std::uint8_t, 11>& b, int i) noexcept {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(b[2 + 2 * i] | (b[3 + 2 * i] << 8)));
}

std::uint8_t Checksum(const std::uint8_t* b) noexcept {
  unsigned sum = 0;
  for (int i = 0; i < 10; ++i) sum += b[i];
  return static_cast<std::uint8_t>(sum & 0xFF);
}

}  // namespace

std::array<std::uint8_t, 11> MakeWitFrame(std::uint8_t type, std::int16_t w0, std::int16_t w1,
                                          std::int16_t w2, std::int16_t w3) noexcept {
  std::array<std::uint8_t, 11> f{};
  f[0] = 0x55;
  f[1] = type;
  const std::int16_t w[4] = {w0, w1, w2, w3};
  for (int i = 0; i < 4; ++i) {
    const auto u = static_cast<std::uint16_t>(w[i]);
    f[2 + 2 * i] = static_cast<std::uint8_t>(u & 0xFF);
    f[3 + 2 * i] = static_cast<std::uint8_t>(u >> 8);
  }
  f[10] = Checksum(f.data());
  return f;
}

bool WitParser::HandleFrame(std::int64_t now_ns) noexcept {
  ++stats_.frames_ok;
  const double w0 = Word(buf_, 0), w1 = Word(buf_, 1), w2 = Word(buf_, 2), w3 = Word(buf_, 3);
  switch (buf_[1]) {
    case 0x51: {
      const double k = 16.0 * kStandardGravity / 32768.0;
      pending_.acceleration_mps2 = {w0 * k, w1 * k, w2 * k};
      pending_.temperature_c = w3 / 100.0;
      have_accel_ = true;
      return false;
    }
    case 0x52: {
      const double k = 2000.0 * kDegToRad / 32768.0;
      pending_.angular_rate_radps = {w0 * k, w1 * k, w2 * k};
      have_rate_ = true;
      return false;
    }
    case 0x53: {
      const double k = 180.0 * kDegToRad / 32768.0;
      pending_.attitude_rad = {w0 * k, w1 * k, w2 * k};
      if (!(have_accel_ && have_rate_)) {
        ++stats_.incomplete_samples;
        return false;
      }
      pending_.timestamp_ns = now_ns;
      pending_.status = ImuStatus::kOk;
      sample_ = pending_;
      have_accel_ = have_rate_ = false;
      ++stats_.samples;
      return true;
    }
    default:
      ++stats_.unknown_types;
      return false;
  }
}

int WitParser::Feed(const std::uint8_t* data, std::size_t size, std::int64_t now_ns) noexcept {
  int samples = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const std::uint8_t byte = data[i];
    if (len_ == 0 && byte != 0x55) {
      ++stats_.skipped_bytes;
      continue;
    }
    buf_[len_++] = byte;
    if (len_ < kFrameSize) continue;
    if (Checksum(buf_.data()) == buf_[10]) {
      if (HandleFrame(now_ns)) ++samples;
      len_ = 0;
      continue;
    }
    // Bad checksum: drop the leading 0x55 and resynchronise on the next 0x55 in the buffer.
    ++stats_.checksum_errors;
    std::size_t next = 1;
    while (next < kFrameSize && buf_[next] != 0x55) ++next;
    stats_.skipped_bytes += next;
    for (std::size_t j = next; j < kFrameSize; ++j) buf_[j - next] = buf_[j];
    len_ = kFrameSize - next;
  }
  return samples;
}

// ------------------------------------------------------------------------ serial --

std::unique_ptr<SerialPort> SerialPort::Open(const std::string& device, int baud) {
  speed_t speed = 0;
  switch (baud) {
    case 9600:
      speed = B9600;
      break;
    case 19200:
      speed = B19200;
      break;
    case 38400:
      speed = B38400;
      break;
    case 57600:
      speed = B57600;
      break;
    case 115200:
      speed = B115200;
      break;
    case 230400:
      speed = B230400;
      break;
    case 460800:
      speed = B460800;
      break;
    case 921600:
      speed = B921600;
      break;
    default:
      throw SerialError(
          "serial " + device + ": baud " + std::to_string(baud) +
          " not supported (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)");
  }
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw SerialError("serial " + device + ": open: " + std::strerror(errno));
  termios tio{};
  if (::tcgetattr(fd, &tio) < 0) {
    const int err = errno;
    ::close(fd);
    throw SerialError("serial " + device + ": tcgetattr: " + std::strerror(err));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) < 0) {
    const int err = errno;
    ::close(fd);
    throw SerialError("serial " + device + ": tcsetattr: " + std::strerror(err));
  }
  ::tcflush(fd, TCIFLUSH);
  return std::unique_ptr<SerialPort>(new SerialPort(fd, device));
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

// ------------------------------------------------------------------------ WitImu --

WitImu::WitImu(std::unique_ptr<SerialPort> port, double stale_after_s)
    : port_(std::move(port)),
      stale_after_ns_(static_cast<std::int64_t>(stale_after_s * 1e9)),
      created_ns_(MonotonicNowNs()) {}

ImuPollStatus WitImu::Poll(std::int64_t deadline_ns) noexcept {
  std::uint8_t buf[256];
  bool got = false;
  while (true) {
    const ssize_t n = ::read(port_->fd(), buf, sizeof buf);
    if (n > 0) {
      const std::int64_t now = MonotonicNowNs();
      if (parser_.Feed(buf, static_cast<std::size_t>(n), now) > 0) {
        sample_ = parser_.sample();
        got = true;
      }
      // Checked after every read: a device that never stops sending cannot hold the caller.
      if (now >= deadline_ns) {
        if (got) return ImuPollStatus::kNewSample;
        break;
      }
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EIO) {
      ++parser_.stats().read_errors;
      return ImuPollStatus::kReadError;
    }
    if (got) return ImuPollStatus::kNewSample;
    const std::int64_t now = MonotonicNowNs();
    if (now >= deadline_ns) break;
    const std::int64_t wait = deadline_ns - now;
    timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    pollfd pfd{port_->fd(), POLLIN, 0};
    const int p = ::ppoll(&pfd, 1, &ts, nullptr);
    if (p == 0) break;
    if (p < 0 && errno != EINTR) {
      ++parser_.stats().read_errors;
      return ImuPollStatus::kReadError;
    }
    if (p > 0 && (pfd.revents & POLLIN) == 0) {
      // POLLHUP without data (pty master closed): nothing to read until the deadline.
      break;
    }
  }
  const std::int64_t now = MonotonicNowNs();
  const std::int64_t last =
      sample_.status == ImuStatus::kNoData ? created_ns_ : sample_.timestamp_ns;
  if (now - last > stale_after_ns_) {
    if (sample_.status != ImuStatus::kStale) {
      ++parser_.stats().stale_events;
      const std::int64_t stamp = sample_.timestamp_ns;
      sample_ = ImuSample{};
      sample_.timestamp_ns = stamp;
      sample_.status = ImuStatus::kStale;
    }
    return ImuPollStatus::kStale;
  }
  return ImuPollStatus::kNoNewSample;
}

}  // namespace wheelleg::drivers
