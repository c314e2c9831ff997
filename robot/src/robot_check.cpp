#include "wheelleg/robot/robot_check.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

#include "robot_build.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/lqr/sampled_loop.hpp"

namespace wheelleg::robot {
namespace {

using common::FormatNumber;

/// Delays searched for the margin: up to 10 loop periods.
constexpr double kMaxDelayPeriods = 10.0;

void CheckBusLoads(const RobotConfig& c, RobotCheckReport* r) {
  r->bus_loads = c.can.ComputeBusLoads();
  r->max_bus_load = c.can.max_bus_load;
  for (const auto& load : r->bus_loads) {
    if (load.load_worst_case > c.can.max_bus_load) {
      std::ostringstream msg;
      msg << c.file << ": can.loop_rate_hz = " << FormatNumber(c.can.loop_rate_hz) << ": bus '"
          << load.bus << "' would carry " << load.frames_per_s
          << " frames/s = " << std::lround(load.load_worst_case * 100.0)
          << " % load (worst-case bit stuffing), above can.max_bus_load = "
          << std::lround(c.can.max_bus_load * 100.0)
          << " %: lower the rate or split the motors over more buses";
      r->problems.push_back(msg.str());
    }
  }
}

GainMarginSample MarginAt(const dynamics::WheelLegModel& model, const lqr::GainSchedule& s,
                          double l0, double period_s) {
  dynamics::WheelLegStateMatrix a;
  dynamics::WheelLegInputMatrix b;
  model.Linearize(l0, &a, &b);
  const lqr::WheelLegGain k = s.Evaluate(l0);  // the fitted K, as exported
  const lqr::SampledLoopMargin m =
      lqr::SampledLoopMarginOf(a, b, k, period_s, kMaxDelayPeriods * period_s);
  GainMarginSample out;
  out.leg_length_m = l0;
  out.spectral_radius = m.spectral_radius;
  out.delay_margin_s = m.delay_margin_s;
  out.delay_margin_capped = m.delay_margin_capped;
  return out;
}

void CheckGains(const RobotConfig& c, GainDesign design, RobotCheckReport* r) {
  const double period = c.loop_period_s();
  r->loop_period_s = period;
  const dynamics::WheelLegModel model(c.dynamics);
  lqr::GainScheduleOptions opt;
  opt.degree = c.lqr.fit_degree;
  opt.step_m = c.lqr.schedule_step_m;
  opt.dt_s = design == GainDesign::kLoopRate ? period : 0.0;
  const lqr::GainScheduleResult res = lqr::ComputeGainSchedule(model, c.lqr, opt);
  const std::string what =
      std::string("the exported LQR gain schedule (") +
      (design == GainDesign::kLoopRate ? "DARE at the loop period " : "continuous-time CARE, ") +
      (design == GainDesign::kLoopRate ? FormatNumber(period) + " s" : std::string("")) +
      (design == GainDesign::kLoopRate
           ? ""
           : "held over the loop period " + FormatNumber(period) + " s") +
      ", degree-" + std::to_string(opt.degree) + " fit)";
  if (!res.ok) {
    r->problems.push_back(c.file + ": lqr: " + what + " cannot be designed: " + res.message);
    return;
  }
  const lqr::GainSchedule& s = res.schedule;
  for (double l0 : s.leg_lengths_m) r->gain_margins.push_back(MarginAt(model, s, l0, period));
  // Dense check of the fit between the samples (1 mm), spectral radius only.
  const double lo = c.dynamics.leg_length_min_m, hi = c.dynamics.leg_length_max_m;
  const int n = std::max(2, static_cast<int>(std::ceil((hi - lo) / 0.001)));
  double worst_rho = -1.0, worst_l0 = lo;
  for (int i = 0; i <= n; ++i) {
    const double l0 = lo + (hi - lo) * i / n;
    dynamics::WheelLegStateMatrix a;
    dynamics::WheelLegInputMatrix b;
    model.Linearize(l0, &a, &b);
    const double rho = lqr::SampledLoopSpectralRadius(a, b, s.Evaluate(l0), period, 0.0);
    if (rho > worst_rho) {
      worst_rho = rho;
      worst_l0 = l0;
    }
  }
  for (const auto& g : r->gain_margins) {
    if (g.spectral_radius > worst_rho) {
      worst_rho = g.spectral_radius;
      worst_l0 = g.leg_length_m;
    }
  }
  const bool grid_point_new =
      std::none_of(r->gain_margins.begin(), r->gain_margins.end(),
                   [&](const GainMarginSample& g) { return g.leg_length_m == worst_l0; });
  if (grid_point_new) {
    r->gain_margins.push_back(MarginAt(model, s, worst_l0, period));
    std::sort(r->gain_margins.begin(), r->gain_margins.end(),
              [](const GainMarginSample& x, const GainMarginSample& y) {
                return x.leg_length_m < y.leg_length_m;
              });
  }
  if (!(worst_rho < 1.0)) {
    double from = hi, to = lo;
    for (const auto& g : r->gain_margins) {
      if (!(g.spectral_radius < 1.0)) {
        from = std::min(from, g.leg_length_m);
        to = std::max(to, g.leg_length_m);
      }
    }
    std::ostringstream msg;
    msg << c.file << ": lqr: " << what << " is UNSTABLE at the loop rate "
        << FormatNumber(c.can.loop_rate_hz)
        << " Hz: spectral radius of Ad - Bd K(L0) = " << FormatNumber(worst_rho)
        << " at L0 = " << FormatNumber(worst_l0) << " m";
    if (from <= to)
      msg << " (>= 1 for L0 in [" << FormatNumber(from) << ", " << FormatNumber(to)
          << "] m among the samples)";
    msg << ": design the gains at the loop period (wheelleg gains, the default)";
    r->problems.push_back(msg.str());
  }
}

RobotCheckReport Check(
    const std::string& source, GainDesign design,
    const std::function<common::ConfigSection(std::vector<std::string>*)>& load) {
  RobotCheckReport r;
  r.source = source;
  r.design = design;
  std::optional<common::ConfigSection> root;
  try {
    root = load(&r.problems);
  } catch (const common::ConfigError& e) {
    internal::ProblemSink(&r.problems).Add(e.what());
    return r;
  }
  internal::ProblemSink sink(&r.problems);
  r.config = internal::Build(*root, &sink);
  if (!r.config) return r;
  CheckBusLoads(*r.config, &r);
  CheckGains(*r.config, design, &r);
  return r;
}

}  // namespace

RobotCheckReport CheckRobotFile(const std::string& path, GainDesign design) {
  return Check(path, design, [&](std::vector<std::string>* problems) {
    return common::ConfigSection::LoadFile(path, problems);
  });
}

RobotCheckReport CheckRobotText(const std::string& yaml_text, const std::string& source_name,
                                GainDesign design) {
  return Check(source_name, design, [&](std::vector<std::string>* problems) {
    return common::ConfigSection::FromString(yaml_text, source_name, problems);
  });
}

}  // namespace wheelleg::robot
