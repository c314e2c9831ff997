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
/// Bus-off: the controller stops sending and receiving. The transport reports
/// BusState::kBusOff (from CAN_ERR_BUSOFF) and Send() returns kBusOff without writing. Recovery
/// is the interface's job, not the driver's: configure automatic restart with
/// `ip link set canX type can restart-ms 100`, or restart by hand with
/// `ip link set canX type can restart`. The kernel then sends CAN_ERR_RESTARTED, which returns
/// the state to kErrorActive (a received data frame does too, since only a running controller
/// receives). docs/drivers.md has the full bring-up.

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
  std::vector<std::uint32_t> filter_ids;  ///< exact standard IDs; empty = receive everything
  std::uint32_t error_mask = can_error::kSubscribedMask;
  bool receive_own_frames = false;  ///< CAN_RAW_RECV_OWN_MSGS (tests)
  int receive_buffer_bytes = 0;     ///< SO_RCVBUF if > 0
};

class SocketCanTransport final : public CanTransport {
 public:
  /// Opens and binds; throws SocketCanError naming the interface and the failing call.
  static std::unique_ptr<SocketCanTransport> Open(const std::string& interface,
                                                  const SocketCanOptions& options = {});
  ~SocketCanTransport() override;

  SendStatus Send(const CanFrame& frame) noexcept override;
  ReceiveStatus Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept override;
  [[nodiscard]] std::int64_t NowNs() const noexcept override { return MonotonicNowNs(); }
  [[nodiscard]] const TransportStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] BusState bus_state() const noexcept override { return state_; }
  [[nodiscard]] std::string_view name() const noexcept override { return interface_; }
  [[nodiscard]] int fd() const noexcept { return fd_; }

  /// Quick check whether this kernel can open a CAN socket at all ("" if yes, else the reason).
  [[nodiscard]] static std::string ProbeSupport();

 private:
  SocketCanTransport(int fd, std::string interface);
  int fd_;
  std::string interface_;
  TransportStats stats_;
  BusState state_ = BusState::kErrorActive;
  std::uint32_t last_drop_count_ = 0;
};

}  // namespace wheelleg::drivers
