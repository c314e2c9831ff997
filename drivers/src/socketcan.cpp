#include "wheelleg/drivers/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace wheelleg::drivers {
namespace {

std::string Errno(const std::string& what, int err) {
  return what + ": " + std::strerror(err) + " (errno " + std::to_string(err) + ")";
}

[[noreturn]] void Throw(int fd, const std::string& interface, const std::string& what) {
  const int err = errno;
  if (fd >= 0) ::close(fd);
  throw SocketCanError("SocketCAN " + interface + ": " + Errno(what, err), err);
}

}  // namespace

std::string SocketCanTransport::ProbeSupport() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return Errno("socket(PF_CAN, SOCK_RAW, CAN_RAW)", errno);
  ::close(fd);
  return "";
}

std::unique_ptr<SocketCanTransport> SocketCanTransport::Open(const std::string& interface,
                                                             const SocketCanOptions& options) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    throw SocketCanError("SocketCAN: interface name '" + interface + "' is empty or too long",
                         EINVAL);
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) Throw(-1, interface, "socket(PF_CAN, SOCK_RAW, CAN_RAW)");

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0)
    Throw(fd, interface, "SIOCGIFINDEX (no such interface?)");

  std::vector<can_filter> filters;
  for (const std::uint32_t id : options.filter_ids) {
    filters.push_back({id & CAN_SFF_MASK, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK});
  }
  if (!filters.empty() &&
      ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
    Throw(fd, interface, "setsockopt(CAN_RAW_FILTER)");
  }
  const can_err_mask_t err_mask = options.error_mask;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
    Throw(fd, interface, "setsockopt(CAN_RAW_ERR_FILTER)");
  }
  const int own = options.receive_own_frames ? 1 : 0;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) < 0) {
    Throw(fd, interface, "setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  const int one = 1;
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0) {
    Throw(fd, interface, "setsockopt(SO_TIMESTAMPNS)");
  }
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
    Throw(fd, interface, "setsockopt(SO_RXQ_OVFL)");
  }
  if (options.receive_buffer_bytes > 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes,
                   sizeof options.receive_buffer_bytes) < 0) {
    Throw(fd, interface, "setsockopt(SO_RCVBUF)");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) Throw(fd, interface, "bind");
  return std::unique_ptr<SocketCanTransport>(new SocketCanTransport(fd, interface));
}

SocketCanTransport::SocketCanTransport(int fd, std::string interface)
    : fd_(fd), interface_(std::move(interface)) {}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

SendStatus SocketCanTransport::Send(const CanFrame& frame) noexcept {
  if (frame.dlc > 8 || frame.error || (!frame.extended && frame.id > CAN_SFF_MASK) ||
      frame.id > CAN_EFF_MASK) {
    ++stats_.tx_errors;
    return SendStatus::kInvalidFrame;
  }
  if (state_ == BusState::kBusOff) {
    ++stats_.tx_errors;
    return SendStatus::kBusOff;
  }
  can_frame raw{};
  raw.can_id = frame.id | (frame.extended ? CAN_EFF_FLAG : 0u) | (frame.remote ? CAN_RTR_FLAG : 0u);
  raw.len = frame.dlc;
  std::memcpy(raw.data, frame.data.data(), 8);
  const ssize_t n = ::write(fd_, &raw, sizeof raw);
  if (n == static_cast<ssize_t>(sizeof raw)) {
    ++stats_.tx_frames;
    return SendStatus::kOk;
  }
  if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK)) {
    ++stats_.tx_queue_full;
    return SendStatus::kQueueFull;
  }
  ++stats_.tx_errors;
  if (n < 0 && (errno == ENETDOWN || errno == ENODEV || errno == ENXIO)) return SendStatus::kDown;
  return SendStatus::kError;
}

ReceiveStatus SocketCanTransport::Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept {
  while (true) {
    can_frame raw{};
    iovec iov{&raw, sizeof raw};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        ++stats_.rx_errors;
        return ReceiveStatus::kError;
      }
      const std::int64_t now = MonotonicNowNs();
      if (now >= deadline_ns) return ReceiveStatus::kTimeout;
      const std::int64_t wait = deadline_ns - now;
      timespec ts{static_cast<time_t>(wait / 1'000'000'000),
                  static_cast<long>(wait % 1'000'000'000)};
      pollfd pfd{fd_, POLLIN, 0};
      const int p = ::ppoll(&pfd, 1, &ts, nullptr);
      if (p < 0 && errno != EINTR) {
        ++stats_.rx_errors;
        return ReceiveStatus::kError;
      }
      if (p == 0) return ReceiveStatus::kTimeout;
      continue;
    }
    if (n != static_cast<ssize_t>(sizeof raw) || raw.len > 8) {
      ++stats_.rx_invalid;  // e.g. a CAN FD frame on an FD-capable interface
      continue;
    }
    CanFrame out;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        out.timestamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        stats_.rx_overflow_drops += drops - last_drop_count_;  // kernel counter is cumulative
        last_drop_count_ = drops;
      }
    }
    out.extended = (raw.can_id & CAN_EFF_FLAG) != 0;
    out.remote = (raw.can_id & CAN_RTR_FLAG) != 0;
    out.error = (raw.can_id & CAN_ERR_FLAG) != 0;
    out.id = raw.can_id & (out.error ? CAN_ERR_MASK : (out.extended ? CAN_EFF_MASK : CAN_SFF_MASK));
    out.dlc = raw.len;
    std::memcpy(out.data.data(), raw.data, 8);
    if (out.error) {
      ApplyErrorFrame(out, &stats_, &state_);
      continue;
    }
    if (state_ == BusState::kBusOff) state_ = BusState::kErrorActive;  // it receives again
    ++stats_.rx_frames;
    *frame = out;
    return ReceiveStatus::kFrame;
  }
}

}  // namespace wheelleg::drivers
