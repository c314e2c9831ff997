// `wheelleg log csv|plot LOG`: turns a binary cycle log (runtime/cycle_log.hpp, format in
// docs/runtime.md section 6) into CSV or PNG plots (gnuplot). A truncated or corrupt log is an
// error naming the byte offset (exit 1).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "command_line.hpp"
#include "commands.hpp"
#include "wheelleg/runtime/cycle_log.hpp"

namespace wheelleg::apps {
namespace {

using runtime::LogFieldType;
using runtime::ParsedLog;

const char* kUsage =
    "usage: wheelleg log csv LOG [--out FILE]\n"
    "       wheelleg log plot LOG --out DIR";

/// LOG (the first argument, not a flag) and the flags after it.
std::pair<std::string, Args> SplitLog(Args args, const std::string& action) {
  if (args.empty() || args[0].rfind("--", 0) == 0) {
    if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) return {"", args};
    throw UsageError(action + ": missing LOG (a binary cycle log)\n" + kUsage);
  }
  return {args[0], args.subspan(1)};
}

ParsedLog Load(const std::string& path) {
  runtime::LogParseResult r = runtime::ReadLogFile(path);
  if (!r.ok) throw std::runtime_error(r.error);
  return std::move(r.log);
}

void WriteCsv(const ParsedLog& log, std::ostream& out) {
  for (std::size_t f = 0; f < log.fields.size(); ++f) out << (f ? "," : "") << log.fields[f].name;
  out << "\n" << std::setprecision(17);
  for (std::size_t i = 0; i < log.record_count; ++i) {
    for (std::size_t f = 0; f < log.fields.size(); ++f) {
      if (f) out << ",";
      if (log.fields[f].type == LogFieldType::kUint64) {
        out << log.words[i * log.fields.size() + f];
      } else {
        out << log.Value(i, f);
      }
    }
    out << "\n";
  }
}

int RunCsv(Args args, std::ostream& out, std::ostream& err) {
  auto [path, rest] = SplitLog(args, "csv");
  CommandLine cl("wheelleg log csv LOG [flags]",
                 "Writes every record of LOG as CSV (a header line of field names).",
                 {{"out", "FILE", "write the CSV here instead of stdout", "", false}});
  if (!cl.Parse(rest, out)) return 0;
  const ParsedLog log = Load(path);
  if (cl.Has("out")) {
    std::ofstream f(cl.Get("out"));
    if (!f) throw UsageError("--out: cannot write '" + cl.Get("out") + "'");
    WriteCsv(log, f);
    err << "wheelleg log csv: " << log.record_count << " records, " << log.fields.size()
        << " fields -> " << cl.Get("out") << "\n";
  } else {
    WriteCsv(log, out);
  }
  return 0;
}

/// Plot groups: fields grouped by the text before their first '_' (imu, left, est, cmd, ...);
/// the x axis is time_s if present, else cycle.
int RunPlot(Args args, std::ostream& out, std::ostream& err) {
  auto [path, rest] = SplitLog(args, "plot");
  CommandLine cl("wheelleg log plot LOG [flags]",
                 "One PNG per field group (imu, left, right, est, cmd, out, mpc, ...), each field "
                 "against time, rendered by gnuplot.",
                 {{"out", "DIR", "directory for the PNGs (created)", "", true}});
  if (!cl.Parse(rest, out)) return 0;
  const ParsedLog log = Load(path);
  const std::filesystem::path dir = cl.Get("out");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw UsageError("--out: cannot create '" + dir.string() + "': " + ec.message());
  const std::filesystem::path csv = dir / "log.csv";
  {
    std::ofstream f(csv);
    if (!f) throw UsageError("--out: cannot write '" + csv.string() + "'");
    WriteCsv(log, f);
  }
  int x = log.FieldIndex("time_s");
  if (x < 0) x = 0;
  std::map<std::string, std::vector<int>> groups;
  for (std::size_t f = 0; f < log.fields.size(); ++f) {
    if (static_cast<int>(f) == x) continue;
    const std::string& name = log.fields[f].name;
    groups[name.substr(0, name.find('_'))].push_back(static_cast<int>(f));
  }
  std::ostringstream gp;
  gp << "set datafile separator ','\nset grid\nunset key\n";
  std::vector<std::string> pngs;
  for (const auto& [group, fields] : groups) {
    const std::string png = (dir / (group + ".png")).string();
    pngs.push_back(png);
    gp << "set terminal pngcairo size 900," << 60 + 160 * fields.size() << "\n"
       << "set output '" << png << "'\n"
       << "set multiplot layout " << fields.size() << ",1 title '" << group << "'\n";
    for (int f : fields) {
      const auto& fld = log.fields[f];
      gp << "set ylabel '" << fld.name << " [" << fld.unit << "]' noenhanced\n"
         << "plot '" << csv.string() << "' every ::1 using " << x + 1 << ":" << f + 1
         << " with lines\n";
    }
    gp << "unset multiplot\nset output\n";
  }
  const std::filesystem::path script = dir / "plot.gp";
  std::ofstream(script) << gp.str();
  const std::string cmd = "gnuplot " + script.string() + " 2>" + (dir / "gnuplot.log").string();
  if (std::system(cmd.c_str()) != 0) {
    std::ifstream log_file(dir / "gnuplot.log");
    err << "wheelleg log plot: gnuplot failed (is gnuplot-nox installed? scripts/wheelleg setup): "
        << std::string(std::istreambuf_iterator<char>(log_file), {}) << "\n";
    return 1;
  }
  for (const auto& p : pngs) out << p << "\n";
  err << "wheelleg log plot: " << log.record_count << " records, " << pngs.size() << " plots in "
      << dir.string() << "\n";
  return 0;
}

}  // namespace

int RunLog(Args args, std::ostream& out, std::ostream& err) {
  if (args.empty()) throw UsageError(std::string("missing action csv|plot\n") + kUsage);
  if (args[0] == "--help" || args[0] == "-h") {
    out << kUsage << "\n\nTurns a binary cycle log of the controller into CSV or PNG plots.\n";
    return 0;
  }
  if (args[0] == "csv") return RunCsv(args.subspan(1), out, err);
  if (args[0] == "plot") return RunPlot(args.subspan(1), out, err);
  throw UsageError("unknown action '" + args[0] + "' (csv, plot)");
}

}  // namespace wheelleg::apps
