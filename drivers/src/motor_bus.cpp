#include "wheelleg/drivers/motor_bus.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/drivers/joint_units.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

namespace wheelleg::drivers {
namespace {

MotorFault FaultOf(DmStatus s) noexcept {
  switch (s) {
    case DmStatus::kOverVoltage:
      return MotorFault::kOverVoltage;
    case DmStatus::kUnderVoltage:
      return MotorFault::kUnderVoltage;
    case DmStatus::kOverCurrent:
      return MotorFault::kOverCurrent;
    case DmStatus::kMosOverTemperature:
      return MotorFault::kMosOverTemperature;
    case DmStatus::kCoilOverTemperature:
      return MotorFault::kCoilOverTemperature;
    case DmStatus::kCommunicationLost:
      return MotorFault::kCommunicationLost;
    case DmStatus::kOverload:
      return MotorFault::kOverload;
    default:
      return MotorFault::kNone;
  }
}

void SetJointValues(MotorState* s, const JointValues& v) noexcept {
  s->position_rad = v.position_rad;
  s->velocity_radps = v.velocity_radps;
  s->torque_nm = v.torque_nm;
}

void ClearValues(MotorState* s) noexcept {
  s->position_rad = s->velocity_radps = s->torque_nm = s->temperature_c = MotorState::kNaN;
}

}  // namespace

std::string_view ToString(Lifecycle v) noexcept {
  switch (v) {
    case Lifecycle::kUnconfigured:
      return "unconfigured";
    case Lifecycle::kInactive:
      return "inactive";
    case Lifecycle::kActive:
      return "active";
    case Lifecycle::kError:
      return "error";
  }
  return "unknown";
}

std::string_view ToString(Freshness v) noexcept {
  switch (v) {
    case Freshness::kNoData:
      return "no_data";
    case Freshness::kFresh:
      return "fresh";
    case Freshness::kStale:
      return "stale";
  }
  return "unknown";
}

std::string_view ToString(MotorFault v) noexcept {
  switch (v) {
    case MotorFault::kNone:
      return "none";
    case MotorFault::kOverVoltage:
      return "over_voltage";
    case MotorFault::kUnderVoltage:
      return "under_voltage";
    case MotorFault::kOverCurrent:
      return "over_current";
    case MotorFault::kMosOverTemperature:
      return "mos_over_temperature";
    case MotorFault::kCoilOverTemperature:
      return "coil_over_temperature";
    case MotorFault::kCommunicationLost:
      return "communication_lost";
    case MotorFault::kOverload:
      return "overload";
    case MotorFault::kUnexpectedDisable:
      return "unexpected_disable";
    case MotorFault::kLimitMismatch:
      return "limit_mismatch";
    case MotorFault::kEnableTimeout:
      return "enable_timeout";
  }
  return "unknown";
}

std::string_view ToString(CycleStatus v) noexcept {
  switch (v) {
    case CycleStatus::kOk:
      return "ok";
    case CycleStatus::kSendFailed:
      return "send_failed";
    case CycleStatus::kBusOff:
      return "bus_off";
    case CycleStatus::kReceiveError:
      return "receive_error";
    case CycleStatus::kLinkDown:
      return "link_down";
  }
  return "unknown";
}

std::string_view ToString(LifecycleStatus v) noexcept {
  switch (v) {
    case LifecycleStatus::kOk:
      return "ok";
    case LifecycleStatus::kWrongState:
      return "wrong_state";
    case LifecycleStatus::kNoFeedback:
      return "no_feedback";
    case LifecycleStatus::kNotVerified:
      return "not_verified";
    case LifecycleStatus::kSendFailed:
      return "send_failed";
    case LifecycleStatus::kNoSuchMotor:
      return "no_such_motor";
  }
  return "unknown";
}

MotorBus::MotorBus(std::string bus_name, std::vector<MotorConfig> motors, CanTransport* transport)
    : name_(std::move(bus_name)), transport_(transport) {
  if (transport_ == nullptr) throw std::invalid_argument("MotorBus: null transport");
  if (motors.size() > kMaxMotors) throw std::invalid_argument("MotorBus: too many motors");
  motors_.reserve(motors.size());
  for (auto& c : motors) {
    if (c.bus != name_) {
      throw std::invalid_argument("MotorBus '" + name_ + "': motor '" + c.name + "' is on bus '" +
                                  c.bus + "'");
    }
    if (!(c.watchdog_s > 0.0) || !(c.command_timeout_s > 0.0)) {
      throw std::invalid_argument("MotorBus '" + name_ + "': motor '" + c.name +
                                  "' needs watchdog_s > 0 and command_timeout_s > 0");
    }
    Motor m;
    m.config = std::move(c);
    if (m.config.protocol == Protocol::kLkTech) m.unwrapper = EncoderUnwrapper(kLkEncoderCounts);
    motors_.push_back(std::move(m));
  }
}

std::vector<std::uint32_t> MotorBus::FeedbackIds(const std::vector<MotorConfig>& motors) {
  std::vector<std::uint32_t> ids;
  for (const auto& m : motors) {
    if (std::find(ids.begin(), ids.end(), m.feedback_id) == ids.end()) ids.push_back(m.feedback_id);
  }
  return ids;
}

std::optional<std::size_t> MotorBus::Find(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < motors_.size(); ++i) {
    if (motors_[i].config.name == name) return i;
  }
  return std::nullopt;
}

void MotorBus::Enter(Motor& m, Lifecycle next, MotorFault fault) noexcept {
  m.state.lifecycle = next;
  m.state.fault = fault;
  if (next != Lifecycle::kActive) m.command_torque_nm = 0.0;
}

LifecycleStatus MotorBus::Configure(std::size_t i) noexcept {
  if (i >= motors_.size()) return LifecycleStatus::kNoSuchMotor;
  Motor& m = motors_[i];
  if (m.state.lifecycle != Lifecycle::kUnconfigured) return LifecycleStatus::kWrongState;
  m.register_head = 0;
  m.register_count = 0;
  m.limit_mismatch = false;
  if (m.config.protocol == Protocol::kDmMit) {
    if (m.config.comm_timeout_s > 0.0) {
      m.registers[m.register_count++] = {
          static_cast<std::uint8_t>(DmRegister::kTimeout), true,
          static_cast<double>(DmTimeoutRaw(m.config.comm_timeout_s))};
    }
    m.registers[m.register_count++] = {static_cast<std::uint8_t>(DmRegister::kPositionMax), false,
                                       0};
    m.registers[m.register_count++] = {static_cast<std::uint8_t>(DmRegister::kVelocityMax), false,
                                       0};
    m.registers[m.register_count++] = {static_cast<std::uint8_t>(DmRegister::kTorqueMax), false, 0};
  }
  Enter(m, Lifecycle::kInactive, MotorFault::kNone);
  return LifecycleStatus::kOk;
}

void MotorBus::ConfigureAll() noexcept {
  for (std::size_t i = 0; i < motors_.size(); ++i) (void)Configure(i);
}

LifecycleStatus MotorBus::Activate(std::size_t i) noexcept {
  if (i >= motors_.size()) return LifecycleStatus::kNoSuchMotor;
  Motor& m = motors_[i];
  if (m.state.lifecycle != Lifecycle::kInactive) return LifecycleStatus::kWrongState;
  if (m.state.freshness != Freshness::kFresh) return LifecycleStatus::kNoFeedback;
  if (m.register_count != 0 || m.limit_mismatch) return LifecycleStatus::kNotVerified;
  CanFrame f;
  bool send = true;
  switch (m.config.protocol) {
    case Protocol::kDmMit:
      (void)EncodeDmSpecial(m.config.command_id, DmSpecial::kEnable, &f);
      m.enable_confirmed = false;
      m.enable_deadline_ns = transport_->NowNs() + kDmEnableTimeoutNs;
      break;
    case Protocol::kLkTech:
      (void)EncodeLkSimple(m.config.device_id, LkCommand::kMotorRun, &f);
      break;
    case Protocol::kDjiC620:
      send = false;
      break;  // no enable: current commands start flowing
  }
  if (send && transport_->Send(f) != SendStatus::kOk) {
    ++stats_.send_failures;
    return LifecycleStatus::kSendFailed;
  }
  m.resend_disable = false;
  m.command_torque_nm = 0.0;
  m.command_ns = transport_->NowNs();
  m.state.command_timed_out = false;
  Enter(m, Lifecycle::kActive, MotorFault::kNone);
  return LifecycleStatus::kOk;
}

LifecycleStatus MotorBus::ActivateAll() noexcept {
  LifecycleStatus first = LifecycleStatus::kOk;
  for (std::size_t i = 0; i < motors_.size(); ++i) {
    if (motors_[i].state.lifecycle == Lifecycle::kActive) continue;
    const LifecycleStatus s = Activate(i);
    if (s != LifecycleStatus::kOk && first == LifecycleStatus::kOk) first = s;
  }
  return first;
}

LifecycleStatus MotorBus::Deactivate(std::size_t i) noexcept {
  if (i >= motors_.size()) return LifecycleStatus::kNoSuchMotor;
  Motor& m = motors_[i];
  if (m.state.lifecycle != Lifecycle::kActive) return LifecycleStatus::kWrongState;
  Enter(m, Lifecycle::kInactive, MotorFault::kNone);
  CanFrame f;
  bool send = true;
  switch (m.config.protocol) {
    case Protocol::kDmMit:
      (void)EncodeDmSpecial(m.config.command_id, DmSpecial::kDisable, &f);
      break;
    case Protocol::kLkTech:
      (void)EncodeLkSimple(m.config.device_id, LkCommand::kMotorOff, &f);
      break;
    case Protocol::kDjiC620:
      send = false;
      break;  // zero current from now on
  }
  if (send && transport_->Send(f) != SendStatus::kOk) {
    ++stats_.send_failures;
    m.resend_disable = true;  // retried next cycle instead of the refresh
    return LifecycleStatus::kSendFailed;
  }
  return LifecycleStatus::kOk;
}

void MotorBus::DeactivateAll() noexcept {
  for (std::size_t i = 0; i < motors_.size(); ++i) {
    if (motors_[i].state.lifecycle == Lifecycle::kActive) (void)Deactivate(i);
  }
}

LifecycleStatus MotorBus::ClearError(std::size_t i) noexcept {
  if (i >= motors_.size()) return LifecycleStatus::kNoSuchMotor;
  Motor& m = motors_[i];
  if (m.state.lifecycle != Lifecycle::kError) return LifecycleStatus::kWrongState;
  // A register that disagrees with the configuration is not a motor fault to clear: fix the
  // configuration (or the motor's registers) and construct the bus again.
  if (m.state.fault == MotorFault::kLimitMismatch) return LifecycleStatus::kWrongState;
  CanFrame f;
  bool send = true;
  switch (m.config.protocol) {
    case Protocol::kDmMit:
      (void)EncodeDmSpecial(m.config.command_id, DmSpecial::kClearError, &f);
      break;
    case Protocol::kLkTech:
      (void)EncodeLkSimple(m.config.device_id, LkCommand::kClearError, &f);
      break;
    case Protocol::kDjiC620:
      send = false;
      break;
  }
  if (send && transport_->Send(f) != SendStatus::kOk) {
    ++stats_.send_failures;
    return LifecycleStatus::kSendFailed;
  }
  Enter(m, Lifecycle::kInactive, MotorFault::kNone);
  return LifecycleStatus::kOk;
}

CommandStatus MotorBus::SetTorque(std::size_t i, double torque_nm) noexcept {
  return SetTorque(i, torque_nm, transport_->NowNs());
}

CommandStatus MotorBus::SetTorque(std::size_t i, double torque_nm,
                                  std::int64_t command_ns) noexcept {
  if (i >= motors_.size()) return CommandStatus::kNoSuchMotor;
  Motor& m = motors_[i];
  if (m.state.lifecycle != Lifecycle::kActive) return CommandStatus::kNotActive;
  m.command_ns = command_ns;
  if (!std::isfinite(torque_nm)) {
    m.command_torque_nm = 0.0;
    return CommandStatus::kNonFinite;
  }
  const double limit = m.config.torque_limit_nm;
  m.command_torque_nm = std::clamp(torque_nm, -limit, limit);
  return m.command_torque_nm == torque_nm ? CommandStatus::kOk : CommandStatus::kClamped;
}

bool MotorBus::SendOne(const CanFrame& frame, CycleReport* report) noexcept {
  const SendStatus s = transport_->Send(frame);
  if (s == SendStatus::kOk) {
    ++report->frames_sent;
    return true;
  }
  ++report->send_failures;
  ++stats_.send_failures;
  return false;
}

double MotorBus::OutputCommandTorque(Motor& m, std::int64_t now_ns) noexcept {
  const auto timeout_ns = static_cast<std::int64_t>(m.config.command_timeout_s * 1e9);
  if (now_ns - m.command_ns <= timeout_ns) {
    m.state.command_timed_out = false;
    return JointToOutput(m.config, {0.0, 0.0, m.command_torque_nm}).torque_nm;
  }
  if (!m.state.command_timed_out) {
    m.state.command_timed_out = true;
    ++m.state.command_timeouts;
    ++stats_.command_timeouts;
  }
  return 0.0;  // limp until the controller commands again
}

void MotorBus::SendCommands(CycleReport* report) noexcept {
  const std::int64_t now_ns = transport_->NowNs();
  for (Motor& m : motors_) {
    if (m.state.lifecycle != Lifecycle::kActive) m.state.command_timed_out = false;
  }
  // DJI groups first: one frame per group ID present on this bus.
  for (std::uint32_t group : {kDjiGroupLowId, kDjiGroupHighId}) {
    std::array<std::int16_t, 4> raw{};
    bool present = false;
    for (Motor& m : motors_) {
      if (m.config.protocol != Protocol::kDjiC620 || m.config.command_id != group ||
          m.state.lifecycle == Lifecycle::kUnconfigured) {
        continue;
      }
      present = true;
      if (m.state.lifecycle == Lifecycle::kActive) {
        const double current_a = OutputCommandTorque(m, now_ns) / m.config.torque_constant_nm_per_a;
        (void)C620CurrentToRaw(current_a, &raw[DjiCommandSlot(m.config.device_id)]);
      }
    }
    if (!present) continue;
    CanFrame f;
    (void)EncodeC620Group(group, raw, &f);
    (void)SendOne(f, report);
  }
  for (Motor& m : motors_) {
    if (m.state.lifecycle == Lifecycle::kUnconfigured) continue;
    CanFrame f;
    const bool active = m.state.lifecycle == Lifecycle::kActive;
    switch (m.config.protocol) {
      case Protocol::kDmMit:
        if (active) {
          DmMitCommand cmd;
          cmd.torque_nm = OutputCommandTorque(m, now_ns);
          (void)EncodeDmMit(m.config.command_id, m.config.dm_limits, cmd, &f);
        } else if (m.resend_disable) {
          (void)EncodeDmSpecial(m.config.command_id, DmSpecial::kDisable, &f);
          if (SendOne(f, report)) m.resend_disable = false;
          continue;
        } else if (m.register_count > 0) {
          const RegisterOp& op = m.registers[m.register_head];
          if (op.write) {
            (void)EncodeDmRegisterWrite(m.config.command_id, op.rid, op.value, &f);
          } else {
            (void)EncodeDmRegisterRead(m.config.command_id, op.rid, &f);
          }
        } else {
          (void)EncodeDmRefresh(m.config.command_id, &f);
        }
        break;
      case Protocol::kLkTech:
        if (active) {
          const double iq = OutputCommandTorque(m, now_ns) /
                            (m.config.torque_constant_nm_per_a * m.config.amps_per_lsb);
          (void)EncodeLkTorque(m.config.device_id, static_cast<std::int32_t>(std::lround(iq)),
                               m.config.iq_limit_raw, &f);
        } else if (m.resend_disable) {
          (void)EncodeLkSimple(m.config.device_id, LkCommand::kMotorOff, &f);
          if (SendOne(f, report)) m.resend_disable = false;
          continue;
        } else {
          (void)EncodeLkSimple(m.config.device_id, LkCommand::kReadStatus2, &f);
        }
        break;
      case Protocol::kDjiC620:
        continue;  // sent as a group above
    }
    (void)SendOne(f, report);
  }
}

void MotorBus::MarkBad(Motor& m, DecodeStatus status, CycleReport* report) noexcept {
  ++m.state.bad_frames;
  m.state.last_bad_frame = status;
  ++report->bad_frames;
  ++stats_.bad_frames;
}

void MotorBus::MarkFresh(Motor& m, std::int64_t now_ns) noexcept {
  m.state.freshness = Freshness::kFresh;
  m.state.last_feedback_ns = now_ns;
  ++m.state.feedback_frames;
}

void MotorBus::HandleDm(Motor& m, const CanFrame& frame, CycleReport* report) noexcept {
  // A register reply is never motor state, pending or not: a late duplicate of the last read
  // (reads are repeated every cycle until answered) would decode as a fresh shaft near -P_MAX.
  if (LooksLikeDmRegisterReply(frame, m.config.command_id)) {
    DmRegisterReply reply;
    if (DecodeDmRegisterReply(frame, &reply) != DecodeStatus::kOk)
      return MarkBad(m, DecodeStatus::kWrongKind, report);
    ++stats_.register_replies;
    if (m.register_count == 0) {
      ++stats_.unsolicited_register_replies;
      return;
    }
    const RegisterOp& op = m.registers[m.register_head];
    if (reply.rid != op.rid) return;  // a late reply to an earlier request: ignore
    double expected = op.value;
    if (!op.write) {
      switch (static_cast<DmRegister>(op.rid)) {
        case DmRegister::kPositionMax:
          expected = m.config.dm_limits.position_max_rad;
          break;
        case DmRegister::kVelocityMax:
          expected = m.config.dm_limits.velocity_max_radps;
          break;
        case DmRegister::kTorqueMax:
          expected = m.config.dm_limits.torque_max_nm;
          break;
        default:
          break;
      }
    }
    // float32 registers: compare at float precision.
    if (std::abs(reply.value - expected) > 1e-4 * std::max(1.0, std::abs(expected))) {
      Enter(m, Lifecycle::kError, MotorFault::kLimitMismatch);
      m.register_count = 0;
      m.limit_mismatch = true;
      return;
    }
    m.register_head = (m.register_head + 1) % m.registers.size();
    --m.register_count;
    return;
  }
  DmFeedback fb;
  const DecodeStatus s = DecodeDmFeedback(frame, m.config.dm_limits, &fb);
  if (s != DecodeStatus::kOk) return MarkBad(m, s, report);
  if (fb.id_low_nibble != (m.config.command_id & 0x0F))
    return MarkBad(m, DecodeStatus::kWrongId, report);
  // Multi-turn: the firmware wraps the position into [-PMAX, PMAX] (span 2 PMAX).
  const double position_rad =
      m.dm_unwrapper.Update(fb.position_rad, m.config.dm_limits.position_max_rad);
  SetJointValues(&m.state, DmToJoint(m.config, position_rad, fb.velocity_radps, fb.torque_nm));
  m.state.temperature_c = fb.rotor_temperature_c;
  MarkFresh(m, transport_->NowNs());
  if (IsFault(fb.status)) {
    if (m.state.lifecycle != Lifecycle::kError) {
      Enter(m, Lifecycle::kError, FaultOf(fb.status));
      m.resend_disable = true;  // explicit: the host never leaves a faulted motor enabled
    }
    return;
  }
  if (m.state.lifecycle == Lifecycle::kActive) {
    if (fb.status == DmStatus::kEnabled) {
      m.enable_confirmed = true;
    } else if (m.enable_confirmed) {
      Enter(m, Lifecycle::kError, MotorFault::kUnexpectedDisable);
    }  // else: a reply to a frame sent before the enable; Watchdog() enforces the deadline
  } else if (fb.status == DmStatus::kEnabled && m.state.lifecycle == Lifecycle::kInactive) {
    m.resend_disable = true;  // enabled although it should not be: disable again
  }
}

void MotorBus::HandleDji(Motor& m, const CanFrame& frame, CycleReport* report) noexcept {
  C620Feedback fb;
  const DecodeStatus s = DecodeC620Feedback(frame, &fb);
  if (s != DecodeStatus::kOk) return MarkBad(m, s, report);
  SetJointValues(
      &m.state, DjiToJoint(m.config, m.unwrapper.Update(fb.angle_raw), fb.speed_rpm, fb.current_a));
  m.state.temperature_c = fb.temperature_c;
  MarkFresh(m, transport_->NowNs());
}

void MotorBus::HandleLk(Motor& m, const CanFrame& frame, CycleReport* report) noexcept {
  LkFeedback fb;
  const DecodeStatus s = DecodeLkFeedback(frame, 0, &fb);
  if (s != DecodeStatus::kOk) {
    // Replies to run/off/clear echo their command byte and carry no state: not an error.
    if (s == DecodeStatus::kWrongCommandEcho &&
        (frame.data[0] == static_cast<std::uint8_t>(LkCommand::kMotorRun) ||
         frame.data[0] == static_cast<std::uint8_t>(LkCommand::kMotorOff) ||
         frame.data[0] == static_cast<std::uint8_t>(LkCommand::kClearError))) {
      return;
    }
    return MarkBad(m, s, report);
  }
  SetJointValues(&m.state,
                 LkToJoint(m.config, m.unwrapper.Update(fb.encoder_raw), fb.speed_dps, fb.iq_raw));
  m.state.temperature_c = fb.temperature_c;
  MarkFresh(m, transport_->NowNs());
}

void MotorBus::HandleFrame(const CanFrame& frame, CycleReport* report) noexcept {
  ++report->frames_received;
  for (Motor& m : motors_) {
    if (m.config.feedback_id != frame.id || frame.extended) continue;
    if (m.state.lifecycle == Lifecycle::kUnconfigured) return;
    switch (m.config.protocol) {
      case Protocol::kDmMit:
        return HandleDm(m, frame, report);
      case Protocol::kDjiC620:
        return HandleDji(m, frame, report);
      case Protocol::kLkTech:
        return HandleLk(m, frame, report);
    }
  }
  ++report->unknown_id_frames;
  ++stats_.unknown_id_frames;
}

void MotorBus::Watchdog(std::int64_t now_ns) noexcept {
  for (Motor& m : motors_) {
    if (m.state.lifecycle == Lifecycle::kActive && !m.enable_confirmed &&
        now_ns > m.enable_deadline_ns) {
      Enter(m, Lifecycle::kError, MotorFault::kEnableTimeout);
      m.resend_disable = true;
    }
    if (m.state.freshness != Freshness::kFresh) continue;
    const auto watchdog_ns = static_cast<std::int64_t>(m.config.watchdog_s * 1e9);
    if (now_ns - m.state.last_feedback_ns > watchdog_ns) {
      m.state.freshness = Freshness::kStale;
      ++m.state.stale_events;
      ClearValues(&m.state);
    }
  }
}

CycleReport MotorBus::Cycle(std::int64_t deadline_ns) noexcept {
  CycleReport report;
  ++stats_.cycles;
  // Sent whatever the transport believes about the bus: after a bus-off the motors' replies to
  // these frames are one way the host learns the bus is back.
  SendCommands(&report);
  CanFrame frame;
  // The deadline is also checked here, so a transport that keeps returning frames cannot hold
  // the cycle.
  const bool late = transport_->NowNs() >= deadline_ns;
  while (transport_->NowNs() < deadline_ns) {
    const ReceiveStatus r = transport_->Receive(deadline_ns, &frame);
    if (r == ReceiveStatus::kTimeout) break;
    if (r == ReceiveStatus::kError) {
      report.status = CycleStatus::kReceiveError;
      break;
    }
    HandleFrame(frame, &report);
  }
  if (late) {
    // Called after its deadline (the loop overran): still take what has already arrived, at
    // most one period's worth per motor and a few more, so the state does not go stale for
    // want of reading and the RX queue does not overflow; bounded, so a flood cannot hold it.
    const std::size_t budget = 4 * motors_.size() + 8;
    for (std::size_t k = 0; k < budget; ++k) {
      const ReceiveStatus r = transport_->TryReceive(&frame);
      if (r == ReceiveStatus::kTimeout) break;
      if (r == ReceiveStatus::kError) {
        report.status = CycleStatus::kReceiveError;
        break;
      }
      HandleFrame(frame, &report);
    }
  }
  Watchdog(transport_->NowNs());
  if (transport_->bus_state() == BusState::kDown) {
    report.status = CycleStatus::kLinkDown;
  } else if (transport_->bus_state() == BusState::kBusOff) {
    report.status = CycleStatus::kBusOff;
  } else if (report.status == CycleStatus::kOk && report.send_failures > 0) {
    report.status = CycleStatus::kSendFailed;
  }
  return report;
}

}  // namespace wheelleg::drivers
