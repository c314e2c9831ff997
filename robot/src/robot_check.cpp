#include "wheelleg/robot/robot_check.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <numbers>
#include <sstream>

#include "robot_build.hpp"
#include "wheelleg/common/config_section.hpp"
#include "wheelleg/kinematics/five_bar.hpp"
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

// The operating region inside the five-bar workspace: every leg length of the range at every hip
// angle |phi0 - pi/2| <= limits.theta_max_rad (the leg angle at an upright body) should have an
// IK solution inside the joint limits, away from the knee singularity. A WARNING: theta_max_rad
// is a planning bound of the lumped model, and short legs of both presets cannot swing that far.
void CheckOperatingRegion(const RobotConfig& c, RobotCheckReport* r) {
  const kinematics::FiveBar leg(c.five_bar.params);
  const double lo = c.dynamics.leg_length_min_m, hi = c.dynamics.leg_length_max_m;
  const double tmax = c.limits.theta_max_rad;
  int bad = 0, total = 0;
  double bad_l0 = 0.0, bad_theta = 0.0;
  kinematics::FiveBarStatus bad_status = kinematics::FiveBarStatus::kOk;
  constexpr int kL = 40, kT = 20;
  for (int i = 0; i <= kL; ++i) {
    for (int k = 0; k <= kT; ++k) {
      const double l0 = lo + (hi - lo) * i / kL;
      const double theta = -tmax + 2.0 * tmax * k / kT;
      kinematics::JointVector q;
      const auto st = leg.Inverse(l0, std::numbers::pi / 2.0 + theta, &q);
      ++total;
      if (st != kinematics::FiveBarStatus::kOk) {
        if (bad++ == 0) {
          bad_l0 = l0;
          bad_theta = theta;
          bad_status = st;
        }
      }
    }
  }
  if (bad > 0) {
    // The hip-angle range (phi0 - pi/2) the shortest leg does reach, for the message.
    double a_min = 0.0, a_max = 0.0;
    bool any = false;
    for (int k = -400; k <= 400; ++k) {
      const double alpha = 1.5 * k / 400.0;
      kinematics::JointVector q;
      if (leg.Inverse(lo, std::numbers::pi / 2.0 + alpha, &q) != kinematics::FiveBarStatus::kOk) {
        continue;
      }
      a_min = any ? std::min(a_min, alpha) : alpha;
      a_max = any ? std::max(a_max, alpha) : alpha;
      any = true;
    }
    std::ostringstream msg;
    msg << std::setprecision(3) << c.file << ": five_bar: " << bad << " of " << total
        << " poses of the operating region (L0 in dynamics.leg_length_range_m, hip angle "
        << "phi0 - pi/2 within +-limits.theta_max_rad = " << tmax
        << " rad) are outside the joint limits or singular, e.g. L0 = " << bad_l0 << " m at "
        << bad_theta << " rad: " << kinematics::ToString(bad_status);
    if (any) msg << "; the shortest leg reaches hip angles [" << a_min << ", " << a_max << "] rad";
    r->warnings.push_back(msg.str());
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
  const std::string design_text =
      design == GainDesign::kLoopRate
          ? "DARE at the loop period " + FormatNumber(period) + " s"
          : "continuous-time CARE, held over the loop period " + FormatNumber(period) + " s";
  const std::string what = "the exported LQR gain schedule (" + design_text + ", degree-" +
                           std::to_string(opt.degree) + " fit)";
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
    root->CollectProblems(&r.problems);  // every problem of every section, not the first
  } catch (const common::ConfigError& e) {
    internal::ProblemSink(&r.problems).Add(e.what());
    return r;
  }
  internal::ProblemSink sink(&r.problems);
  r.config = internal::Build(*root, &sink);
  if (!r.config) return r;
  CheckBusLoads(*r.config, &r);
  CheckOperatingRegion(*r.config, &r);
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
