#pragma once
/// @file virtual_bus.hpp
/// A deterministic in-process CAN bus for tests and the simulator.
///
/// Discrete-event model: every bus has its own time `now_ns()`, which only moves when a port
/// waits (Receive to a deadline) or AdvanceTo() is called. A sent frame occupies the wire for
/// its nominal bit time (FrameBitsNominal / bitrate), after any frame already on the wire, and
/// is then delivered to every other node (CAN broadcast; the sender does not receive its own
/// frame, as a SocketCAN socket with default options). Nodes are ports (CanTransport endpoints
/// with exact-ID filters and a bounded RX queue) and emulated devices (VirtualBusNode).
///
/// Faults, all deterministic (fixed-seed generator): random loss, corruption and reordering
/// with given probabilities, extra latency, targeted drops/corruption of the next N frames of
/// an ID, and bus-off (ports receive a CAN_ERR_BUSOFF error frame and sends fail until
/// SetBusOff(false), which delivers CAN_ERR_RESTARTED).
///
/// Capacity is fixed at construction; after that nothing allocates. Not thread-safe: one
/// thread drives one bus (the simulator steps it from the control thread).

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "wheelleg/drivers/can_transport.hpp"

namespace wheelleg::drivers {

class VirtualBus;

/// Something attached to a virtual bus that reacts to frames and/or time (a motor emulator).
class VirtualBusNode {
 public:
  virtual ~VirtualBusNode() = default;
  /// A frame from another node reached this node at `now_ns`.
  virtual void OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept = 0;
  /// Next time this node wants OnWake() (INT64_MAX: never).
  [[nodiscard]] virtual std::int64_t NextWakeNs() const noexcept { return INT64_MAX; }
  virtual void OnWake(std::int64_t /*now_ns*/) noexcept {}
};

/// Random faults applied to every frame on the wire (probabilities 0..1).
struct VirtualBusFaults {
  double drop_probability = 0.0;
  double corrupt_probability = 0.0;   ///< truncates the DLC by one (a wrong-length frame)
  double reorder_probability = 0.0;   ///< the frame overtakes the one queued before it
  std::int64_t extra_latency_ns = 0;  ///< added to every delivery
};

/// Counters of the wire itself.
struct VirtualBusStats {
  std::uint64_t frames_on_wire = 0;
  std::uint64_t dropped = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t reordered = 0;
  std::uint64_t rejected_bus_off = 0;
  std::uint64_t rejected_queue_full = 0;
  std::int64_t busy_ns = 0;  ///< total wire time used (bus load = busy_ns / elapsed)
};

/// A port on a virtual bus: the CanTransport the driver code uses.
class VirtualCanPort final : public CanTransport, public VirtualBusNode {
 public:
  /// Accept only these IDs (empty: all). At most kMaxFilters.
  static constexpr std::size_t kMaxFilters = 64;
  static constexpr std::size_t kRxCapacity = 256;

  SendStatus Send(const CanFrame& frame) noexcept override;
  ReceiveStatus Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept override;
  ReceiveStatus TryReceive(CanFrame* frame) noexcept override;
  [[nodiscard]] std::int64_t NowNs() const noexcept override;
  [[nodiscard]] const TransportStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] BusState bus_state() const noexcept override { return state_; }
  [[nodiscard]] std::string_view name() const noexcept override { return name_; }

  void OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept override;

  /// Replaces the filter list (configuration time).
  void SetFilters(const std::vector<std::uint32_t>& ids);
  /// Frames waiting in the RX queue.
  [[nodiscard]] std::size_t rx_pending() const noexcept { return rx_count_; }

 private:
  friend class VirtualBus;
  VirtualCanPort(VirtualBus* bus, std::string name);
  [[nodiscard]] bool Accepts(std::uint32_t id) const noexcept;

  VirtualBus* bus_;
  std::string name_;
  std::array<std::uint32_t, kMaxFilters> filters_{};
  std::size_t filter_count_ = 0;
  std::array<CanFrame, kRxCapacity> rx_{};
  std::size_t rx_head_ = 0;
  std::size_t rx_count_ = 0;
  TransportStats stats_;
  BusState state_ = BusState::kErrorActive;
};

class VirtualBus {
 public:
  static constexpr std::size_t kWireCapacity = 512;

  /// `seed` drives the fault generator.
  VirtualBus(std::string name, double bitrate_bps, std::uint64_t seed = 1);
  VirtualBus(const VirtualBus&) = delete;
  VirtualBus& operator=(const VirtualBus&) = delete;

  /// Creates a port owned by the bus (configuration time).
  VirtualCanPort& AddPort(const std::string& port_name);
  /// Attaches an emulator (not owned; must outlive the bus or be detached first).
  void Attach(VirtualBusNode* node);
  void Detach(VirtualBusNode* node);

  /// Puts a frame on the wire from `sender` (nullptr: an anonymous node). Used by ports and
  /// emulators.
  SendStatus Transmit(const CanFrame& frame, const VirtualBusNode* sender) noexcept;
  /// Processes every event up to `t_ns` and sets now = t_ns (never moves backwards).
  void AdvanceTo(std::int64_t t_ns) noexcept;
  /// Processes the single earliest event at or before `t_ns`; false if there is none.
  bool StepUntil(std::int64_t t_ns) noexcept;

  [[nodiscard]] std::int64_t now_ns() const noexcept { return now_ns_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] double bitrate_bps() const noexcept { return bitrate_bps_; }
  [[nodiscard]] const VirtualBusStats& stats() const noexcept { return stats_; }

  // Fault injection.
  void SetFaults(const VirtualBusFaults& faults) noexcept { faults_ = faults; }
  /// Drops the next `count` frames with identifier `id`.
  void DropNext(std::uint32_t id, int count) noexcept;
  /// Corrupts (DLC - 1) the next `count` frames with identifier `id`.
  void CorruptNext(std::uint32_t id, int count) noexcept;
  /// Enters (true) or leaves (false) bus-off; ports get the matching error frame.
  void SetBusOff(bool bus_off) noexcept;
  [[nodiscard]] bool bus_off() const noexcept { return bus_off_; }
  /// Delivers an arbitrary error frame (CAN_ERR_* class bits in `error_class`) to all ports.
  void InjectErrorFrame(std::uint32_t error_class, std::uint8_t controller_detail = 0) noexcept;

 private:
  struct Pending {
    CanFrame frame;
    std::int64_t deliver_ns = 0;
    const VirtualBusNode* sender = nullptr;
    std::uint64_t seq = 0;
  };
  struct Targeted {
    std::uint32_t id = 0;
    int drop = 0;
    int corrupt = 0;
  };
  bool Chance(double p) noexcept;
  void Deliver(const Pending& p) noexcept;

  std::string name_;
  double bitrate_bps_;
  std::mt19937_64 rng_;
  std::vector<std::unique_ptr<VirtualCanPort>> ports_;
  std::vector<VirtualBusNode*> nodes_;  // ports and emulators
  std::array<Pending, kWireCapacity> wire_{};
  std::size_t wire_count_ = 0;
  std::array<Targeted, 16> targeted_{};
  std::int64_t now_ns_ = 0;
  std::int64_t wire_free_ns_ = 0;
  std::uint64_t seq_ = 0;
  bool bus_off_ = false;
  VirtualBusFaults faults_;
  VirtualBusStats stats_;
};

/// Several named buses with one time base (the simulator's CAN network).
class VirtualCanNetwork {
 public:
  VirtualBus& AddBus(const std::string& name, double bitrate_bps, std::uint64_t seed = 1);
  [[nodiscard]] VirtualBus* Find(const std::string& name) noexcept;
  /// Advances every bus to `t_ns`.
  void AdvanceTo(std::int64_t t_ns) noexcept;
  [[nodiscard]] std::size_t size() const noexcept { return buses_.size(); }
  [[nodiscard]] VirtualBus& bus(std::size_t i) noexcept { return *buses_[i]; }

 private:
  std::vector<std::unique_ptr<VirtualBus>> buses_;
};

}  // namespace wheelleg::drivers
