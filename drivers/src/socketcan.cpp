#include "wheelleg/drivers/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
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

namespace {

// Opens, configures and binds one raw socket; returns the fd, or -1 with errno set and *failed
// naming the call. No allocation: usable from Reopen() on the real-time thread.
int OpenSocket(const std::string& interface, const SocketCanOptions& options,
               const char** failed) noexcept {
  auto fail = [&](int fd, const char* what) {
    const int err = errno;
    if (fd >= 0) ::close(fd);
    errno = err;
    *failed = what;
    return -1;
  };
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return fail(-1, "socket(PF_CAN, SOCK_RAW, CAN_RAW)");
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) return fail(fd, "SIOCGIFINDEX (no such interface?)");
  std::array<can_filter, SocketCanTransport::kMaxFilters> filters{};
  const std::size_t n = options.filter_ids.size();
  for (std::size_t i = 0; i < n; ++i) {
    filters[i] = {options.filter_ids[i] & CAN_SFF_MASK, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK};
  }
  if (n > 0 && ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                            static_cast<socklen_t>(n * sizeof(can_filter))) < 0) {
    return fail(fd, "setsockopt(CAN_RAW_FILTER)");
  }
  const can_err_mask_t err_mask = options.error_mask;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
    return fail(fd, "setsockopt(CAN_RAW_ERR_FILTER)");
  }
  const int own = options.receive_own_frames ? 1 : 0;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) < 0) {
    return fail(fd, "setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  const int one = 1;
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0) {
    return fail(fd, "setsockopt(SO_TIMESTAMPNS)");
  }
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
    return fail(fd, "setsockopt(SO_RXQ_OVFL)");
  }
  if (options.receive_buffer_bytes > 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes,
                   sizeof options.receive_buffer_bytes) < 0) {
    return fail(fd, "setsockopt(SO_RCVBUF)");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) return fail(fd, "bind");
  return fd;
}

bool IsGoneErrno(int err) noexcept { return err == ENODEV || err == ENXIO; }

// The interface's carrier from sysfs (what a CAN controller turns off in bus-off and on again
// when it restarts or is re-opened): 1 on, 0 off, -1 unknown (no sysfs). SIOCGIFFLAGS's
// IFF_RUNNING follows the operstate, which the kernel updates later (linkwatch), and
// IFF_LOWER_UP does not fit in ifr_flags. No allocation: the path is built on the stack.
int ReadCarrier(const std::string& interface) noexcept {
  char path[64] = "/sys/class/net/";
  std::size_t len = std::strlen(path);
  if (len + interface.size() + sizeof "/carrier" > sizeof path) return -1;
  std::copy_n(interface.data(), interface.size(), path + len);
  len += interface.size();
  std::memcpy(path + len, "/carrier", sizeof "/carrier");
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  char c = 0;
  const ssize_t n = ::read(fd, &c, 1);  // EINVAL while the interface is down
  ::close(fd);
  if (n != 1) return 0;
  return c == '1' ? 1 : 0;
}

}  // namespace

std::unique_ptr<SocketCanTransport> SocketCanTransport::Open(const std::string& interface,
                                                             const SocketCanOptions& options) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    throw SocketCanError("SocketCAN: interface name '" + interface + "' is empty or too long",
                         EINVAL);
  }
  if (options.filter_ids.size() > kMaxFilters) {
    throw SocketCanError("SocketCAN " + interface + ": " +
                             std::to_string(options.filter_ids.size()) + " filters, at most " +
                             std::to_string(kMaxFilters),
                         EINVAL);
  }
  const char* failed = "";
  const int fd = OpenSocket(interface, options, &failed);
  if (fd < 0) Throw(-1, interface, failed);
  return std::unique_ptr<SocketCanTransport>(new SocketCanTransport(fd, interface, options));
}

SocketCanTransport::SocketCanTransport(int fd, std::string interface, SocketCanOptions options)
    : fd_(fd), interface_(std::move(interface)), options_(std::move(options)) {}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketCanTransport::Reopen() noexcept {
  if (fd_ >= 0) ::close(fd_);
  const char* failed = "";
  fd_ = OpenSocket(interface_, options_, &failed);
  last_drop_count_ = 0;
  next_link_check_ns_ = MonotonicNowNs() + kLinkCheckPeriodNs;  // next attempt, not before
  if (fd_ < 0) {
    NoteLinkLost(true);
    return false;
  }
  ++stats_.reopen_events;
  // A new socket on a (re-)created interface: what the link flags say decides the state.
  link_lost_seen_ = true;
  CheckLink(MonotonicNowNs());
  return true;
}

void SocketCanTransport::NoteLinkLost(bool gone) noexcept {
  if (state_ != BusState::kDown) ++stats_.link_down_events;
  state_ = BusState::kDown;
  link_lost_seen_ = true;
  if (gone && fd_ >= 0) {
    ::close(fd_);  // unbound by the kernel: useless until re-opened
    fd_ = -1;
  }
}

void SocketCanTransport::Recover() noexcept {
  if (state_ == BusState::kBusOff || state_ == BusState::kDown) ++stats_.recoveries;
  state_ = BusState::kErrorActive;
  link_lost_seen_ = false;
}

void SocketCanTransport::CheckLink(std::int64_t now_ns) noexcept {
  next_link_check_ns_ = now_ns + kLinkCheckPeriodNs;
  if (fd_ < 0) {
    (void)Reopen();  // calls CheckLink() again once the socket exists
    return;
  }
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface_.c_str(), interface_.size() + 1);
  if (::ioctl(fd_, SIOCGIFFLAGS, &ifr) < 0) {
    if (IsGoneErrno(errno)) NoteLinkLost(true);
    return;
  }
  const bool up = (ifr.ifr_flags & IFF_UP) != 0;
  const int carrier = up ? ReadCarrier(interface_) : 0;
  const bool running = carrier < 0 ? (ifr.ifr_flags & IFF_RUNNING) != 0 : carrier == 1;
  if (!up) {
    NoteLinkLost(false);
  } else if (!running) {
    link_lost_seen_ = true;  // carrier off: what a real controller in bus-off looks like
  } else if (link_lost_seen_) {
    Recover();  // re-opened (down/up, restart, re-plug): the controller starts error-active
  }
}

void SocketCanTransport::MaybeCheckLink() noexcept {
  if (state_ != BusState::kBusOff && state_ != BusState::kDown) return;
  const std::int64_t now = MonotonicNowNs();
  if (now >= next_link_check_ns_) CheckLink(now);
}

SendStatus SocketCanTransport::Send(const CanFrame& frame) noexcept {
  if (frame.dlc > 8 || frame.error || (!frame.extended && frame.id > CAN_SFF_MASK) ||
      frame.id > CAN_EFF_MASK) {
    ++stats_.tx_errors;
    return SendStatus::kInvalidFrame;
  }
  MaybeCheckLink();
  if (fd_ < 0) {
    ++stats_.tx_errors;
    return SendStatus::kDown;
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
  const int err = n < 0 ? errno : 0;
  if (n < 0 && (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK)) {
    ++stats_.tx_queue_full;
    return state_ == BusState::kBusOff ? SendStatus::kBusOff : SendStatus::kQueueFull;
  }
  ++stats_.tx_errors;
  if (n < 0 && (err == ENETDOWN || IsGoneErrno(err))) {
    NoteLinkLost(IsGoneErrno(err));
    next_link_check_ns_ = 0;  // look at the interface at the next call
    return SendStatus::kDown;
  }
  return SendStatus::kError;
}

ReceiveStatus SocketCanTransport::ReadOne(CanFrame* frame, bool* again) noexcept {
  *again = false;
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
    const int err = errno;
    if (err == EAGAIN || err == EWOULDBLOCK) return ReceiveStatus::kTimeout;
    *again = true;
    if (err == EINTR) return ReceiveStatus::kTimeout;
    if (err == ENETDOWN || IsGoneErrno(err)) {  // the kernel's notice of ip link down / delete
      NoteLinkLost(IsGoneErrno(err));
      next_link_check_ns_ = 0;  // look at the interface right away (then every period)
      return ReceiveStatus::kTimeout;
    }
    *again = false;
    ++stats_.rx_errors;
    return ReceiveStatus::kError;
  }
  *again = true;
  if (n != static_cast<ssize_t>(sizeof raw) || raw.len > 8) {
    ++stats_.rx_invalid;  // e.g. a CAN FD frame on an FD-capable interface
    return ReceiveStatus::kTimeout;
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
    const BusState before = state_;
    ApplyErrorFrame(out, &stats_, &state_);
    if (state_ == BusState::kBusOff && before != BusState::kBusOff) {
      link_lost_seen_ = false;  // only a carrier loss seen from now on counts for recovery
      next_link_check_ns_ = 0;
    }
    return ReceiveStatus::kTimeout;
  }
  if (state_ == BusState::kBusOff || state_ == BusState::kDown) Recover();  // it receives again
  ++stats_.rx_frames;
  *frame = out;
  *again = false;
  return ReceiveStatus::kFrame;
}

ReceiveStatus SocketCanTransport::TryReceive(CanFrame* frame) noexcept {
  MaybeCheckLink();
  // Error and invalid frames are consumed on the way, at most 16 per call (they may flood).
  for (int i = 0; i < 16 && fd_ >= 0; ++i) {
    bool again = false;
    const ReceiveStatus r = ReadOne(frame, &again);
    if (!again) return r;
  }
  return ReceiveStatus::kTimeout;
}

ReceiveStatus SocketCanTransport::Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept {
  while (true) {
    MaybeCheckLink();
    const std::int64_t now = MonotonicNowNs();
    // Checked before every read: a flood of frames cannot hold the caller past its deadline.
    if (now >= deadline_ns) return ReceiveStatus::kTimeout;
    const bool checking = state_ == BusState::kBusOff || state_ == BusState::kDown;
    const std::int64_t wake =
        checking ? std::min(deadline_ns, std::max(now, next_link_check_ns_)) : deadline_ns;
    const std::int64_t wait = wake - now;
    timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    if (fd_ < 0) {  // interface gone: sleep to the next re-open attempt or the deadline
      (void)::ppoll(nullptr, 0, &ts, nullptr);
      continue;
    }
    bool again = false;
    const ReceiveStatus r = ReadOne(frame, &again);
    if (r != ReceiveStatus::kTimeout || again) {
      if (r != ReceiveStatus::kTimeout) return r;
      continue;
    }
    pollfd pfd{fd_, POLLIN, 0};  // nothing queued: wait for a frame, the deadline or a check
    if (::ppoll(&pfd, 1, &ts, nullptr) < 0 && errno != EINTR) {
      ++stats_.rx_errors;
      return ReceiveStatus::kError;
    }
  }
}

}  // namespace wheelleg::drivers
