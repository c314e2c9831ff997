// `wheelleg gains`: the LQR gain schedule K(L0) of a robot, fitted and exported for firmware.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>

#include "command_line.hpp"
#include "commands.hpp"
#include "wheelleg/lqr/wheel_leg_lqr.hpp"
#include "wheelleg/robot/robot_config.hpp"

namespace wheelleg::apps {

namespace {

const char* const kStateLabels[6] = {"theta", "dtheta", "x", "dx", "phi", "dphi"};

// Writes the schedule and its fit as data and renders a 2 x 6 grid with gnuplot.
bool PlotSchedule(const lqr::GainSchedule& s, const std::string& robot_name,
                  const std::string& png_path, std::ostream& err) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("wheelleg_plot_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream samples(dir / "samples.dat");
    for (std::size_t t = 0; t < s.leg_lengths_m.size(); ++t) {
      samples << s.leg_lengths_m[t];
      for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 6; ++j) samples << ' ' << s.gains[t](i, j);
      }
      samples << '\n';
    }
    std::ofstream fit(dir / "fit.dat");
    const double lo = s.leg_lengths_m.front(), hi = s.leg_lengths_m.back();
    for (int t = 0; t <= 200; ++t) {
      const double l0 = lo + (hi - lo) * t / 200.0;
      const lqr::WheelLegGain k = s.Evaluate(l0);
      fit << l0;
      for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 6; ++j) fit << ' ' << k(i, j);
      }
      fit << '\n';
    }
    std::ofstream gp(dir / "plot.gp");
    gp << "set terminal pngcairo noenhanced size 1800,700 font ',9'\n"
       << "set output '" << png_path << "'\n"
       << "set multiplot layout 2,6 title 'LQR gain schedule K(L0), robot " << robot_name
       << ": samples (points) and degree-" << s.degree << " fit (line); u = -K x'\n"
       << "set key off\nset grid\nset xlabel 'L0 [m]'\n";
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 6; ++j) {
        const int col = 2 + i * 6 + j;
        gp << "set title 'K(" << (i == 0 ? "T" : "Tp") << ", " << kStateLabels[j] << ")'\n"
           << "plot '" << (dir / "samples.dat").string() << "' using 1:" << col
           << " with points pt 7 ps 0.6, '" << (dir / "fit.dat").string() << "' using 1:" << col
           << " with lines lw 2\n";
      }
    }
    gp << "unset multiplot\n";
  }
  const std::string cmd =
      "gnuplot " + (dir / "plot.gp").string() + " 2>" + (dir / "gnuplot.log").string();
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::ifstream log(dir / "gnuplot.log");
    err << "wheelleg gains: gnuplot failed (is gnuplot installed? scripts/wheelleg setup): "
        << std::string(std::istreambuf_iterator<char>(log), {}) << "\n";
  }
  std::filesystem::remove_all(dir);
  return rc == 0;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw UsageError("cannot write '" + path + "'");
  f << text;
  if (!f) throw UsageError("cannot write '" + path + "'");
}

}  // namespace

int RunGains(Args args, std::ostream& out, std::ostream& err) {
  CommandLine cl(
      "wheelleg gains --robot FILE [--out gains.json] [--header gains.h] [flags]",
      "LQR gain schedule K(L0) over the robot's leg-length range: K at every sample by\n"
      "discrete-time DARE (ZOH) at the robot's loop period 1 / can.loop_rate_hz (the rate it\n"
      "runs at; --dt for another period, --continuous for the seed's CARE), a polynomial fit of "
      "each entry with its maximum relative\n"
      "error (checked at the samples and the mid-points), exported as JSON and as a C header\n"
      "of float arrays with an evaluation function for MCU firmware.",
      {{"robot", "FILE", "robot file, e.g. config/dm_balance.yaml", "", true},
       {"out", "FILE", "write the schedule as JSON", "", false},
       {"header", "FILE", "write the C header", "", false},
       {"degree", "N", "polynomial degree of the fit, 1..6", "the robot file's lqr.fit_degree",
        false},
       {"step", "M", "sample spacing in metres", "the robot file's lqr.schedule_step_m", false},
       {"dt", "S", "discrete-time design at this sample time",
        "the loop period 1 / can.loop_rate_hz", false},
       {"continuous", "", "continuous-time CARE design, as the seed (not for a sampled loop)", "",
        false},
       {"plot", "PNG", "plot each K entry against L0 (gnuplot)", "", false},
       {"json", "", "print the schedule JSON on stdout", "", false}});
  if (!cl.Parse(args, out)) return 0;
  const robot::RobotConfig cfg = robot::LoadRobotConfig(cl.Get("robot"));
  lqr::GainScheduleOptions opt;
  opt.degree = static_cast<int>(cl.IntegerOr("degree", cfg.lqr.fit_degree, 1, 6));
  opt.step_m = cl.NumberOr("step", cfg.lqr.schedule_step_m, common::Range::Closed(1e-4, 0.1));
  if (cl.Has("continuous") && cl.Has("dt"))
    throw UsageError("give at most one of --dt and --continuous");
  opt.dt_s = cl.Has("continuous")
                 ? 0.0
                 : cl.NumberOr("dt", cfg.loop_period_s(), common::Range::Positive(1.0));
  const lqr::GainScheduleResult res =
      lqr::ComputeGainSchedule(dynamics::WheelLegModel(cfg.dynamics), cfg.lqr, opt);
  if (!res.ok) {
    err << "wheelleg gains: " << res.message << "\n";
    return 1;
  }
  lqr::GainSchedule s = res.schedule;
  s.loop_period_s = cfg.loop_period_s();
  const std::string json = lqr::GainScheduleToJson(s, cfg.lqr, cfg.name);
  if (cl.Has("out")) WriteFile(cl.Get("out"), json);
  if (cl.Has("header"))
    WriteFile(cl.Get("header"), lqr::GainScheduleToCHeader(s, cfg.lqr, cfg.name));
  bool plotted = true;
  if (cl.Has("plot")) plotted = PlotSchedule(s, cfg.name, cl.Get("plot"), err);
  if (cl.Has("json")) {
    out << json;
  } else {
    double worst = -std::numeric_limits<double>::infinity();
    for (double e : s.worst_real_eig) worst = std::max(worst, e);
    out << "robot " << cfg.name << ": " << s.leg_lengths_m.size() << " LQR designs over L0 = ["
        << s.leg_lengths_m.front() << ", " << s.leg_lengths_m.back() << "] m ("
        << (opt.dt_s > 0
                ? "discrete DARE, dt = " + common::FormatNumber(opt.dt_s) + " s" +
                      (opt.dt_s == cfg.loop_period_s()
                           ? " = the loop period (can.loop_rate_hz " +
                                 common::FormatNumber(cfg.can.loop_rate_hz) + ")"
                           : " (loop period " + common::FormatNumber(cfg.loop_period_s()) + " s)")
                : "continuous CARE, loop period " + common::FormatNumber(cfg.loop_period_s()) +
                      " s")
        << "), all stable; " << (opt.dt_s > 0 ? "max |eig|" : "max Re(eig)") << " = " << worst
        << "\n"
        << "degree-" << s.degree << " fit: max relative error " << 100.0 * s.max_relative_fit_error
        << " % (entry K[" << s.worst_entry_row << "][" << s.worst_entry_col << "])\n";
    if (cl.Has("out")) out << "wrote " << cl.Get("out") << "\n";
    if (cl.Has("header")) out << "wrote " << cl.Get("header") << "\n";
    if (cl.Has("plot") && plotted) out << "wrote " << cl.Get("plot") << "\n";
  }
  return plotted ? 0 : 1;
}

}  // namespace wheelleg::apps
