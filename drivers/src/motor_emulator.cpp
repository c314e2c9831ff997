#include "wheelleg/drivers/motor_emulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "wheelleg/drivers/dji_codec.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

namespace wheelleg::drivers {
namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// DJI D6 is an int8 (reference 2.2).
std::uint8_t TemperatureByte(double c) noexcept {
  return static_cast<std::uint8_t>(
      static_cast<std::int8_t>(std::clamp(std::lround(c), -128L, 127L)));
}
}  // namespace

// -------------------------------------------------------------------------- base --

MotorEmulator::MotorEmulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options)
    : bus_(bus), config_(std::move(config)), options_(options) {
  bus_->Attach(this);
}

MotorEmulator::~MotorEmulator() { bus_->Detach(this); }

void MotorEmulator::Reply(const CanFrame& frame, std::int64_t now_ns) noexcept {
  if (silent_ || queue_count_ == queue_.size()) return;
  queue_[queue_count_++] = {frame, now_ns + options_.reply_latency_ns};
}

std::int64_t MotorEmulator::NextWakeNs() const noexcept {
  std::int64_t t = NextTimerNs();
  for (std::size_t i = 0; i < queue_count_; ++i) t = std::min(t, queue_[i].at_ns);
  return t;
}

void MotorEmulator::OnWake(std::int64_t now_ns) noexcept {
  // Due replies go on the wire in queue order.
  std::size_t kept = 0;
  for (std::size_t i = 0; i < queue_count_; ++i) {
    if (queue_[i].at_ns <= now_ns) {
      (void)bus_->Transmit(queue_[i].frame, this);
    } else {
      queue_[kept++] = queue_[i];
    }
  }
  queue_count_ = kept;
  if (NextTimerNs() <= now_ns) OnTimer(now_ns);
}

// --------------------------------------------------------------------------- DM --

DmMotorEmulator::DmMotorEmulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options)
    : MotorEmulator(bus, std::move(config), options) {
  registers_ = options_.override_limits ? options_.register_limits : config_.dm_limits;
}

void DmMotorEmulator::InjectStatus(DmStatus status) noexcept { status_ = status; }

double DmMotorEmulator::applied_torque_nm() const noexcept {
  if (status_ != DmStatus::kEnabled) return 0.0;
  const DmMitCommand& c = last_command_;
  const double p = position_rad_ - zero_rad_;
  const double t = c.kp_nm_per_rad * (c.position_rad - p) +
                   c.kd_nms_per_rad * (c.velocity_radps - velocity_radps_) + c.torque_nm;
  return std::clamp(t, -registers_.torque_max_nm, registers_.torque_max_nm);
}

void DmMotorEmulator::SendState(std::int64_t now_ns) noexcept {
  // The firmware reports the multi-turn position wrapped into [-PMAX, PMAX).
  const double pmax = registers_.position_max_rad;
  const double p = position_rad_ - zero_rad_;
  const double wrapped = p - 2.0 * pmax * std::floor((p + pmax) / (2.0 * pmax));
  CanFrame f;
  (void)EncodeDmFeedback(config_.feedback_id, config_.command_id, status_, registers_, wrapped,
                         velocity_radps_, applied_torque_nm(), options_.temperature_c,
                         options_.temperature_c + 2.0, &f);
  Reply(f, now_ns);
}

void DmMotorEmulator::HandleRegister(const CanFrame& frame, std::int64_t now_ns) noexcept {
  const std::uint8_t op = frame.data[2];
  if (op == 0xCC) return SendState(now_ns);
  if (op != 0x33 && op != 0x55) return;  // save (0xAA): no state reply modelled
  const std::uint8_t rid = frame.data[3];
  std::uint32_t raw = 0;
  for (int i = 0; i < 4; ++i) raw |= static_cast<std::uint32_t>(frame.data[4 + i]) << (8 * i);
  float as_float = 0.0F;
  std::memcpy(&as_float, &raw, sizeof as_float);
  double* float_reg = nullptr;
  std::uint32_t* int_reg = nullptr;
  switch (static_cast<DmRegister>(rid)) {
    case DmRegister::kPositionMax:
      float_reg = &registers_.position_max_rad;
      break;
    case DmRegister::kVelocityMax:
      float_reg = &registers_.velocity_max_radps;
      break;
    case DmRegister::kTorqueMax:
      float_reg = &registers_.torque_max_nm;
      break;
    case DmRegister::kTimeout:
      int_reg = &timeout_raw_;
      break;
    case DmRegister::kControlMode:
      int_reg = &control_mode_;
      break;
    default:
      return;  // not modelled: no reply
  }
  if (op == 0x55) {
    if (float_reg != nullptr) *float_reg = as_float;
    if (int_reg != nullptr) *int_reg = raw;
  }
  std::uint32_t value = 0;
  if (float_reg != nullptr) {
    const float f = static_cast<float>(*float_reg);
    std::memcpy(&value, &f, sizeof value);
  } else {
    value = *int_reg;
  }
  CanFrame r;
  r.id = config_.feedback_id;
  r.dlc = 8;
  r.data[0] = static_cast<std::uint8_t>(config_.command_id & 0xFF);
  r.data[1] = static_cast<std::uint8_t>(config_.command_id >> 8);
  r.data[2] = op;
  r.data[3] = rid;
  for (int i = 0; i < 4; ++i) r.data[4 + i] = static_cast<std::uint8_t>(value >> (8 * i));
  Reply(r, now_ns);
}

void DmMotorEmulator::OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept {
  if (frame.error || frame.extended || frame.dlc != 8) return;
  if (frame.id == kDmRegisterId && frame.data[0] == (config_.command_id & 0xFF) &&
      frame.data[1] == (config_.command_id >> 8)) {
    ++frames_received_;
    return HandleRegister(frame, now_ns);
  }
  if (frame.id != config_.command_id) return;
  ++frames_received_;
  last_command_ns_ = now_ns;
  command_arrival_ns_ = now_ns;
  const bool faulted = IsFault(status_);
  DmSpecial code{};
  if (IsDmSpecial(frame, &code)) {
    switch (code) {
      case DmSpecial::kEnable:
        if (!faulted) status_ = DmStatus::kEnabled;
        break;
      case DmSpecial::kDisable:
        if (!faulted) status_ = DmStatus::kDisabled;
        break;
      case DmSpecial::kSaveZero:
        zero_rad_ = position_rad_;
        break;
      case DmSpecial::kClearError:
        if (faulted) status_ = DmStatus::kDisabled;
        break;
    }
    return SendState(now_ns);
  }
  // MIT command: decoded with the motor's own registers, as the firmware does.
  if (status_ == DmStatus::kEnabled) (void)DecodeDmMit(frame, registers_, &last_command_);
  SendState(now_ns);
}

std::int64_t DmMotorEmulator::NextTimerNs() const noexcept {
  if (status_ != DmStatus::kEnabled || timeout_raw_ == 0) return INT64_MAX;
  return last_command_ns_ + static_cast<std::int64_t>(timeout_raw_) * 50'000;
}

void DmMotorEmulator::OnTimer(std::int64_t /*now_ns*/) noexcept {
  status_ = DmStatus::kCommunicationLost;  // motor-side watchdog: output off, 0xD
}

// -------------------------------------------------------------------------- C620 --

C620Emulator::C620Emulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options)
    : MotorEmulator(bus, std::move(config), options),
      period_ns_(static_cast<std::int64_t>(1e9 / config_.feedback_rate_hz)) {
  next_stream_ns_ = bus_->now_ns() + period_ns_;
}

void C620Emulator::OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept {
  if (frame.error || frame.extended || frame.id != config_.command_id || frame.dlc != 8) return;
  ++frames_received_;
  command_arrival_ns_ = now_ns;
  const std::int16_t raw = C620GroupSlot(frame, DjiCommandSlot(config_.device_id));
  current_raw_ = std::clamp<std::int16_t>(raw, -kC620CurrentMaxRaw, kC620CurrentMaxRaw);
}

double C620Emulator::applied_torque_nm() const noexcept {
  return C620RawToCurrentA(current_raw_) * config_.torque_constant_nm_per_a;
}

void C620Emulator::OnTimer(std::int64_t now_ns) noexcept {
  next_stream_ns_ += period_ns_;
  if (next_stream_ns_ <= now_ns) next_stream_ns_ = now_ns + period_ns_;
  if (silent_) return;
  const double rotor_rad = position_rad_ * config_.gear_ratio;
  double turns = rotor_rad / kTwoPi;
  turns -= std::floor(turns);
  const auto angle = static_cast<std::uint16_t>(std::min<long>(
      kDjiEncoderCounts - 1, std::lround(turns * kDjiEncoderCounts) % kDjiEncoderCounts));
  const double rpm = velocity_radps_ * config_.gear_ratio * 60.0 / kTwoPi;
  const auto rpm_raw = static_cast<std::int16_t>(std::clamp(std::lround(rpm), -32768L, 32767L));
  CanFrame f;
  f.id = config_.feedback_id;
  f.dlc = 8;
  f.data[0] = static_cast<std::uint8_t>(angle >> 8);
  f.data[1] = static_cast<std::uint8_t>(angle & 0xFF);
  f.data[2] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(rpm_raw) >> 8);
  f.data[3] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(rpm_raw) & 0xFF);
  f.data[4] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(current_raw_) >> 8);
  f.data[5] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(current_raw_) & 0xFF);
  f.data[6] = TemperatureByte(options_.temperature_c);
  (void)bus_->Transmit(f, this);
}

// ---------------------------------------------------------------------------- LK --

LkMotorEmulator::LkMotorEmulator(VirtualBus* bus, MotorConfig config, EmulatorOptions options)
    : MotorEmulator(bus, std::move(config), options) {}

double LkMotorEmulator::applied_torque_nm() const noexcept {
  return running_ ? iq_raw_ * config_.amps_per_lsb * config_.torque_constant_nm_per_a : 0.0;
}

void LkMotorEmulator::OnFrame(const CanFrame& frame, std::int64_t now_ns) noexcept {
  if (frame.error || frame.extended || frame.id != config_.command_id || frame.dlc != 8) return;
  ++frames_received_;
  command_arrival_ns_ = now_ns;
  const std::uint8_t cmd = frame.data[0];
  CanFrame r;
  r.id = config_.command_id;
  r.dlc = 8;
  r.data[0] = cmd;
  switch (static_cast<LkCommand>(cmd)) {
    case LkCommand::kMotorRun:
      running_ = true;
      return Reply(r, now_ns);
    case LkCommand::kMotorOff:
      running_ = false;
      iq_raw_ = 0;
      return Reply(r, now_ns);
    case LkCommand::kMotorStop:
      iq_raw_ = 0;
      return Reply(r, now_ns);
    case LkCommand::kClearError:
      return Reply(r, now_ns);
    case LkCommand::kTorque: {
      const auto iq = static_cast<std::int16_t>(
          static_cast<std::uint16_t>(frame.data[4] | (frame.data[5] << 8)));
      if (running_) iq_raw_ = std::clamp<std::int16_t>(iq, -kLkIqMaxRawV235, kLkIqMaxRawV235);
      break;
    }
    case LkCommand::kReadStatus2:
      break;
    default:
      return;  // not modelled
  }
  const double dps = velocity_radps_ * 180.0 / std::numbers::pi;
  double turns = position_rad_ / kTwoPi;
  turns -= std::floor(turns);
  const auto enc = static_cast<std::uint16_t>(std::lround(turns * 65536.0) % 65536);
  const auto spd = static_cast<std::int16_t>(std::clamp(std::lround(dps), -32768L, 32767L));
  const std::int16_t iq_out = running_ ? iq_raw_ : std::int16_t{0};
  r.data[1] =
      static_cast<std::uint8_t>(static_cast<std::int8_t>(std::lround(options_.temperature_c)));
  r.data[2] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(iq_out) & 0xFF);
  r.data[3] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(iq_out) >> 8);
  r.data[4] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(spd) & 0xFF);
  r.data[5] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(spd) >> 8);
  r.data[6] = static_cast<std::uint8_t>(enc & 0xFF);
  r.data[7] = static_cast<std::uint8_t>(enc >> 8);
  Reply(r, now_ns);
}

// ----------------------------------------------------------------------- factory --

std::vector<std::unique_ptr<MotorEmulator>> MakeEmulators(const CanConfig& config,
                                                          VirtualCanNetwork* network,
                                                          const EmulatorOptions& options) {
  std::vector<std::unique_ptr<MotorEmulator>> out;
  for (const auto& b : config.buses) {
    if (network->Find(b.name) == nullptr) network->AddBus(b.name, b.bitrate_bps);
  }
  for (const auto& m : config.motors) {
    VirtualBus* bus = network->Find(m.bus);
    switch (m.protocol) {
      case Protocol::kDmMit:
        out.push_back(std::make_unique<DmMotorEmulator>(bus, m, options));
        break;
      case Protocol::kDjiC620:
        out.push_back(std::make_unique<C620Emulator>(bus, m, options));
        break;
      case Protocol::kLkTech:
        out.push_back(std::make_unique<LkMotorEmulator>(bus, m, options));
        break;
    }
  }
  return out;
}

}  // namespace wheelleg::drivers
