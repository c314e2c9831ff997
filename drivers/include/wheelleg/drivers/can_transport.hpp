#pragma once
/// @file can_transport.hpp
/// A classic CAN 2.0 frame and the transport interface every bus implementation provides
/// (SocketCAN in socketcan.hpp, the in-process virtual bus in virtual_bus.hpp).
///
/// Real-time contract: Send() and Receive() allocate nothing, take no lock, throw nothing and
/// never block past the caller's deadline; Receive() returns kTimeout once the deadline has
/// passed even while frames keep arriving (a flood cannot hold the caller). Error frames
/// (CAN_ERR_FLAG) are consumed by the transport itself: they update TransportStats and bus_state()
/// and are not returned as data.

#include <array>
#include <cstdint>
#include <string_view>

namespace wheelleg::drivers {

/// One classic CAN frame (DLC 0..8).
struct CanFrame {
  std::uint32_t id = 0;   ///< 11-bit (standard) or 29-bit (extended) identifier
  bool extended = false;  ///< 29-bit identifier
  bool remote = false;    ///< remote transmission request
  bool error = false;     ///< error frame: `id` holds the CAN_ERR_* class bits
  std::uint8_t dlc = 0;   ///< number of valid data bytes, 0..8
  std::array<std::uint8_t, 8> data{};
  /// Receive time in ns: SocketCAN = kernel timestamp (SO_TIMESTAMPNS, CLOCK_REALTIME);
  /// virtual bus = bus time (same clock as CanTransport::NowNs()). 0 for frames to send.
  std::int64_t timestamp_ns = 0;
};

/// Linux <linux/can/error.h> error classes (CAN id bits of an error frame) and controller
/// detail bits (data[1]), restated here so the pure code does not need Linux headers.
namespace can_error {
inline constexpr std::uint32_t kTxTimeout = 0x001;
inline constexpr std::uint32_t kLostArbitration = 0x002;
inline constexpr std::uint32_t kController = 0x004;
inline constexpr std::uint32_t kProtocol = 0x008;
inline constexpr std::uint32_t kTransceiver = 0x010;
inline constexpr std::uint32_t kAck = 0x020;
inline constexpr std::uint32_t kBusOff = 0x040;
inline constexpr std::uint32_t kBusError = 0x080;
inline constexpr std::uint32_t kRestarted = 0x100;
/// The classes a controller subscribes to (bus-error/protocol frames may flood: left out).
inline constexpr std::uint32_t kSubscribedMask =
    kTxTimeout | kController | kAck | kBusOff | kRestarted;
inline constexpr std::uint8_t kCtrlRxOverflow = 0x01;
inline constexpr std::uint8_t kCtrlTxOverflow = 0x02;
inline constexpr std::uint8_t kCtrlRxWarning = 0x04;
inline constexpr std::uint8_t kCtrlTxWarning = 0x08;
inline constexpr std::uint8_t kCtrlRxPassive = 0x10;
inline constexpr std::uint8_t kCtrlTxPassive = 0x20;
inline constexpr std::uint8_t kCtrlActive = 0x40;  ///< CAN_ERR_CRTL_ACTIVE: back to error-active
}  // namespace can_error

enum class [[nodiscard]] SendStatus{
    kOk,
    kQueueFull,     ///< ENOBUFS / EAGAIN: TX queue full (counted, never retried in a loop)
    kBusOff,        ///< controller is bus-off
    kDown,          ///< interface down or gone (ENETDOWN / ENODEV)
    kInvalidFrame,  ///< DLC > 8 or identifier out of range
    kError,         ///< any other write error (counted)
};

enum class [[nodiscard]] ReceiveStatus{
    kFrame,    ///< a data frame was written to *frame
    kTimeout,  ///< deadline reached, no frame
    kError,    ///< read error (counted); the caller should end the cycle
};

/// Controller state as far as error frames and the interface flags tell it.
/// kDown: the interface is down (ENETDOWN, IFF_UP clear) or gone (deleted, adapter unplugged).
enum class BusState { kErrorActive, kErrorWarning, kErrorPassive, kBusOff, kDown };

[[nodiscard]] std::string_view ToString(BusState v) noexcept;

/// Counters since the transport was opened.
struct TransportStats {
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_queue_full = 0;      ///< ENOBUFS + EAGAIN on write
  std::uint64_t tx_errors = 0;          ///< other write failures (incl. bus-off, down)
  std::uint64_t rx_frames = 0;          ///< data frames delivered
  std::uint64_t rx_overflow_drops = 0;  ///< frames lost to RX queue overflow (SO_RXQ_OVFL)
  std::uint64_t rx_invalid = 0;         ///< short reads, bad DLC
  std::uint64_t rx_errors = 0;          ///< read failures
  std::uint64_t error_frames = 0;       ///< all error frames received
  std::uint64_t tx_timeouts = 0;
  std::uint64_t ack_errors = 0;
  std::uint64_t controller_errors = 0;  ///< CAN_ERR_CRTL frames (warning/passive/overflow)
  std::uint64_t controller_overflows = 0;
  std::uint64_t bus_off_events = 0;
  std::uint64_t restarted_events = 0;
  std::uint64_t link_down_events = 0;  ///< interface seen down or gone (not an error frame)
  std::uint64_t reopen_events = 0;     ///< socket re-opened on a re-created interface
  std::uint64_t recoveries = 0;        ///< kBusOff/kDown -> kErrorActive, by any path
};

/// Updates stats and state from one error frame. Pure; shared by every transport.
/// CAN_ERR_BUSOFF -> kBusOff; CAN_ERR_RESTARTED or a controller frame with CAN_ERR_CRTL_ACTIVE
/// -> kErrorActive (from any state); controller passive/warning bits -> kErrorPassive /
/// kErrorWarning unless bus-off or down.
void ApplyErrorFrame(const CanFrame& frame, TransportStats* stats, BusState* state) noexcept;

/// Bits on the wire of a classic data frame with an 11-bit ID and `dlc` bytes, including the
/// 3-bit interframe space: 47 + 8*dlc without stuffing; worst-case stuffing adds
/// floor((34 + 8*dlc - 1) / 4) bits (8 bytes: 111 nominal, 135 worst case; reference 5.9).
[[nodiscard]] int FrameBitsNominal(int dlc) noexcept;
[[nodiscard]] int FrameBitsWorstCase(int dlc) noexcept;

/// CLOCK_MONOTONIC in ns.
[[nodiscard]] std::int64_t MonotonicNowNs() noexcept;

/// A CAN bus endpoint.
class CanTransport {
 public:
  virtual ~CanTransport() = default;
  CanTransport() = default;
  CanTransport(const CanTransport&) = delete;
  CanTransport& operator=(const CanTransport&) = delete;

  /// Queues one frame for transmission; never blocks, never retries. The transport never
  /// refuses a valid frame because of its own belief about the bus (a bus-off it was told about
  /// may have ended without a word): the kernel / wire decides.
  virtual SendStatus Send(const CanFrame& frame) noexcept = 0;
  /// Returns the next accepted data frame, waiting at most until `deadline_ns` (NowNs() clock);
  /// at or after the deadline it returns kTimeout without reading.
  /// Error frames met on the way are applied to stats()/bus_state() and skipped.
  virtual ReceiveStatus Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept = 0;
  /// One frame that has already arrived, without waiting and whatever the time: kTimeout if
  /// none is queued. Error frames met on the way are applied and skipped (at most a bounded
  /// number per call). For a caller that is late and drains a bounded amount (MotorBus).
  virtual ReceiveStatus TryReceive(CanFrame* frame) noexcept = 0;
  /// This transport's clock (CLOCK_MONOTONIC for SocketCAN, bus time for the virtual bus).
  [[nodiscard]] virtual std::int64_t NowNs() const noexcept = 0;
  [[nodiscard]] virtual const TransportStats& stats() const noexcept = 0;
  [[nodiscard]] virtual BusState bus_state() const noexcept = 0;
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
};

}  // namespace wheelleg::drivers
