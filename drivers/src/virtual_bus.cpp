#include "wheelleg/drivers/virtual_bus.hpp"

#include <algorithm>
#include <stdexcept>

namespace wheelleg::drivers {

// ------------------------------------------------------------------------------ port --

VirtualCanPort::VirtualCanPort(VirtualBus* bus, std::string name)
    : bus_(bus), name_(std::move(name)) {}

void VirtualCanPort::SetFilters(const std::vector<std::uint32_t>& ids) {
  if (ids.size() > kMaxFilters) throw std::invalid_argument("VirtualCanPort: too many filters");
  filter_count_ = ids.size();
  std::copy(ids.begin(), ids.end(), filters_.begin());
}

bool VirtualCanPort::Accepts(std::uint32_t id) const noexcept {
  if (filter_count_ == 0) return true;
  for (std::size_t i = 0; i < filter_count_; ++i) {
    if (filters_[i] == id) return true;
  }
  return false;
}

void VirtualCanPort::OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept {
  if (frame.error) {
    ApplyErrorFrame(frame, &stats_, &state_);
    return;
  }
  if (frame.extended || !Accepts(frame.id)) return;
  if (state_ == BusState::kBusOff || state_ == BusState::kDown) {
    state_ = BusState::kErrorActive;  // only a running controller receives
    ++stats_.recoveries;
  }
  if (rx_count_ == kRxCapacity) {
    ++stats_.rx_overflow_drops;
    return;
  }
  CanFrame& slot = rx_[(rx_head_ + rx_count_) % kRxCapacity];
  slot = frame;
  slot.timestamp_ns = now_ns;
  ++rx_count_;
}

SendStatus VirtualCanPort::Send(const CanFrame& frame) noexcept {
  const SendStatus status = bus_->Transmit(frame, this);
  switch (status) {
    case SendStatus::kOk:
      ++stats_.tx_frames;
      break;
    case SendStatus::kQueueFull:
      ++stats_.tx_queue_full;
      break;
    default:
      ++stats_.tx_errors;
      break;
  }
  return status;
}

ReceiveStatus VirtualCanPort::Receive(std::int64_t deadline_ns, CanFrame* frame) noexcept {
  if (bus_->now_ns() >= deadline_ns) return ReceiveStatus::kTimeout;
  while (rx_count_ == 0) {
    if (!bus_->StepUntil(deadline_ns)) {
      bus_->AdvanceTo(deadline_ns);
      if (rx_count_ == 0) return ReceiveStatus::kTimeout;
    }
  }
  *frame = rx_[rx_head_];
  rx_head_ = (rx_head_ + 1) % kRxCapacity;
  --rx_count_;
  ++stats_.rx_frames;
  return ReceiveStatus::kFrame;
}

ReceiveStatus VirtualCanPort::TryReceive(CanFrame* frame) noexcept {
  bus_->AdvanceTo(bus_->now_ns());  // deliver what is due now; time does not move
  if (rx_count_ == 0) return ReceiveStatus::kTimeout;
  *frame = rx_[rx_head_];
  rx_head_ = (rx_head_ + 1) % kRxCapacity;
  --rx_count_;
  ++stats_.rx_frames;
  return ReceiveStatus::kFrame;
}

std::int64_t VirtualCanPort::NowNs() const noexcept { return bus_->now_ns(); }

// ------------------------------------------------------------------------------- bus --

VirtualBus::VirtualBus(std::string name, double bitrate_bps, std::uint64_t seed)
    : name_(std::move(name)), bitrate_bps_(bitrate_bps), rng_(seed) {
  if (!(bitrate_bps > 0.0)) throw std::invalid_argument("VirtualBus: bitrate must be > 0");
  nodes_.reserve(32);
}

VirtualCanPort& VirtualBus::AddPort(const std::string& port_name) {
  ports_.push_back(std::unique_ptr<VirtualCanPort>(new VirtualCanPort(this, port_name)));
  nodes_.push_back(ports_.back().get());
  return *ports_.back();
}

void VirtualBus::Attach(VirtualBusNode* node) { nodes_.push_back(node); }

void VirtualBus::Detach(VirtualBusNode* node) {
  nodes_.erase(std::remove(nodes_.begin(), nodes_.end(), node), nodes_.end());
}

bool VirtualBus::Chance(double p) noexcept {
  if (p <= 0.0) return false;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < p;
}

SendStatus VirtualBus::Transmit(const CanFrame& frame, const VirtualBusNode* sender) noexcept {
  if (frame.dlc > 8 || (!frame.extended && frame.id > 0x7FF) || frame.id > 0x1FFFFFFF) {
    return SendStatus::kInvalidFrame;
  }
  if (bus_off_) {
    ++stats_.rejected_bus_off;
    return SendStatus::kBusOff;
  }
  if (wire_count_ == kWireCapacity) {
    ++stats_.rejected_queue_full;
    return SendStatus::kQueueFull;
  }
  const auto wire_ns = static_cast<std::int64_t>(FrameBitsNominal(frame.dlc) * 1e9 / bitrate_bps_);
  const std::int64_t start = std::max(now_ns_, wire_free_ns_);
  wire_free_ns_ = start + wire_ns;
  stats_.busy_ns += wire_ns;
  ++stats_.frames_on_wire;

  Pending p;
  p.frame = frame;
  p.frame.timestamp_ns = 0;
  p.deliver_ns = wire_free_ns_ + faults_.extra_latency_ns;
  p.sender = sender;
  p.seq = seq_++;

  bool drop = Chance(faults_.drop_probability);
  bool corrupt = Chance(faults_.corrupt_probability);
  for (auto& t : targeted_) {
    if (t.id != frame.id || (t.drop == 0 && t.corrupt == 0)) continue;
    if (t.drop > 0) {
      --t.drop;
      drop = true;
    } else if (t.corrupt > 0) {
      --t.corrupt;
      corrupt = true;
    }
    break;
  }
  if (drop) {
    ++stats_.dropped;
    return SendStatus::kOk;  // the sender cannot tell: the frame is lost on the way
  }
  if (corrupt && p.frame.dlc > 0) {
    --p.frame.dlc;
    ++stats_.corrupted;
  }
  if (wire_count_ > 0 && Chance(faults_.reorder_probability)) {
    // Overtake the most recently queued frame: deliver just before it.
    Pending& prev = wire_[wire_count_ - 1];
    std::swap(p.deliver_ns, prev.deliver_ns);
    std::swap(p.seq, prev.seq);
    ++stats_.reordered;
  }
  wire_[wire_count_++] = p;
  return SendStatus::kOk;
}

void VirtualBus::Deliver(const Pending& p) noexcept {
  for (VirtualBusNode* node : nodes_) {
    if (node != p.sender) node->OnFrame(p.frame, now_ns_);
  }
}

bool VirtualBus::StepUntil(std::int64_t t_ns) noexcept {
  // Earliest of: a frame delivery, a node wake-up.
  std::size_t best = wire_count_;
  for (std::size_t i = 0; i < wire_count_; ++i) {
    if (best == wire_count_ || wire_[i].deliver_ns < wire_[best].deliver_ns ||
        (wire_[i].deliver_ns == wire_[best].deliver_ns && wire_[i].seq < wire_[best].seq)) {
      best = i;
    }
  }
  VirtualBusNode* wake_node = nullptr;
  std::int64_t wake_ns = INT64_MAX;
  for (VirtualBusNode* node : nodes_) {
    const std::int64_t w = node->NextWakeNs();
    if (w < wake_ns) {
      wake_ns = w;
      wake_node = node;
    }
  }
  const std::int64_t frame_ns = best < wire_count_ ? wire_[best].deliver_ns : INT64_MAX;
  if (frame_ns <= wake_ns && frame_ns <= t_ns && best < wire_count_) {
    const Pending p = wire_[best];
    for (std::size_t i = best + 1; i < wire_count_; ++i) wire_[i - 1] = wire_[i];
    --wire_count_;
    now_ns_ = std::max(now_ns_, p.deliver_ns);
    Deliver(p);
    return true;
  }
  if (wake_node != nullptr && wake_ns <= t_ns) {
    now_ns_ = std::max(now_ns_, wake_ns);
    wake_node->OnWake(now_ns_);
    return true;
  }
  return false;
}

void VirtualBus::AdvanceTo(std::int64_t t_ns) noexcept {
  while (StepUntil(t_ns)) {
  }
  now_ns_ = std::max(now_ns_, t_ns);
}

void VirtualBus::DropNext(std::uint32_t id, int count) noexcept {
  for (auto& t : targeted_) {
    if (t.id == id || (t.drop == 0 && t.corrupt == 0)) {
      t.id = id;
      t.drop += count;
      return;
    }
  }
}

void VirtualBus::CorruptNext(std::uint32_t id, int count) noexcept {
  for (auto& t : targeted_) {
    if (t.id == id || (t.drop == 0 && t.corrupt == 0)) {
      t.id = id;
      t.corrupt += count;
      return;
    }
  }
}

void VirtualBus::InjectErrorFrame(std::uint32_t error_class,
                                  std::uint8_t controller_detail) noexcept {
  CanFrame f;
  f.error = true;
  f.id = error_class;
  f.dlc = 8;
  f.data[1] = controller_detail;
  for (VirtualBusNode* node : nodes_) node->OnFrame(f, now_ns_);
}

void VirtualBus::SetBusOff(bool bus_off) noexcept {
  if (bus_off == bus_off_) return;
  bus_off_ = bus_off;
  if (bus_off) wire_count_ = 0;  // frames in flight are lost
  InjectErrorFrame(bus_off ? can_error::kBusOff : can_error::kRestarted);
}

// --------------------------------------------------------------------------- network --

VirtualBus& VirtualCanNetwork::AddBus(const std::string& name, double bitrate_bps,
                                      std::uint64_t seed) {
  if (Find(name) != nullptr)
    throw std::invalid_argument("VirtualCanNetwork: duplicate bus " + name);
  buses_.push_back(std::make_unique<VirtualBus>(name, bitrate_bps, seed));
  return *buses_.back();
}

VirtualBus* VirtualCanNetwork::Find(const std::string& name) noexcept {
  for (auto& b : buses_) {
    if (b->name() == name) return b.get();
  }
  return nullptr;
}

void VirtualCanNetwork::AdvanceTo(std::int64_t t_ns) noexcept {
  for (auto& b : buses_) b->AdvanceTo(t_ns);
}

}  // namespace wheelleg::drivers
