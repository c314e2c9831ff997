#include "wheelleg/drivers/candump_log.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/drivers/joint_units.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

namespace wheelleg::drivers {
namespace {

bool ParseHex(const std::string& s, std::uint32_t* out) {
  if (s.empty() || s.size() > 8) return false;
  std::uint32_t v = 0;
  for (char c : s) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
    v = v * 16 +
        static_cast<std::uint32_t>(std::isdigit(static_cast<unsigned char>(c))
                                       ? c - '0'
                                       : std::tolower(static_cast<unsigned char>(c)) - 'a' + 10);
  }
  *out = v;
  return true;
}

std::string Hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%03X", v);
  return buf;
}

}  // namespace

std::optional<LogFrame> ParseCandumpLine(const std::string& line, std::string* error) {
  LogFrame out;
  std::size_t pos = 0;
  auto fail = [&](const std::string& what) {
    *error = what;
    return std::nullopt;
  };
  if (line.empty() || line[0] != '(') return fail("expected '(seconds.micros)' at the start");
  const std::size_t close = line.find(')');
  if (close == std::string::npos) return fail("missing ')' after the timestamp");
  const std::string stamp = line.substr(1, close - 1);
  std::size_t used = 0;
  try {
    out.time_s = std::stod(stamp, &used);
  } catch (...) {
    used = 0;
  }
  if (used != stamp.size() || stamp.empty() || !std::isfinite(out.time_s)) {
    return fail("timestamp '" + stamp + "' is not a number");
  }
  pos = close + 1;
  while (pos < line.size() && line[pos] == ' ') ++pos;
  const std::size_t sp = line.find(' ', pos);
  if (sp == std::string::npos) return fail("missing interface and frame after the timestamp");
  out.interface = line.substr(pos, sp - pos);
  pos = sp + 1;
  while (pos < line.size() && line[pos] == ' ') ++pos;
  std::string frame_text = line.substr(pos);
  const std::size_t tail = frame_text.find_first_of(" \t\r");
  if (tail != std::string::npos) {
    // candump -L -x appends one direction flag (" R" / " T"); anything else is not candump's.
    std::string rest = frame_text.substr(tail);
    frame_text = frame_text.substr(0, tail);
    const std::size_t a = rest.find_first_not_of(" \t\r");
    const std::size_t b = rest.find_last_not_of(" \t\r");
    if (a != std::string::npos) {
      const std::string extra = rest.substr(a, b - a + 1);
      if (extra != "R" && extra != "T") {
        return fail("unexpected text '" + extra +
                    "' after the frame (only an R/T flag may follow)");
      }
    }
  }
  const std::size_t hash = frame_text.find('#');
  if (hash == std::string::npos) return fail("frame '" + frame_text + "' has no '#'");
  const std::string id_text = frame_text.substr(0, hash);
  std::string data_text = frame_text.substr(hash + 1);
  if (!data_text.empty() && data_text[0] == '#')
    return fail("CAN FD frame '" + frame_text + "' (classic CAN only)");
  std::uint32_t id = 0;
  if (!(id_text.size() == 3 || id_text.size() == 8) || !ParseHex(id_text, &id)) {
    return fail("identifier '" + id_text + "' is not 3 (standard) or 8 (extended) hex digits");
  }
  CanFrame& f = out.frame;
  if (id_text.size() == 8) {
    f.error = (id & 0x20000000u) != 0;
    f.extended = !f.error;
    f.id = id & 0x1FFFFFFFu;  // 29 identifier bits; for an error frame, the error classes
  } else {
    if (id > 0x7FF) return fail("standard identifier '" + id_text + "' above 0x7FF");
    f.id = id;
  }
  if (!data_text.empty() && (data_text[0] == 'R' || data_text[0] == 'r')) {
    f.remote = true;
    f.dlc = data_text.size() > 1 ? static_cast<std::uint8_t>(data_text[1] - '0') : 0;
    if (f.dlc > 8) return fail("remote frame DLC above 8");
    return out;
  }
  data_text.erase(std::remove(data_text.begin(), data_text.end(), '.'), data_text.end());
  if (data_text.size() % 2 != 0)
    return fail("data '" + data_text + "' has an odd number of hex digits");
  if (data_text.size() > 16) return fail("data '" + data_text + "' longer than 8 bytes");
  for (std::size_t i = 0; i < data_text.size(); i += 2) {
    std::uint32_t b = 0;
    if (!ParseHex(data_text.substr(i, 2), &b)) return fail("data '" + data_text + "' is not hex");
    f.data[i / 2] = static_cast<std::uint8_t>(b);
  }
  f.dlc = static_cast<std::uint8_t>(data_text.size() / 2);
  f.timestamp_ns = static_cast<std::int64_t>(std::llround(out.time_s * 1e9));
  return out;
}

FrameDecoder::FrameDecoder(CanConfig config) : config_(std::move(config)) {}

DecodedFrame FrameDecoder::Decode(const std::string& interface, const CanFrame& frame) {
  DecodedFrame d;
  const BusConfig* bus = config_.FindBusByInterface(interface);
  d.bus = bus != nullptr ? bus->name : interface;
  auto invalid = [&](const std::string& motor, const std::string& problem) {
    d.motor = motor;
    d.kind = "invalid";
    d.problem = problem;
    ++bad_;
    return d;
  };
  if (frame.error) {
    // Every class bit is listed (one label, comma-separated, so a JSON object keeps them all).
    d.kind = "error_frame";
    d.fields.push_back({"error_class", static_cast<double>(frame.id)});
    auto join = [](const std::vector<std::pair<std::uint32_t, const char*>>& names,
                   std::uint32_t bits) {
      std::string out;
      for (const auto& [bit, name] : names) {
        if ((bits & bit) == 0) continue;
        if (!out.empty()) out += ',';
        out += name;
      }
      return out;
    };
    const std::string classes = join({{can_error::kTxTimeout, "tx_timeout"},
                                      {can_error::kLostArbitration, "lost_arbitration"},
                                      {can_error::kController, "controller"},
                                      {can_error::kProtocol, "protocol"},
                                      {can_error::kTransceiver, "transceiver"},
                                      {can_error::kAck, "ack"},
                                      {can_error::kBusOff, "bus_off"},
                                      {can_error::kBusError, "bus_error"},
                                      {can_error::kRestarted, "restarted"}},
                                     frame.id);
    d.labels.push_back({"error", classes.empty() ? "none" : classes});
    if ((frame.id & can_error::kController) && frame.dlc > 1) {
      const std::string detail = join({{can_error::kCtrlRxOverflow, "rx_overflow"},
                                       {can_error::kCtrlTxOverflow, "tx_overflow"},
                                       {can_error::kCtrlRxWarning, "rx_warning"},
                                       {can_error::kCtrlTxWarning, "tx_warning"},
                                       {can_error::kCtrlRxPassive, "rx_passive"},
                                       {can_error::kCtrlTxPassive, "tx_passive"},
                                       {can_error::kCtrlActive, "active"}},
                                      frame.data[1]);
      if (!detail.empty()) d.labels.push_back({"controller", detail});
    }
    return d;
  }
  if (bus == nullptr) {
    d.kind = "unknown_bus";
    d.problem = "interface '" + interface + "' is not in can.buses";
    ++bad_;
    return d;
  }
  const auto motors = config_.MotorsOnBus(bus->name);
  if (frame.extended || frame.remote)
    return invalid("", "extended or remote frame: no configured motor uses one");

  // DJI group command.
  if (frame.id == kDjiGroupLowId || frame.id == kDjiGroupHighId) {
    bool any = false;
    for (const auto& m : motors) {
      if (m.protocol != Protocol::kDjiC620 || m.command_id != frame.id) continue;
      any = true;
      if (frame.dlc != 8)
        return invalid("", "DJI group frame with DLC " + std::to_string(frame.dlc));
      const double current_a = C620RawToCurrentA(C620GroupSlot(frame, DjiCommandSlot(m.device_id)));
      d.fields.push_back({m.name + ".current_a", current_a});
      d.fields.push_back({m.name + ".torque_nm", DjiToJoint(m, 0, 0, current_a).torque_nm});
    }
    if (any) {
      d.kind = "dji_command";
      return d;
    }
  }
  // DM register traffic on 0x7FF.
  if (frame.id == kDmRegisterId) {
    if (frame.dlc != 8)
      return invalid("", "DM register frame with DLC " + std::to_string(frame.dlc));
    const std::uint32_t target = frame.data[0] | (frame.data[1] << 8);
    for (const auto& m : motors) {
      if (m.protocol != Protocol::kDmMit || m.command_id != target) continue;
      d.motor = m.name;
      switch (frame.data[2]) {
        case 0x33:
          d.kind = "dm_register_read";
          break;
        case 0x55:
          d.kind = "dm_register_write";
          break;
        case 0xAA:
          d.kind = "dm_save_parameters";
          return d;
        case 0xCC:
          d.kind = "dm_refresh";
          return d;
        default:
          return invalid(m.name, "DM register operation " + Hex(frame.data[2]) + " unknown");
      }
      d.fields.push_back({"rid", frame.data[3]});
      if (d.kind == "dm_register_write") {
        CanFrame copy = frame;
        DmRegisterReply r;
        (void)DecodeDmRegisterReply(copy, &r);
        d.fields.push_back({"value", r.value});
      }
      return d;
    }
    return invalid("", "DM register frame for CAN_ID " + Hex(target) + ", which is not configured");
  }
  for (const auto& m : motors) {
    switch (m.protocol) {
      case Protocol::kDmMit: {
        if (frame.id == m.command_id) {
          d.motor = m.name;
          if (frame.dlc != 8)
            return invalid(m.name, "DM command with DLC " + std::to_string(frame.dlc));
          DmSpecial code{};
          if (IsDmSpecial(frame, &code)) {
            static const char* kNames[] = {"dm_clear_error", "dm_enable", "dm_disable",
                                           "dm_save_zero"};
            d.kind = kNames[static_cast<int>(code) - 0xFB];
            return d;
          }
          DmMitCommand c;
          (void)DecodeDmMit(frame, m.dm_limits, &c);
          const JointValues j = DmToJoint(m, c.position_rad, c.velocity_radps, c.torque_nm);
          d.kind = "dm_mit_command";
          d.fields = {{"position_rad", j.position_rad},
                      {"velocity_radps", j.velocity_radps},
                      {"kp_nm_per_rad", c.kp_nm_per_rad},
                      {"kd_nms_per_rad", c.kd_nms_per_rad},
                      {"torque_nm", j.torque_nm}};
          return d;
        }
        if (frame.id == m.feedback_id) {
          d.motor = m.name;
          if (LooksLikeDmRegisterReply(frame, m.command_id)) {
            DmRegisterReply r;
            (void)DecodeDmRegisterReply(frame, &r);
            d.kind = "dm_register_reply";
            d.fields = {{"rid", r.rid}, {"value", r.value}};
            return d;
          }
          DmFeedback fb;
          const DecodeStatus s = DecodeDmFeedback(frame, m.dm_limits, &fb);
          if (s != DecodeStatus::kOk) return invalid(m.name, std::string(ToString(s)));
          if (fb.id_low_nibble != (m.command_id & 0xF)) {
            return invalid(m.name, "DM feedback D0 id nibble " + std::to_string(fb.id_low_nibble) +
                                       " does not match CAN_ID " + Hex(m.command_id));
          }
          d.kind = "dm_feedback";
          d.labels.push_back({"status", std::string(ToString(fb.status))});
          // Multi-turn, per motor, as MotorBus (the firmware wraps at +-PMAX).
          const double position_rad =
              dm_unwrappers_[m.name].Update(fb.position_rad, m.dm_limits.position_max_rad);
          const JointValues j = DmToJoint(m, position_rad, fb.velocity_radps, fb.torque_nm);
          d.fields = {{"position_rad", j.position_rad},
                      {"velocity_radps", j.velocity_radps},
                      {"torque_nm", j.torque_nm},
                      {"mos_temperature_c", fb.mos_temperature_c},
                      {"rotor_temperature_c", fb.rotor_temperature_c}};
          return d;
        }
        break;
      }
      case Protocol::kDjiC620: {
        if (frame.id != m.feedback_id) break;
        d.motor = m.name;
        C620Feedback fb;
        const DecodeStatus s = DecodeC620Feedback(frame, &fb);
        if (s != DecodeStatus::kOk) return invalid(m.name, std::string(ToString(s)));
        auto it = unwrappers_.try_emplace(m.name, kDjiEncoderCounts).first;
        const JointValues j =
            DjiToJoint(m, it->second.Update(fb.angle_raw), fb.speed_rpm, fb.current_a);
        d.kind = "dji_feedback";
        d.fields = {{"position_rad", j.position_rad},    {"velocity_radps", j.velocity_radps},
                    {"torque_nm", j.torque_nm},          {"current_a", fb.current_a},
                    {"temperature_c", fb.temperature_c}, {"rotor_angle_raw", fb.angle_raw}};
        return d;
      }
      case Protocol::kLkTech: {
        if (frame.id != m.command_id) break;
        d.motor = m.name;
        if (frame.dlc != 8)
          return invalid(m.name, "LK frame with DLC " + std::to_string(frame.dlc));
        // Same ID both ways: a command has zero bytes 1..3 and 6..7; a reply carries state.
        const std::uint8_t cmd = frame.data[0];
        const bool command_shape = frame.data[1] == 0 && frame.data[2] == 0 && frame.data[3] == 0 &&
                                   frame.data[6] == 0 && frame.data[7] == 0;
        if (cmd == 0xA1 && command_shape) {
          const auto iq = static_cast<std::int16_t>(
              static_cast<std::uint16_t>(frame.data[4] | (frame.data[5] << 8)));
          d.kind = "lk_torque_command";
          d.fields = {{"iq_raw", iq}, {"torque_nm", LkToJoint(m, 0, 0, iq).torque_nm}};
          return d;
        }
        LkFeedback fb;
        const DecodeStatus s = DecodeLkFeedback(frame, 0, &fb);
        if (s != DecodeStatus::kOk) {
          d.kind = "lk_command";
          d.fields = {{"command", cmd}};
          return d;
        }
        auto it = unwrappers_.try_emplace(m.name, kLkEncoderCounts).first;
        const JointValues j =
            LkToJoint(m, it->second.Update(fb.encoder_raw), fb.speed_dps, fb.iq_raw);
        d.kind = "lk_reply";
        d.fields = {{"position_rad", j.position_rad},
                    {"velocity_radps", j.velocity_radps},
                    {"torque_nm", j.torque_nm},
                    {"temperature_c", fb.temperature_c}};
        return d;
      }
    }
  }
  d.kind = "unknown_id";
  d.problem = "no configured motor on bus '" + bus->name + "' uses " + Hex(frame.id);
  ++bad_;
  return d;
}

}  // namespace wheelleg::drivers
