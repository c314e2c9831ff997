#include "wheelleg/mpc/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace wheelleg::mpc {
namespace {

State Rk4Step(const dynamics::WheelLegModel& model, const State& x, const Input& u,
              double leg_length_m, double dt_s) {
  State k1, k2, k3, k4;
  model.Dynamics(x, u, leg_length_m, &k1);
  model.Dynamics(x + 0.5 * dt_s * k1, u, leg_length_m, &k2);
  model.Dynamics(x + 0.5 * dt_s * k2, u, leg_length_m, &k3);
  model.Dynamics(x + dt_s * k3, u, leg_length_m, &k4);
  return x + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

int Steps(double span_s, double step_s) { return static_cast<int>(std::lround(span_s / step_s)); }

}  // namespace

const char* ToString(ControllerKind kind) { return kind == ControllerKind::kMpc ? "mpc" : "lqr"; }

SolveTimeStats SolveTimeStats::From(std::vector<double> times_s) {
  SolveTimeStats s;
  if (times_s.empty()) return s;
  std::sort(times_s.begin(), times_s.end());
  const std::size_t n = times_s.size();
  s.median_s = n % 2 ? times_s[n / 2] : 0.5 * (times_s[n / 2 - 1] + times_s[n / 2]);
  s.p99_s = times_s[std::min(
      n - 1, static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(n))) - 1)];
  s.max_s = times_s.back();
  return s;
}

ClosedLoopResult RunClosedLoop(const dynamics::WheelLegModel& model,
                               const dynamics::WheelLegLimits& limits, const lqr::LqrDesign& design,
                               const State& x0, const ClosedLoopOptions& options) {
  const dynamics::WheelLegParams& p = model.params();
  const double l_start = std::isnan(options.leg_length_m)
                             ? 0.5 * (p.leg_length_min_m + p.leg_length_max_m)
                             : options.leg_length_m;
  const double l_end = std::isnan(options.leg_length_end_m) ? l_start : options.leg_length_end_m;
  for (double l : {l_start, l_end}) {
    if (!(l >= p.leg_length_min_m && l <= p.leg_length_max_m)) {
      throw std::invalid_argument(
          "closed loop: leg length " + std::to_string(l) + " m outside the model range [" +
          std::to_string(p.leg_length_min_m) + ", " + std::to_string(p.leg_length_max_m) + "]");
    }
  }
  if (!(options.plant_step_s > 0.0 && options.duration_s > 0.0 && options.delay_s >= 0.0 &&
        options.mpc_period_s >= options.plant_step_s)) {
    throw std::invalid_argument(
        "closed loop: need plant_step_s > 0, duration_s > 0, delay_s >= 0, "
        "mpc_period_s >= plant_step_s");
  }
  if (!x0.allFinite()) throw std::invalid_argument("closed loop: non-finite initial state");
  const double dt = options.plant_step_s;
  const int steps = Steps(options.duration_s, dt);
  const int solve_every = std::max(1, Steps(options.mpc_period_s, dt));
  const int delay_steps = Steps(options.delay_s, dt);

  std::unique_ptr<MpcController> mpc;
  if (options.controller == ControllerKind::kMpc) {
    MpcOptions mo = options.mpc;
    mo.solve_period_s = solve_every * dt;
    mpc = std::make_unique<MpcController>(model, limits, design, mo);
    mpc->WarmUp(l_start);
  }
  // LQR gain for the kLqr controller, re-designed when the leg length moved by > 0.5 mm.
  lqr::WheelLegGain k_lqr = lqr::WheelLegGain::Zero();
  double k_leg_m = -1.0;
  auto lqr_gain = [&](double l) {
    if (std::abs(l - k_leg_m) > 5e-4) {
      const lqr::RiccatiResult r = lqr::DesignWheelLegLqr(model, l, design, 0.0);
      if (!r.ok()) throw std::invalid_argument("closed loop: LQR design failed: " + r.message);
      k_lqr = r.K;
      k_leg_m = l;
    }
    return k_lqr;
  };

  ClosedLoopResult result;
  State x = x0;
  std::deque<Input> pipeline(static_cast<std::size_t>(delay_steps), Input::Zero());
  Input u0 = Input::Zero();
  Gain k_mpc = Gain::Zero();
  State x_solve = x0;
  bool use_lqr_now = options.controller == ControllerKind::kLqr;
  int last_status = -1;
  double last_outside_s = 0.0;
  bool ever_outside = false;
  double speed_sum = 0.0;
  int speed_count = 0;
  for (int i = 0; i <= steps; ++i) {
    const double t = i * dt;
    const double leg = l_start + (l_end - l_start) * (t / options.duration_s);
    const State x_ref = ReferenceState(options.reference, t);
    // Bookkeeping on the state at t.
    result.max_abs_theta_rad = std::max(result.max_abs_theta_rad, std::abs(x(0)));
    result.max_abs_pitch_rad = std::max(result.max_abs_pitch_rad, std::abs(x(4)));
    if (std::abs(x(0)) > options.settle_band_rad || std::abs(x(4)) > options.settle_band_rad) {
      last_outside_s = t;
      ever_outside = true;
    }
    if (t > options.duration_s - 1.0) {
      speed_sum += x(3);
      ++speed_count;
    }
    if (!x.allFinite() || std::abs(x(0)) > options.fall_angle_rad ||
        std::abs(x(4)) > options.fall_angle_rad) {
      result.fell = true;
      break;
    }
    if (i == steps) break;
    // Controller.
    Input u;
    if (mpc) {
      if (i % solve_every == 0) {
        MpcReference ref = options.reference;
        ref.position_m = x_ref(dynamics::WheelLegIndex::kX);
        const MpcSolution& s = mpc->Solve(x, ref, leg);
        result.solve_times_s.push_back(s.solve_time_s);
        result.iterations.push_back(s.iterations);
        last_status = static_cast<int>(s.status);
        use_lqr_now = s.fallback;
        u0 = s.u0;
        x_solve = x;
        k_mpc = s.has_sensitivity && options.sensitivity_feedback ? s.k_mpc : Gain::Zero();
        u = u0;  // the LQR law with the reference on a fallback (MpcController::Finish)
      } else if (use_lqr_now) {
        u = LqrLawInput(mpc->lqr_gain(), x, x_ref, limits);
      } else {
        u = SensitivityLawInput(u0, k_mpc, x, x_solve, limits);
      }
    } else {
      u = LqrLawInput(lqr_gain(leg), x, x_ref, limits);
    }
    pipeline.push_back(u);
    const Input applied = pipeline.front();
    pipeline.pop_front();
    if (options.keep_log) result.log.push_back({t, x, applied, leg, last_status});
    x = Rk4Step(model, x, applied, leg, dt);
  }
  result.final_state = x;
  result.mean_speed_last_second_mps = speed_count ? speed_sum / speed_count : 0.0;
  if (!result.fell) {
    result.settle_time_s = ever_outside ? last_outside_s + dt : 0.0;
    if (result.settle_time_s > options.duration_s - 1e-9) {
      result.settle_time_s = std::numeric_limits<double>::quiet_NaN();
    }
  }
  const bool at_rest = std::abs(x(1)) < 10 * options.settle_band_rad &&
                       std::abs(x(5)) < 10 * options.settle_band_rad;
  result.recovered = !result.fell && !std::isnan(result.settle_time_s) && at_rest;
  if (mpc) {
    result.solves = mpc->solves();
    result.fallbacks = mpc->total_fallbacks();
    result.fallback_counts = mpc->fallback_counts();
  }
  return result;
}

double MaxRecoverableTheta0(const dynamics::WheelLegModel& model,
                            const dynamics::WheelLegLimits& limits, const lqr::LqrDesign& design,
                            const ClosedLoopOptions& options, double theta_max_rad,
                            double resolution_rad) {
  auto recovers = [&](double theta0) {
    State x0 = State::Zero();
    x0(0) = theta0;
    ClosedLoopOptions o = options;
    o.keep_log = false;
    return RunClosedLoop(model, limits, design, x0, o).recovered;
  };
  if (recovers(theta_max_rad)) return theta_max_rad;
  double lo = 0.0, hi = theta_max_rad;
  if (!recovers(resolution_rad)) return 0.0;
  lo = resolution_rad;
  while (hi - lo > resolution_rad) {
    const double mid = 0.5 * (lo + hi);
    (recovers(mid) ? lo : hi) = mid;
  }
  return lo;
}

std::string ClosedLoopLogCsv(const std::vector<ClosedLoopSample>& log) {
  std::ostringstream os;
  os.precision(9);
  os << "t_s,theta_rad,dtheta_radps,x_m,dx_mps,phi_rad,dphi_radps,T_nm,Tp_nm,leg_length_m,"
        "mpc_status\n";
  for (const ClosedLoopSample& s : log) {
    os << s.t_s;
    for (int i = 0; i < kNx; ++i) os << ',' << s.x(i);
    os << ',' << s.u(0) << ',' << s.u(1) << ',' << s.leg_length_m << ',' << s.mpc_status << '\n';
  }
  return os.str();
}

}  // namespace wheelleg::mpc
