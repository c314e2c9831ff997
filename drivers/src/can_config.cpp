#include "wheelleg/drivers/can_config.hpp"

#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "wheelleg/drivers/dji_codec.hpp"
#include "wheelleg/drivers/lk_codec.hpp"

namespace wheelleg::drivers {
namespace {

using common::ConfigSection;
using common::Range;

std::string Hex(std::uint32_t id) {
  std::ostringstream s;
  s << "0x" << std::hex << std::uppercase << id;
  return s.str();
}

// A value that must span at least two loop periods (one reply per cycle, checked once per
// cycle: one late or lost reply must not trip it, and shorter values are never met).
void RequireTwoPeriods(const ConfigSection& s, const char* key, double value, double rate_hz,
                       const char* rate_key = "loop_rate_hz") {
  const double min_s = 2.0 / rate_hz;
  if (value < min_s) {
    s.Reject(key, common::FormatNumber(value),
             std::string("must be at least 2 periods of ") + rate_key + " (2 / " +
                 common::FormatNumber(rate_hz) + " Hz = " + common::FormatNumber(min_s) + " s)");
  }
}

// What a motor is checked against. Collecting mode (common/config_section.hpp): a bad loop rate
// or a missing bus list is a placeholder, so nothing is checked against it.
struct MotorContext {
  const std::vector<BusConfig>& buses;
  bool buses_known = true;
  double loop_rate_hz = 0.0;
  bool rate_known = true;
};

// Upper bounds of the per-motor values, also the widest bound of a value checked against one of
// them when that one is bad (collecting mode).
constexpr double kDmTorqueMaxNm = 500.0;
constexpr double kTorqueConstantMaxNmPerA = 10.0;
constexpr double kLkAmpsPerLsbMax = 0.1;
constexpr long kLkIqLimitRawMax = 2048;

MotorConfig ParseMotor(const std::string& name, const ConfigSection& m, const MotorContext& ctx) {
  MotorConfig c;
  c.name = name;
  const std::string protocol = m.String("protocol", {"dm_mit", "dji_c620", "lk_tech"});
  c.bus = m.String("bus");
  bool bus_found = false;
  for (const auto& b : ctx.buses) bus_found = bus_found || b.name == c.bus;
  if (!bus_found && ctx.buses_known) m.Reject("bus", c.bus, "no such bus in can.buses");
  const double direction = m.Number("direction", Range::Closed(-1.0, 1.0));
  if (direction != 1.0 && direction != -1.0) {
    m.Reject("direction", common::FormatNumber(direction), "must be 1 or -1");
  }
  c.direction = direction;
  c.zero_offset_rad = m.NumberOr("zero_offset_rad", 0.0, Range::Closed(-7.0, 7.0));
  c.watchdog_s = m.Number("watchdog_s", Range::Closed(0.001, 1.0));
  if (ctx.rate_known) RequireTwoPeriods(m, "watchdog_s", c.watchdog_s, ctx.loop_rate_hz);
  if (m.Bad("protocol")) {
    m.MarkAllRead();  // collecting mode: which keys belong to the motor depends on its protocol
    return c;
  }
  // The bound of a value checked against `key`: `value`, or `widest` when `key` is bad.
  auto bound = [&m](const char* key, double value, double widest) {
    return m.Bad(key) ? widest : value;
  };
  if (protocol == "dm_mit") {
    c.protocol = Protocol::kDmMit;
    c.model = m.String("model", {"DM-J4310-2EC", "DM-J8009-2EC", "DM-H6215"});
    c.device_id = static_cast<int>(m.Integer("can_id", 1, 0x7FE));
    c.command_id = static_cast<std::uint32_t>(c.device_id);
    c.feedback_id = static_cast<std::uint32_t>(m.Integer("master_id", 1, 0x7FE));
    if (c.feedback_id == c.command_id && !m.Bad("can_id")) {
      m.Reject("master_id", Hex(c.feedback_id), "must differ from can_id");
    }
    c.dm_limits.position_max_rad = m.Number("position_max_rad", Range::Positive(100.0));
    c.dm_limits.velocity_max_radps = m.Number("velocity_max_radps", Range::Positive(1000.0));
    c.dm_limits.torque_max_nm = m.Number("torque_max_nm", Range::Positive(kDmTorqueMaxNm));
    c.torque_limit_nm = m.Number(
        "torque_limit_nm",
        Range::Positive(bound("torque_max_nm", c.dm_limits.torque_max_nm, kDmTorqueMaxNm)));
    c.comm_timeout_s = m.Number("comm_timeout_s", Range::Closed(0.0, 10.0));
    if (c.comm_timeout_s != 0.0 && ctx.rate_known)
      RequireTwoPeriods(m, "comm_timeout_s", c.comm_timeout_s, ctx.loop_rate_hz);
  } else if (protocol == "dji_c620") {
    c.protocol = Protocol::kDjiC620;
    c.model = m.String("model", {"M3508"});
    c.device_id = static_cast<int>(m.Integer("esc_id", 1, 8));
    c.command_id = DjiCommandId(c.device_id);
    c.feedback_id = DjiFeedbackId(c.device_id);
    c.gear_ratio = m.Number("gear_ratio", Range::Positive(100.0));
    c.torque_constant_nm_per_a =
        m.Number("torque_constant_nm_per_a", Range::Positive(kTorqueConstantMaxNmPerA));
    c.torque_limit_nm = m.Number(
        "torque_limit_nm", Range::Positive(kC620CurrentMaxA * bound("torque_constant_nm_per_a",
                                                                    c.torque_constant_nm_per_a,
                                                                    kTorqueConstantMaxNmPerA)));
    c.feedback_rate_hz = m.NumberOr("feedback_rate_hz", 1000.0, Range::Positive(1000.0));
    if (!m.Bad("feedback_rate_hz"))
      RequireTwoPeriods(m, "watchdog_s", c.watchdog_s, c.feedback_rate_hz, "feedback_rate_hz");
  } else {
    c.protocol = Protocol::kLkTech;
    c.model = m.String("model", {"MF9025"});
    c.device_id = static_cast<int>(m.Integer("motor_id", 1, 32));
    c.command_id = LkFrameId(c.device_id);
    c.feedback_id = c.command_id;
    c.torque_constant_nm_per_a =
        m.Number("torque_constant_nm_per_a", Range::Positive(kTorqueConstantMaxNmPerA));
    c.amps_per_lsb = m.Number("amps_per_lsb", Range::Positive(kLkAmpsPerLsbMax));
    c.iq_limit_raw = static_cast<std::int16_t>(m.Integer("iq_limit_raw", 1, kLkIqLimitRawMax));
    c.torque_limit_nm =
        m.Number("torque_limit_nm",
                 Range::Positive(
                     bound("iq_limit_raw", c.iq_limit_raw, static_cast<double>(kLkIqLimitRawMax)) *
                     bound("amps_per_lsb", c.amps_per_lsb, kLkAmpsPerLsbMax) *
                     bound("torque_constant_nm_per_a", c.torque_constant_nm_per_a,
                           kTorqueConstantMaxNmPerA)));
  }
  m.Finish();
  return c;
}

void CheckIds(const ConfigSection& motors_section, const std::vector<MotorConfig>& motors) {
  // Every identifier on the wire must have one meaning per bus: a DM feedback ID equal to a
  // DJI feedback ID (or to another motor's command ID) would be decoded as the wrong motor.
  std::map<std::pair<std::string, std::uint32_t>, std::string> owner;
  std::set<std::pair<std::string, int>> dji_esc;
  for (const auto& m : motors) {
    const ConfigSection ms = motors_section.Section(m.name);
    // Collecting mode: a motor's IDs are unknown with a bad protocol, and on no bus with a bad bus.
    if (ms.Bad("protocol") || ms.Bad("bus")) continue;
    auto claim = [&](std::uint32_t id, const char* key, bool shared_group) {
      if (ms.Bad(key)) return;  // collecting mode: a placeholder ID
      const auto k = std::make_pair(m.bus, id);
      const auto it = owner.find(k);
      if (it != owner.end() && !(shared_group && it->second.rfind("dji-group:", 0) == 0)) {
        ms.Reject(key, Hex(id),
                  "CAN id " + Hex(id) + " on bus '" + m.bus + "' already used by " + it->second);
        return;  // the ID keeps its first owner
      }
      owner[k] = shared_group ? "dji-group:" + m.name : "motor '" + m.name + "'";
    };
    switch (m.protocol) {
      case Protocol::kDmMit:
        claim(m.command_id, "can_id", false);
        claim(m.feedback_id, "master_id", false);
        break;
      case Protocol::kDjiC620:
        if (!ms.Bad("esc_id") && !dji_esc.insert({m.bus, m.device_id}).second) {
          ms.Reject("esc_id", std::to_string(m.device_id),
                    "ESC id already used on bus '" + m.bus + "'");
        }
        claim(m.command_id, "esc_id", true);
        claim(m.feedback_id, "esc_id", false);
        break;
      case Protocol::kLkTech:
        claim(m.command_id, "motor_id", false);
        break;
    }
    if (m.protocol == Protocol::kDmMit && m.feedback_id == kDmRegisterId) {
      ms.Reject("master_id", Hex(m.feedback_id), "0x7FF is the Damiao register ID");
    }
  }
}

CanConfig Parse(const ConfigSection& section, bool check_load) {
  CanConfig c;
  c.loop_rate_hz = section.Number("loop_rate_hz", Range::Closed(10.0, 4000.0));
  c.max_bus_load = section.NumberOr("max_bus_load", 0.8, Range::Closed(0.1, 1.0));
  c.command_timeout_s =
      section.NumberOr("command_timeout_s", 4.0 / c.loop_rate_hz, Range::Closed(0.0, 1.0));
  const bool rate_known = !section.Bad("loop_rate_hz");  // collecting mode: else a placeholder
  if (rate_known)
    RequireTwoPeriods(section, "command_timeout_s", c.command_timeout_s, c.loop_rate_hz);
  const ConfigSection buses = section.Section("buses");
  std::set<std::string> interfaces;
  for (const auto& name : buses.Keys()) {
    const ConfigSection b = buses.Section(name);
    BusConfig bus;
    bus.name = name;
    bus.interface = b.String("interface");
    if (bus.interface.empty() || bus.interface.size() > 15) {
      b.Reject("interface", bus.interface, "must be a Linux interface name of 1..15 characters");
    }
    if (!b.Bad("interface") && !interfaces.insert(bus.interface).second) {
      b.Reject("interface", bus.interface, "interface used by two buses");
    }
    bus.bitrate_bps = b.Number("bitrate_bps", Range::Closed(10'000.0, 1'000'000.0));
    b.Finish();
    c.buses.push_back(bus);
  }
  if (c.buses.empty()) section.Reject("buses", "{}", "at least one bus is required");
  const MotorContext context{c.buses, !c.buses.empty(), c.loop_rate_hz, rate_known};
  const ConfigSection motors = section.Section("motors");
  for (const auto& name : motors.Keys())
    c.motors.push_back(ParseMotor(name, motors.Section(name), context));
  for (auto& m : c.motors) m.command_timeout_s = c.command_timeout_s;
  if (c.motors.empty()) section.Reject("motors", "{}", "at least one motor is required");
  CheckIds(motors, c.motors);
  section.Finish();
  if (check_load) {
    for (const auto& load : c.ComputeBusLoads()) {
      if (load.load_worst_case > c.max_bus_load) {
        std::ostringstream msg;
        msg << "bus '" << load.bus << "' would carry " << load.frames_per_s
            << " frames/s = " << std::lround(load.load_worst_case * 100.0)
            << " % load (worst-case bit stuffing) at loop_rate_hz " << c.loop_rate_hz
            << ", above the allowed " << std::lround(c.max_bus_load * 100.0)
            << " %: lower the rate or split the motors over more buses";
        section.Reject("loop_rate_hz", common::FormatNumber(c.loop_rate_hz), msg.str());
      }
    }
  }
  return c;
}

}  // namespace

std::string_view ToString(Protocol protocol) noexcept {
  switch (protocol) {
    case Protocol::kDmMit:
      return "dm_mit";
    case Protocol::kDjiC620:
      return "dji_c620";
    case Protocol::kLkTech:
      return "lk_tech";
  }
  return "unknown";
}

CanConfig CanConfig::FromConfig(const ConfigSection& section) { return Parse(section, true); }

CanConfig CanConfig::FromConfigUnchecked(const ConfigSection& section) {
  return Parse(section, false);
}

BusLoad ComputeBusLoad(const BusConfig& bus, const std::vector<MotorConfig>& motors,
                       double loop_rate_hz) {
  BusLoad load;
  load.bus = bus.name;
  std::set<std::uint32_t> dji_groups;
  for (const auto& m : motors) {
    if (m.bus != bus.name) continue;
    switch (m.protocol) {
      case Protocol::kDmMit:
      case Protocol::kLkTech:  // one command + one reply per cycle
        load.tx_frames_per_s += loop_rate_hz;
        load.rx_frames_per_s += loop_rate_hz;
        break;
      case Protocol::kDjiC620:  // shared group command, feedback streams on its own
        dji_groups.insert(m.command_id);
        load.rx_frames_per_s += m.feedback_rate_hz;
        break;
    }
  }
  load.tx_frames_per_s += static_cast<double>(dji_groups.size()) * loop_rate_hz;
  load.frames_per_s = load.tx_frames_per_s + load.rx_frames_per_s;
  load.load_nominal = load.frames_per_s * FrameBitsNominal(8) / bus.bitrate_bps;
  load.load_worst_case = load.frames_per_s * FrameBitsWorstCase(8) / bus.bitrate_bps;
  return load;
}

std::vector<BusLoad> CanConfig::ComputeBusLoads() const {
  std::vector<BusLoad> loads;
  for (const auto& b : buses) loads.push_back(ComputeBusLoad(b, motors, loop_rate_hz));
  return loads;
}

const MotorConfig* CanConfig::FindMotor(std::string_view name) const {
  for (const auto& m : motors) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

const BusConfig* CanConfig::FindBus(std::string_view name) const {
  for (const auto& b : buses) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

const BusConfig* CanConfig::FindBusByInterface(std::string_view interface) const {
  for (const auto& b : buses) {
    if (b.interface == interface) return &b;
  }
  return nullptr;
}

std::vector<MotorConfig> CanConfig::MotorsOnBus(std::string_view bus) const {
  std::vector<MotorConfig> out;
  for (const auto& m : motors) {
    if (m.bus == bus) out.push_back(m);
  }
  return out;
}

}  // namespace wheelleg::drivers
