#pragma once
/// @file socketcan.hpp
/// Linux SocketCAN transport (raw CAN socket), following the kernel's can.rst and
/// shared/reference/motor-can-protocols.md section 5:
///
/// - one raw socket bound to one interface; one exact filter per expected feedback ID
///   (mask CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK), or receive-all when none is given;
/// - error frames subscribed: TX timeout, controller, ACK, bus-off, restarted;
/// - non-blocking descriptor; Receive() waits with ppoll() to an absolute CLOCK_MONOTONIC
///   deadline; recvmsg() with SO_TIMESTAMPNS (kernel receive time) and SO_RXQ_OVFL (socket
///   drop counter, reported as rx_overflow_drops; the kernel attaches the counter to the next
///   frame it queues, so drops become visible with the first frame after them);
/// - ENOBUFS / EAGAIN on write are counted and returned as kQueueFull, never retried in a loop;
///   ENETDOWN / ENODEV as kDown.
///
/// Bus-off and link recovery (docs/drivers.md "Bus-off and recovery"). The transport reports
/// BusState::kBusOff on CAN_ERR_BUSOFF, but Send() keeps writing: the kernel drops frames while
/// the controller is off, and a bus of motors that only answer commands would otherwise stay
/// mute forever. It returns to kErrorActive on every path the kernel offers:
/// - CAN_ERR_RESTARTED (restart-ms or `ip link set canX type can restart`);
/// - a controller error frame with CAN_ERR_CRTL_ACTIVE;
/// - any received data frame (only a running controller receives);
/// - the interface state: while bus-off or down, Send()/Receive() read IFF_UP (SIOCGIFFLAGS)
///   and the carrier (/sys/class/net/IF/carrier; IFF_RUNNING without sysfs), at most every
///   kLinkCheckPeriodNs; after the link was seen down or without carrier (ENETDOWN from the
///   socket, `ip link set canX down`, a controller in bus-off), up with carrier again means
///   the controller was restarted or re-opened, which puts it in error-active (`ip link
///   down/up` sends no error frame).
/// Interface deleted and re-created (USB adapter re-plug): the socket reports ENODEV / ENXIO;
/// the transport closes it (state kDown) and re-opens the same interface name with the same
/// options at most every kLinkCheckPeriodNs, from inside Send()/Receive(), until it exists
/// again (counted in reopen_events). Reopen() does the same on demand.
///
/// Thread rules: a SocketCanTransport has no internal locking. One thread owns it: Send(),
/// Receive(), Reopen(), stats(), bus_state() and fd() must all be called from that thread (or
/// be externally serialised, e.g. a mutex the caller holds); the owner is usually the bus's
/// real-time thread, which also owns the MotorBus on top. Open() and the destructor must not
/// overlap any other call. Separate transports (even on the same interface) are independent
/// sockets and may be used from separate threads. stats() returns a reference to live
/// counters: copy it on the owning thread before handing it to another.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "wheelleg/drivers/can_transport.hpp"

namespace wheelleg::drivers {

/// Opening failed; `error_number` is the errno of the failing call (EAFNOSUPPORT: the kernel
/// has no CAN support; ENODEV: no such interface).
class SocketCanError : public std::runtime_error {
 public:
  SocketCanError(const std::string& message, int error_number)
      : std::runtime_error(message), error_number_(error_number) {}
  [[nodiscard]] int error_number() const noexcept { return error_number_; }

 private:
  int error_number_;
};

struct SocketCanOptions {
  /// Exact standard IDs (at most SocketCanTransport::kMaxFilters); empty = receive everything.
  std::vector<std::uint32_t> filter_ids;
  std::uint32_t error_mask = can_error::kSubscribedMask;
  bool receive_own_frames = false;  ///< CAN_RAW_RECV_OWN_MSGS (tests)
  int receive_buffer_bytes = 0;     ///< SO_RCVBUF if > 0
};

class SocketCanTransport final : public CanTransport {
 public:
  static constexpr std::size_t kMaxFilters = 64;
  /// While bus-off or down, the interface flags are read (and a gone interface re-opened) at
  /// most this often.
  static constexpr std::int64_t kLinkCheckPeriodNs = 10'000'000;

  /// Opens and binds; throws SocketCanError naming the interface and the failing call.
  static std::unique_ptr<SocketCanTransport> Open(const std::string& interface,
                                                  const SocketCanOptions& options = {});
  ~SocketCanTransport() override;

  SendStatus Send(const CanFrame& frame) noexcept override;
  ReceiveStatus Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept override;
  ReceiveStatus TryReceive(CanFrame* frame) noexcept override;
  [[nodiscard]] std::int64_t NowNs() const noexcept override { return MonotonicNowNs(); }
  [[nodiscard]] const TransportStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] BusState bus_state() const noexcept override { return state_; }
  [[nodiscard]] std::string_view name() const noexcept override { return interface_; }
  /// The socket (-1 while the interface is gone and not yet re-opened).
  [[nodiscard]] int fd() const noexcept { return fd_; }
  /// Closes the socket and opens a new one on the same interface name with the same options
  /// (filters, error mask, timestamps). No allocation, no exception; false (socket closed,
  /// state kDown) if the interface does not exist. The kernel's drop counter restarts.
  bool Reopen() noexcept;

  /// Quick check whether this kernel can open a CAN socket at all ("" if yes, else the reason).
  [[nodiscard]] static std::string ProbeSupport();

 private:
  SocketCanTransport(int fd, std::string interface, SocketCanOptions options);
  void NoteLinkLost(bool gone) noexcept;
  void CheckLink(std::int64_t now_ns) noexcept;
  void MaybeCheckLink() noexcept;
  void Recover() noexcept;
  /// One recvmsg (MSG_DONTWAIT): kFrame, kTimeout (EAGAIN or a consumed error/invalid frame:
  /// *again = true) or kError; link errors are noted.
  ReceiveStatus ReadOne(CanFrame* frame, bool* again) noexcept;

  int fd_;
  std::string interface_;
  SocketCanOptions options_;
  TransportStats stats_;
  BusState state_ = BusState::kErrorActive;
  std::uint32_t last_drop_count_ = 0;
  bool link_lost_seen_ = false;  // ENETDOWN / !IFF_UP / !IFF_RUNNING seen since the last recovery
  std::int64_t next_link_check_ns_ = 0;
};

}  // namespace wheelleg::drivers
