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
#include "plot.hpp"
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
    WriteLogCsv(log, f);
    err << "wheelleg log csv: " << log.record_count << " records, " << log.fields.size()
        << " fields -> " << cl.Get("out") << "\n";
  } else {
    WriteLogCsv(log, out);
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
    WriteLogCsv(log, f);
  }
  const std::string x_name = log.FieldIndex("time_s") >= 0 ? "time_s" : log.fields[0].name;
  std::map<std::string, std::vector<std::size_t>> groups;
  for (std::size_t f = 0; f < log.fields.size(); ++f) {
    const std::string& name = log.fields[f].name;
    if (name == x_name) continue;
    groups[name.substr(0, name.find('_'))].push_back(f);
  }
  std::vector<PlotFigure> figures;
  std::vector<std::string> pngs;
  for (const auto& [group, fields] : groups) {
    PlotFigure fig;
    fig.png = (dir / (group + ".png")).string();
    fig.title = group;
    fig.panel_height_px = 160;
    for (std::size_t f : fields) {
      const auto& fld = log.fields[f];
      fig.panels.push_back(
          {fld.name + " [" + fld.unit + "]", {{csv.string(), x_name, fld.name, fld.name, false}}});
    }
    pngs.push_back(fig.png);
    figures.push_back(std::move(fig));
  }
  if (std::string e = RenderPlots(figures, dir / "plot.gp", dir / "gnuplot.log"); !e.empty()) {
    err << "wheelleg log plot: " << e << "\n";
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
