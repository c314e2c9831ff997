// wheelleg can: bus planning and bring-up tools for the CAN motors (drivers module).
//   wheelleg can budget --robot R [--json]
//   wheelleg can decode FILE --robot R [--json]
//   wheelleg can enable|disable|zero|read-limits --bus can0 --motor dm:1 [--robot R]
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "command_line.hpp"
#include "commands.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/drivers/can_config.hpp"
#include "wheelleg/drivers/candump_log.hpp"
#include "wheelleg/drivers/dm_codec.hpp"
#include "wheelleg/drivers/socketcan.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::apps {
namespace {

using drivers::CanConfig;

const char* kUsage =
    "usage: wheelleg can <action> [flags]\n\n"
    "  budget        frames per second and load per bus for the configured motors\n"
    "  decode FILE   decode a candump log (candump -l) into SI units, one line per frame\n"
    "  enable        send DM enable (FF..FC) to one motor and show its reply\n"
    "  disable       send DM disable (FF..FD)\n"
    "  zero          set the current position as zero (FF..FE; not saved to flash)\n"
    "  read-limits   read PMAX/VMAX/TMAX, TIMEOUT and CTRL_MODE registers\n\n"
    "See wheelleg can <action> --help.\n";

/// Loads the robot file's `can` section; the other top-level sections belong to other modules.
// The whole robot file is validated by the one loader (robot/), whatever the subcommand reads;
// `can budget` reports an overloaded bus instead of refusing the file.
CanConfig LoadCan(const std::string& path, bool check_bus_load = true) {
  return robot::LoadRobotConfig(path, {.check_bus_load = check_bus_load}).can;
}

std::string Percent(double fraction) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << fraction * 100.0 << " %";
  return s.str();
}

int RunBudget(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl("wheelleg can budget --robot FILE [--json]",
                 "Frames per second and bus load (111-bit nominal, 135-bit worst-case stuffed "
                 "frames) per bus at the configured loop rate. Exit 1 if a bus is above "
                 "can.max_bus_load (default 80 %).",
                 {{"robot", "FILE", "robot YAML with a can: section", "", true},
                  {"json", "", "machine-readable output", "", false}});
  if (!cl.Parse(args, out)) return 0;
  const CanConfig config = LoadCan(cl.Get("robot"), /*check_bus_load=*/false);
  const auto loads = config.ComputeBusLoads();
  bool over = false;
  nlohmann::json j;
  j["robot"] = cl.Get("robot");
  j["loop_rate_hz"] = config.loop_rate_hz;
  j["max_bus_load"] = config.max_bus_load;
  j["buses"] = nlohmann::json::array();
  for (const auto& l : loads) {
    const drivers::BusConfig* bus = config.FindBus(l.bus);
    const bool bus_over = l.load_worst_case > config.max_bus_load;
    over = over || bus_over;
    j["buses"].push_back({{"bus", l.bus},
                          {"interface", bus->interface},
                          {"bitrate_bps", bus->bitrate_bps},
                          {"motors", config.MotorsOnBus(l.bus).size()},
                          {"tx_frames_per_s", l.tx_frames_per_s},
                          {"rx_frames_per_s", l.rx_frames_per_s},
                          {"frames_per_s", l.frames_per_s},
                          {"load_nominal", l.load_nominal},
                          {"load_worst_case", l.load_worst_case},
                          {"ok", !bus_over}});
  }
  j["ok"] = !over;
  if (cl.Has("json")) {
    out << j.dump() << "\n";
  } else {
    out << "loop rate " << config.loop_rate_hz << " Hz, limit " << Percent(config.max_bus_load)
        << " (worst-case bit stuffing)\n";
    for (const auto& b : j["buses"]) {
      out << "  bus " << b["bus"].get<std::string>() << " (" << b["interface"].get<std::string>()
          << ", " << b["bitrate_bps"].get<double>() / 1000.0 << " kbit/s, " << b["motors"]
          << " motors): " << b["frames_per_s"].get<double>() << " frames/s ("
          << b["tx_frames_per_s"].get<double>() << " tx, " << b["rx_frames_per_s"].get<double>()
          << " rx), load " << Percent(b["load_nominal"].get<double>()) << " nominal, "
          << Percent(b["load_worst_case"].get<double>()) << " worst case"
          << (b["ok"].get<bool>() ? "" : "  OVERLOADED") << "\n";
    }
  }
  if (over) {
    err << "wheelleg can budget: at least one bus is above " << Percent(config.max_bus_load)
        << ": lower can.loop_rate_hz or split the motors over more buses\n";
    return 1;
  }
  return 0;
}

// `can decode` input limits: a candump line is < 80 bytes; a longer one is reported and
// skipped; a file with no line break in kMaxSkipBytes is not a candump log (stops /dev/zero).
constexpr std::size_t kMaxLineBytes = 256;
constexpr std::size_t kMaxSkipBytes = 1 << 20;
constexpr std::size_t kMaxMessages = 20;  // malformed-line messages printed; the rest counted
constexpr std::size_t kMaxEchoBytes = 80;

/// The text as printable ASCII: other bytes as \xNN, cut after `max_bytes` input bytes.
std::string Escaped(std::string_view line, std::size_t max_bytes = kMaxEchoBytes) {
  std::string out;
  for (std::size_t i = 0; i < line.size() && i < max_bytes; ++i) {
    const auto c = static_cast<unsigned char>(line[i]);
    if (c >= 0x20 && c < 0x7F && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", c);
      out += buf;
    }
  }
  if (line.size() > max_bytes) out += "...";
  return out;
}

/// Reads a file line by line with read(2): errors are errors (not end of file), lines are
/// bounded. Not real-time code.
class LineReader {
 public:
  explicit LineReader(const std::string& path) : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {
    if (fd_ < 0) error_ = std::strerror(errno);
  }
  ~LineReader() {
    if (fd_ >= 0) ::close(fd_);
  }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;
  enum class Result { kLine, kTooLong, kEnd, kError };
  /// kLine: *line holds it (no '\n'); kTooLong: a line over kMaxLineBytes was skipped (its
  /// first bytes in *line); kError: error() says why (read failure, or no line break).
  Result Next(std::string* line) {
    line->clear();
    bool too_long = false;
    std::size_t skipped = 0;
    while (true) {
      if (pos_ == len_) {
        if (eof_) break;
        const ssize_t n = ::read(fd_, buf_, sizeof buf_);
        if (n < 0) {
          if (errno == EINTR) continue;
          error_ = std::string("read error: ") + std::strerror(errno);
          return Result::kError;
        }
        if (n == 0) {
          eof_ = true;
          break;
        }
        pos_ = 0;
        len_ = static_cast<std::size_t>(n);
      }
      const char c = buf_[pos_++];
      if (c == '\n') return too_long ? Result::kTooLong : Result::kLine;
      if (line->size() < kMaxLineBytes) {
        *line += c;
      } else {
        too_long = true;
        if (++skipped > kMaxSkipBytes) {
          error_ =
              "no line break in " + std::to_string(kMaxSkipBytes) + " bytes: not a candump log";
          return Result::kError;
        }
      }
    }
    if (too_long) return Result::kTooLong;
    return line->empty() ? Result::kEnd : Result::kLine;  // a last line without '\n'
  }
  [[nodiscard]] bool ok() const { return fd_ >= 0; }
  [[nodiscard]] const std::string& error() const { return error_; }

 private:
  int fd_;
  char buf_[65536];
  std::size_t pos_ = 0;
  std::size_t len_ = 0;
  bool eof_ = false;
  std::string error_;
};

int RunDecode(Args args, std::ostream& out, std::ostream& err) {
  std::vector<std::string> rest(args.begin(), args.end());
  std::string file;
  if (!rest.empty() && rest[0].rfind("--", 0) != 0 && rest[0] != "-h") {
    file = rest[0];
    rest.erase(rest.begin());
  }
  CommandLine cl("wheelleg can decode FILE --robot ROBOT [--json]",
                 "Decodes every frame of a candump log ('(1700000000.000000) can0 "
                 "201#1FFF03E8...') for the motors configured in ROBOT, one line per frame. "
                 "--json: one JSON object per line with keys t, bus, id, motor, kind and the "
                 "decoded fields in SI units (joint sense: direction and zero_offset_rad of "
                 "can.motors). Positions are multi-turn, unwrapped per motor from its first "
                 "frame in the log, as the drivers' MotorBus does (DM feedback wraps at "
                 "+-position_max_rad, DJI/LK encoders at one turn). Malformed lines (also lines "
                 "over 256 bytes) are "
                 "reported on stderr with their line number, non-printable bytes as \\xNN, the "
                 "first 20 only (exit 1); frames with unknown IDs are decoded as kind "
                 "unknown_id. An unreadable file (or one with no line break in 1 MiB) is an "
                 "error (exit 1).",
                 {{"robot", "FILE", "robot YAML with a can: section", "", true},
                  {"json", "", "one JSON object per frame", "", false}});
  if (!cl.Parse(rest, out)) return 0;
  if (file.empty())
    throw UsageError("missing the candump log FILE (wheelleg can decode FILE --robot R)");
  drivers::FrameDecoder decoder(LoadCan(cl.Get("robot")));
  LineReader in(file);
  if (!in.ok()) {
    err << "wheelleg can decode: cannot open '" << Escaped(file) << "': " << in.error() << "\n";
    return 1;
  }
  const bool json = cl.Has("json");
  std::string line;
  std::size_t line_no = 0, frames = 0, malformed = 0;
  auto report = [&](const std::string& problem, const std::string& text) {
    if (++malformed <= kMaxMessages) {
      // The parser quotes pieces of the line in its message: escaped too.
      err << Escaped(file) << ":" << line_no << ": " << Escaped(problem, 2 * kMaxEchoBytes) << ": '"
          << Escaped(text) << "'\n";
    } else if (malformed == kMaxMessages + 1) {
      err << Escaped(file) << ": more malformed lines: counted, not shown\n";
    }
  };
  while (true) {
    const LineReader::Result r = in.Next(&line);
    if (r == LineReader::Result::kEnd) break;
    if (r == LineReader::Result::kError) {
      err << "wheelleg can decode: '" << Escaped(file) << "' after line " << line_no << ": "
          << in.error() << "\n";
      return 1;
    }
    ++line_no;
    if (r == LineReader::Result::kTooLong) {
      report("line longer than " + std::to_string(kMaxLineBytes) + " bytes", line);
      continue;
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::string problem;
    const auto parsed = drivers::ParseCandumpLine(line, &problem);
    if (!parsed) {
      report(problem, line);
      continue;
    }
    ++frames;
    const drivers::DecodedFrame d = decoder.Decode(parsed->interface, parsed->frame);
    std::ostringstream id;
    id << "0x" << std::hex << std::uppercase << std::setw(3) << std::setfill('0')
       << parsed->frame.id;
    if (json) {
      nlohmann::json j;
      j["t"] = parsed->time_s;
      j["bus"] = d.bus;
      j["id"] = id.str();
      j["motor"] = d.motor.empty() ? nlohmann::json(nullptr) : nlohmann::json(d.motor);
      j["kind"] = d.kind;
      for (const auto& [k, v] : d.fields) j[k] = v;
      for (const auto& [k, v] : d.labels) j[k] = v;
      if (!d.problem.empty()) j["problem"] = d.problem;
      out << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    } else {
      out << std::fixed << std::setprecision(6) << parsed->time_s << " " << Escaped(d.bus) << " "
          << id.str() << " " << (d.motor.empty() ? "-" : d.motor) << " " << d.kind;
      out << std::defaultfloat << std::setprecision(6);
      for (const auto& [k, v] : d.labels) out << " " << k << "=" << v;
      for (const auto& [k, v] : d.fields) out << " " << k << "=" << v;
      if (!d.problem.empty()) out << " (" << Escaped(d.problem) << ")";
      out << "\n";
    }
  }
  err << "wheelleg can decode: " << frames << " frames, " << decoder.bad_frames()
      << " unknown or invalid, " << malformed << " malformed lines";
  if (malformed > kMaxMessages) err << " (first " << kMaxMessages << " shown)";
  err << "\n";
  return malformed == 0 ? 0 : 1;
}

/// --motor dm:N or a configured motor name -> (CAN_ID, MST_ID, limits).
struct DmTarget {
  std::uint32_t can_id = 0;
  std::uint32_t master_id = 0;
  drivers::DmLimits limits;
  std::string name;
};

DmTarget ResolveDm(const CommandLine& cl) {
  DmTarget t;
  const std::string motor = cl.Get("motor");
  std::optional<CanConfig> config;
  if (cl.Has("robot")) config = LoadCan(cl.Get("robot"));
  if (motor.rfind("dm:", 0) == 0) {
    t.can_id = static_cast<std::uint32_t>(
        ParseNumber(motor.substr(3), "--motor dm:N", common::Range::Closed(1, 0x7FE)));
    if (std::floor(t.can_id) != t.can_id) throw UsageError("--motor dm:N: N must be an integer");
  } else if (config) {
    const drivers::MotorConfig* m = config->FindMotor(motor);
    if (m == nullptr || m->protocol != drivers::Protocol::kDmMit) {
      throw UsageError("--motor " + motor + ": not a dm_mit motor in " + cl.Get("robot"));
    }
    t.can_id = m->command_id;
  } else {
    throw UsageError("--motor " + motor +
                     ": expected dm:N (N = the motor's CAN_ID) or a motor name with --robot");
  }
  if (config) {
    for (const auto& m : config->motors) {
      const drivers::BusConfig* b = config->FindBus(m.bus);
      if (m.protocol == drivers::Protocol::kDmMit && m.command_id == t.can_id &&
          b->interface == cl.Get("bus")) {
        t.master_id = m.feedback_id;
        t.limits = m.dm_limits;
        t.name = m.name;
      }
    }
  }
  if (cl.Has("master-id")) {
    t.master_id = static_cast<std::uint32_t>(cl.Integer("master-id", 1, 0x7FE));
  }
  if (t.master_id == 0) {
    throw UsageError(
        "the motor's MST_ID is unknown: give --master-id or --robot with this motor on --bus " +
        cl.Get("bus"));
  }
  return t;
}

int RunDmTool(const std::string& action, Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl("wheelleg can " + action +
                     " --bus IFACE --motor dm:N [--master-id ID] [--robot FILE] [--json]",
                 "Talks to one Damiao motor over SocketCAN and prints its reply. --motor dm:N "
                 "is the motor's CAN_ID (or a motor name from --robot). The reply comes on the "
                 "motor's MST_ID (from --robot or --master-id).",
                 {{"bus", "IFACE", "SocketCAN interface, e.g. can0", "", true},
                  {"motor", "dm:N|NAME", "target motor", "", true},
                  {"master-id", "ID", "the motor's MST_ID (feedback ID)", "", false},
                  {"robot", "FILE", "robot YAML: MST_ID and P/V/T maxima of the motor", "", false},
                  {"timeout-ms", "MS", "wait per reply", "100", false},
                  {"json", "", "machine-readable output", "", false}});
  if (!cl.Parse(args, out)) return 0;
  const DmTarget t = ResolveDm(cl);
  const double timeout_ms = cl.NumberOr("timeout-ms", 100.0, common::Range::Closed(1.0, 10000.0));
  auto bus = drivers::SocketCanTransport::Open(cl.Get("bus"), {.filter_ids = {t.master_id}});
  nlohmann::json j;
  j["bus"] = cl.Get("bus");
  j["can_id"] = t.can_id;
  j["master_id"] = t.master_id;
  if (!t.name.empty()) j["motor"] = t.name;

  auto wait_reply = [&](const std::function<bool(const drivers::CanFrame&)>& accept,
                        drivers::CanFrame* reply) {
    const std::int64_t deadline =
        drivers::MonotonicNowNs() + static_cast<std::int64_t>(timeout_ms * 1e6);
    while (bus->Receive(deadline, reply) == drivers::ReceiveStatus::kFrame) {
      if (accept(*reply)) return true;
    }
    return false;
  };
  auto send = [&](const drivers::CanFrame& f) {
    const drivers::SendStatus s = bus->Send(f);
    if (s != drivers::SendStatus::kOk) {
      throw std::runtime_error("sending on " + cl.Get("bus") + " failed (" +
                               (s == drivers::SendStatus::kQueueFull
                                    ? "TX queue full: is anything ACKing? motor powered?"
                                    : "send error") +
                               ")");
    }
  };

  if (action == "read-limits") {
    const std::pair<const char*, drivers::DmRegister> regs[] = {
        {"position_max_rad", drivers::DmRegister::kPositionMax},
        {"velocity_max_radps", drivers::DmRegister::kVelocityMax},
        {"torque_max_nm", drivers::DmRegister::kTorqueMax},
        {"timeout_raw", drivers::DmRegister::kTimeout},
        {"control_mode", drivers::DmRegister::kControlMode}};
    bool all = true;
    for (const auto& [key, reg] : regs) {
      const auto rid = static_cast<std::uint8_t>(reg);  // a lambda cannot capture a binding (C++20)
      drivers::CanFrame f;
      (void)drivers::EncodeDmRegisterRead(t.can_id, rid, &f);
      send(f);
      drivers::CanFrame r;
      const bool ok = wait_reply(
          [&](const drivers::CanFrame& c) {
            drivers::DmRegisterReply rep;
            return drivers::LooksLikeDmRegisterReply(c, t.can_id) &&
                   drivers::DecodeDmRegisterReply(c, &rep) == drivers::DecodeStatus::kOk &&
                   rep.rid == rid;
          },
          &r);
      if (!ok) {
        j[key] = nullptr;
        all = false;
        continue;
      }
      drivers::DmRegisterReply rep;
      (void)drivers::DecodeDmRegisterReply(r, &rep);
      j[key] = rep.value;
    }
    if (!j["timeout_raw"].is_null()) j["timeout_s"] = j["timeout_raw"].get<double>() * 50e-6;
    if (cl.Has("json")) {
      out << j.dump() << "\n";
    } else {
      for (const auto& [k, v] : j.items()) out << k << " = " << v.dump() << "\n";
    }
    if (!all)
      err << "wheelleg can read-limits: no reply to some register reads within " << timeout_ms
          << " ms\n";
    return all ? 0 : 1;
  }

  const drivers::DmSpecial code = action == "enable"    ? drivers::DmSpecial::kEnable
                                  : action == "disable" ? drivers::DmSpecial::kDisable
                                                        : drivers::DmSpecial::kSaveZero;
  drivers::CanFrame f;
  (void)drivers::EncodeDmSpecial(t.can_id, code, &f);
  send(f);
  drivers::CanFrame r;
  drivers::DmFeedback fb;
  const bool ok = wait_reply(
      [&](const drivers::CanFrame& c) {
        return !drivers::LooksLikeDmRegisterReply(c, t.can_id) &&
               drivers::DecodeDmFeedback(c, t.limits, &fb) == drivers::DecodeStatus::kOk;
      },
      &r);
  j["action"] = action;
  if (!ok) {
    j["reply"] = nullptr;
    if (cl.Has("json")) out << j.dump() << "\n";
    err << "wheelleg can " << action << ": no reply from CAN_ID " << t.can_id << " on MST_ID "
        << t.master_id << " within " << timeout_ms << " ms (powered? IDs right? bitrate?)\n";
    return 1;
  }
  j["status"] = std::string(drivers::ToString(fb.status));
  j["position_rad"] = fb.position_rad;
  j["velocity_radps"] = fb.velocity_radps;
  j["torque_nm"] = fb.torque_nm;
  j["mos_temperature_c"] = fb.mos_temperature_c;
  j["rotor_temperature_c"] = fb.rotor_temperature_c;
  if (cl.Has("json")) {
    out << j.dump() << "\n";
  } else {
    out << action << " CAN_ID " << t.can_id << ": status " << j["status"].get<std::string>()
        << ", position " << fb.position_rad << " rad, velocity " << fb.velocity_radps
        << " rad/s, torque " << fb.torque_nm << " N*m, T_mos " << fb.mos_temperature_c
        << " degC, T_rotor " << fb.rotor_temperature_c
        << " degC (motor frame, no direction applied)\n";
  }
  const bool expected =
      (code == drivers::DmSpecial::kEnable)    ? fb.status == drivers::DmStatus::kEnabled
      : (code == drivers::DmSpecial::kDisable) ? fb.status == drivers::DmStatus::kDisabled
                                               : true;
  if (!expected)
    err << "wheelleg can " << action << ": motor reports status " << j["status"].get<std::string>()
        << "\n";
  return expected ? 0 : 1;
}

}  // namespace

int RunCan(Args args, std::ostream& out, std::ostream& err) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    out << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string& action = args[0];
  const Args rest = args.subspan(1);
  if (action == "budget") return RunBudget(rest, out, err);
  if (action == "decode") return RunDecode(rest, out, err);
  if (action == "enable" || action == "disable" || action == "zero" || action == "read-limits") {
    return RunDmTool(action, rest, out, err);
  }
  throw UsageError("unknown action '" + action +
                   "' (budget, decode, enable, disable, zero, read-limits)");
}

}  // namespace wheelleg::apps
