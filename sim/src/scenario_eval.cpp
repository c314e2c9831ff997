// Success criteria of a scenario on the monitored samples (scenario_runner.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "wheelleg/sim/scenario_runner.hpp"

namespace wheelleg::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// In kFallen the runtime zeroes the torques (ModeConfig::zero_torque_s, 0.2 s by default):
/// checked from one CAN cycle after the transition to this long after it. DM motors output
/// -1/2 LSB for a zero command (-0.013 N*m on a DM8009), hence the bound.
constexpr double kZeroTorqueWindow_s = 0.15;
constexpr double kZeroTorqueBound_nm = 0.05;

std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

bool IsDown(runtime::Mode m) {
  return m == runtime::Mode::kFallen || m == runtime::Mode::kSafeStop;
}

void Add(ScenarioResult* r, std::string name, double value, double limit, bool pass,
         std::string detail) {
  r->criteria.push_back({std::move(name), value, limit, pass, std::move(detail)});
}

}  // namespace

double SettleTime(const std::vector<ScenarioSample>& samples, double t_ref, double t_end,
                  double pitch_tol_rad, double speed_tol_mps, double hold_s) {
  // Walk backwards from t_end: the settled interval is the last run of samples within tolerance.
  double t_settled = kNaN;
  double t_last = kNaN;
  for (auto it = samples.rbegin(); it != samples.rend(); ++it) {
    if (it->t_s > t_end) continue;
    if (it->t_s < t_ref) break;
    if (std::isnan(t_last)) t_last = it->t_s;
    const bool ok = std::abs(it->pitch_rad) <= pitch_tol_rad &&
                    std::abs(it->dx_mps - it->cmd_speed_mps) <= speed_tol_mps && !IsDown(it->mode);
    if (!ok) break;
    t_settled = it->t_s;
  }
  if (std::isnan(t_settled) || t_last - t_settled < hold_s) return kNaN;
  return t_settled - t_ref;
}

ScenarioResult EvaluateScenario(const Scenario& sc, const std::vector<ScenarioSample>& samples,
                                double loop_closure_max_m, SimStatus sim_status,
                                const std::string& sim_message, const PlannedJump& planned) {
  ScenarioResult r;
  r.scenario = sc.name;
  r.loop_closure_max_m = loop_closure_max_m;
  r.sim_status = sim_status;
  r.sim_message = sim_message;
  const ScenarioCriteria& c = sc.success;
  if (samples.empty()) {
    Add(&r, "samples", 0.0, 1.0, false, "no control cycle ran");
    r.failure = r.criteria.back().detail;
    return r;
  }
  const ScenarioSample& first = samples.front();
  const ScenarioSample& last = samples.back();
  const double t_end = last.t_s;
  r.final_mode = last.mode;
  r.travel_m = last.x_m - first.x_m;
  r.yaw_change_rad = last.yaw_rad - first.yaw_rad;
  r.final_leg_length_m = last.leg_length_m;

  double speed_sq = 0.0, torque_sq = 0.0;
  double fall_t = kNaN, balance_t = kNaN;
  for (const auto& s : samples) {
    if (s.t_s >= c.check_from_s)
      r.max_abs_pitch_rad = std::max(r.max_abs_pitch_rad, std::abs(s.pitch_rad));
    const double e = s.dx_mps - s.cmd_speed_mps;
    speed_sq += e * e;
    torque_sq += s.torque_sq_sum_nm2 / 6.0;
    r.max_torque_nm = std::max(r.max_torque_nm, s.torque_abs_max_nm);
    if (IsDown(s.mode) && std::isnan(fall_t)) fall_t = s.t_s;
    if (s.mode == runtime::Mode::kBalance && std::isnan(balance_t)) balance_t = s.t_s;
    const bool in_window =
        c.max_speed_error_mps ? (s.t_s >= c.speed_from_s && s.t_s <= c.speed_to_s) : true;
    if (in_window) r.max_speed_error_mps = std::max(r.max_speed_error_mps, std::abs(e));
  }
  const double n = static_cast<double>(samples.size());
  r.rms_speed_error_mps = std::sqrt(speed_sq / n);
  r.rms_torque_nm = std::sqrt(torque_sq / n);
  r.settle_time_s = SettleTime(samples, sc.LastEventTime(), t_end, c.settle_pitch_rad,
                               c.settle_speed_mps, c.settle_hold_s);

  // Always: the plant ran without a MuJoCo warning or error, the loop stayed closed, and the run
  // reached its end.
  Add(&r, "mujoco", sim_status == SimStatus::kOk ? 0.0 : 1.0, 0.0, sim_status == SimStatus::kOk,
      sim_status == SimStatus::kOk
          ? "no MuJoCo warning"
          : "MuJoCo: " + std::string(ToString(sim_status)) + ": " + sim_message);
  Add(&r, "max_loop_closure_m", loop_closure_max_m, c.max_loop_closure_m,
      loop_closure_max_m <= c.max_loop_closure_m,
      "five-bar loop closure max " + Fmt(loop_closure_max_m * 1e3) + " mm (bound " +
          Fmt(c.max_loop_closure_m * 1e3) + " mm)");
  const double dt_end = sc.duration_s - t_end;
  const bool completed = sim_status == SimStatus::kOk && dt_end < 0.05;
  Add(&r, "duration_s", t_end, sc.duration_s, completed,
      "ran " + Fmt(t_end) + " of " + Fmt(sc.duration_s) + " s");

  if (c.fall_expected) {
    const bool fell = last.mode == runtime::Mode::kFallen;
    Add(&r, "fall_expected", fell ? 1.0 : 0.0, 1.0, fell,
        fell ? "ended in fallen (at " + Fmt(fall_t) + " s)"
             : "expected a fall, ended in " + std::string(runtime::ToString(last.mode)));
    if (fell) {
      double zero_max = 0.0;
      for (const auto& s : samples) {
        if (s.t_s > fall_t + 0.005 && s.t_s <= fall_t + kZeroTorqueWindow_s) {
          zero_max = std::max(zero_max, s.torque_abs_max_nm);
        }
      }
      Add(&r, "torques_zeroed", zero_max, kZeroTorqueBound_nm, zero_max <= kZeroTorqueBound_nm,
          "largest torque in the first " + Fmt(kZeroTorqueWindow_s) + " s after the fall " +
              Fmt(zero_max) + " N*m");
    }
  } else {
    const bool fell = !std::isnan(fall_t);
    Add(&r, "no_fall", fell ? fall_t : 0.0, 0.0, !fell,
        fell ? "entered fallen/safe_stop at " + Fmt(fall_t) + " s" : "never fallen");
  }
  if (c.max_abs_pitch_rad) {
    Add(&r, "max_abs_pitch_rad", r.max_abs_pitch_rad, *c.max_abs_pitch_rad,
        r.max_abs_pitch_rad <= *c.max_abs_pitch_rad,
        "max |pitch| " + Fmt(r.max_abs_pitch_rad) + " rad (bound " + Fmt(*c.max_abs_pitch_rad) +
            ", from " + Fmt(c.check_from_s) + " s)");
  }
  if (c.final_mode) {
    const bool ok = last.mode == *c.final_mode;
    Add(&r, "final_mode", static_cast<double>(last.mode), static_cast<double>(*c.final_mode), ok,
        "final mode " + std::string(runtime::ToString(last.mode)) + " (expected " +
            std::string(runtime::ToString(*c.final_mode)) + ")");
  }
  if (c.balance_by_s) {
    const bool ok = !std::isnan(balance_t) && balance_t <= *c.balance_by_s;
    Add(&r, "balance_by_s", balance_t, *c.balance_by_s, ok,
        std::isnan(balance_t)
            ? "never reached balance"
            : "balance at " + Fmt(balance_t) + " s (bound " + Fmt(*c.balance_by_s) + " s)");
  }
  if (c.settle_time_s) {
    const bool ok = !std::isnan(r.settle_time_s) && r.settle_time_s <= *c.settle_time_s;
    Add(&r, "settle_time_s", r.settle_time_s, *c.settle_time_s, ok,
        std::isnan(r.settle_time_s)
            ? "not settled (|pitch| <= " + Fmt(c.settle_pitch_rad) + " rad, |dx - cmd| <= " +
                  Fmt(c.settle_speed_mps) + " m/s for " + Fmt(c.settle_hold_s) + " s)"
            : "settled " + Fmt(r.settle_time_s) + " s after the last event (bound " +
                  Fmt(*c.settle_time_s) + " s)");
  }
  if (c.max_speed_error_mps) {
    Add(&r, "max_speed_error_mps", r.max_speed_error_mps, *c.max_speed_error_mps,
        r.max_speed_error_mps <= *c.max_speed_error_mps,
        "max |dx - cmd| " + Fmt(r.max_speed_error_mps) + " m/s over [" + Fmt(c.speed_from_s) +
            ", " + Fmt(c.speed_to_s) + "] s (bound " + Fmt(*c.max_speed_error_mps) + ")");
  }
  if (c.min_travel_m) {
    const bool ok =
        *c.min_travel_m >= 0 ? r.travel_m >= *c.min_travel_m : r.travel_m <= *c.min_travel_m;
    Add(&r, "min_travel_m", r.travel_m, *c.min_travel_m, ok,
        "travelled " + Fmt(r.travel_m) + " m (needed " + Fmt(*c.min_travel_m) + " m)");
  }
  if (c.min_yaw_change_rad) {
    const double yaw = std::abs(r.yaw_change_rad);
    Add(&r, "min_yaw_change_rad", yaw, *c.min_yaw_change_rad, yaw >= *c.min_yaw_change_rad,
        "turned " + Fmt(yaw) + " rad (needed " + Fmt(*c.min_yaw_change_rad) + " rad)");
  }
  if (c.max_leg_length_error_m) {
    std::vector<double> times;
    for (const auto& cmd : sc.commands) {
      if (cmd.leg_length_m) times.push_back(cmd.at_s);
    }
    double worst = 0.0;
    for (std::size_t i = 0; i < times.size(); ++i) {
      const double from = times[i] + c.leg_settle_s;
      const double to = i + 1 < times.size() ? times[i + 1] : t_end + 1.0;
      for (const auto& s : samples) {
        if (s.t_s >= from && s.t_s < to) {
          worst = std::max(worst, std::abs(s.leg_length_m - s.cmd_leg_length_m));
        }
      }
    }
    Add(&r, "max_leg_length_error_m", worst, *c.max_leg_length_error_m,
        !times.empty() && worst <= *c.max_leg_length_error_m,
        times.empty()
            ? "no leg-length command in the scenario"
            : "max |L0 - cmd| " + Fmt(worst * 1e3) + " mm, " + Fmt(c.leg_settle_s) +
                  " s after each command (bound " + Fmt(*c.max_leg_length_error_m * 1e3) + " mm)");
  }

  // Jump (planner:): truth events from the floor force, the CoM rise against the plan's, and
  // balance after the touch-down.
  if (sc.planner) {
    double com0 = kNaN, x0 = kNaN, zero_since = kNaN, apex = -1e300;
    bool jumped = false;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const ScenarioSample& s = samples[i];
      if (s.mode == runtime::Mode::kJump) {
        r.jump_peak_torque_nm = std::max(
            std::isnan(r.jump_peak_torque_nm) ? 0.0 : r.jump_peak_torque_nm, s.torque_abs_max_nm);
      }
      if (!jumped) {
        if (s.mode == runtime::Mode::kJump) {
          jumped = true;
          const ScenarioSample& before = i > 0 ? samples[i - 1] : s;
          com0 = before.com_height_m;
          x0 = before.x_m;
        }
        continue;
      }
      if (std::isnan(r.jump_lift_off_s)) {
        if (s.floor_force_n > 0.0) {
          zero_since = kNaN;
        } else if (std::isnan(zero_since)) {
          zero_since = s.t_s;
        } else if (s.t_s - zero_since >= 0.02) {
          r.jump_lift_off_s = zero_since;
        }
      } else if (std::isnan(r.jump_touch_down_s) && s.floor_force_n > 0.0) {
        r.jump_touch_down_s = s.t_s;
        r.jump_landing_x_error_m = (s.x_m - x0) - planned.touch_down_dx_m;
      }
      if (!std::isnan(zero_since) && std::isnan(r.jump_touch_down_s)) {
        apex = std::max(apex, s.com_height_m);
      }
    }
    r.jump_planned_rise_m = planned.com_rise_m;
    r.jump_final_axle_height_m = last.axle_height_m;
    if (!std::isnan(r.jump_lift_off_s)) r.jump_executed_rise_m = apex - com0;
    if (!std::isnan(r.jump_touch_down_s)) {
      r.jump_balanced_after_s = kNaN;
      double since = kNaN;
      for (const auto& s : samples) {
        if (s.t_s < r.jump_touch_down_s) continue;
        const bool ok = s.mode == runtime::Mode::kBalance &&
                        std::abs(s.pitch_rad) <= c.settle_pitch_rad &&
                        std::abs(s.dx_mps - s.cmd_speed_mps) <= c.settle_speed_mps;
        if (!ok) {
          since = kNaN;
        } else if (std::isnan(since)) {
          since = s.t_s;
        }
        if (!std::isnan(since) && s.t_s - since >= c.settle_hold_s) {
          r.jump_balanced_after_s = since - r.jump_touch_down_s;
          break;
        }
      }
    }
    if (c.max_apex_error_m) {
      const double err = std::abs(r.jump_executed_rise_m - r.jump_planned_rise_m);
      const bool ok = !std::isnan(err) && err <= *c.max_apex_error_m;
      Add(&r, "max_apex_error_m", err, *c.max_apex_error_m, ok,
          !jumped ? "never entered jump"
          : std::isnan(r.jump_lift_off_s)
              ? "never left the ground"
              : "CoM rise executed " + Fmt(r.jump_executed_rise_m) + " m, planned " +
                    Fmt(r.jump_planned_rise_m) + " m (bound " + Fmt(*c.max_apex_error_m) + " m)");
    }
    if (c.min_apex_fraction) {
      const double f = r.jump_executed_rise_m / r.jump_planned_rise_m;
      const bool ok = !std::isnan(f) && f >= *c.min_apex_fraction;
      Add(&r, "min_apex_fraction", f, *c.min_apex_fraction, ok,
          std::isnan(r.jump_lift_off_s)
              ? "never left the ground"
              : "CoM rise executed " + Fmt(r.jump_executed_rise_m) + " m = " + Fmt(100.0 * f) +
                    " % of the planned " + Fmt(r.jump_planned_rise_m) + " m (needed " +
                    Fmt(100.0 * *c.min_apex_fraction) + " %)");
    }
    if (c.balanced_after_landing_s) {
      const double b = r.jump_balanced_after_s;
      const bool ok = !std::isnan(b) && b <= *c.balanced_after_landing_s;
      Add(&r, "balanced_after_landing_s", b, *c.balanced_after_landing_s, ok,
          std::isnan(r.jump_touch_down_s) ? "no touch-down after a lift-off"
          : std::isnan(b)                 ? "not balanced after the touch-down"
                          : "balanced " + Fmt(b) + " s after the touch-down (bound " +
                                Fmt(*c.balanced_after_landing_s) + " s)");
    }
  }

  if (sc.planner && c.max_landing_x_error_m) {
    const double e = std::abs(r.jump_landing_x_error_m);
    Add(&r, "max_landing_x_error_m", e, *c.max_landing_x_error_m,
        !std::isnan(e) && e <= *c.max_landing_x_error_m,
        std::isnan(r.jump_touch_down_s)
            ? "no touch-down after a lift-off"
            : "touch-down " + Fmt(r.jump_landing_x_error_m) + " m from the plan's (bound " +
                  Fmt(*c.max_landing_x_error_m) + " m)");
  }
  // Bar tasks: the robot's contact with the bar and the wheel's clearance over it (truth).
  const ScenarioBump* bar = nullptr;
  if (sc.planner) {
    for (const auto& b : sc.planner->terrain) {
      if (b.name == "task_bar") bar = &b;
    }
  }
  if (bar != nullptr) {
    r.jump_planned_clearance_m = planned.clearance_m;
    bool started = false;
    double force_max = 0.0, clearance = kNaN;
    for (const auto& s : samples) {
      force_max = std::max(force_max, s.bar_force_n);
      started = started || s.mode == runtime::Mode::kJump;
      if (!started) continue;
      // Distance of the axle (x, z) to the box [x_m, x_m + length_m] x [0, height_m].
      const double dx = std::max({bar->x_m - s.x_m, 0.0, s.x_m - (bar->x_m + bar->length_m)});
      const double dz = std::max(s.axle_height_m - bar->height_m, 0.0);
      const double d = std::hypot(dx, dz) - planned.wheel_radius_m;
      clearance = std::isnan(clearance) ? d : std::min(clearance, d);
    }
    r.jump_bar_force_max_n = force_max;
    r.jump_bar_clearance_m = clearance;
    if (c.no_bar_contact) {
      Add(&r, "no_bar_contact", force_max, 0.0, force_max <= 0.0,
          force_max <= 0.0
              ? "no contact with the bar"
              : "the robot touched the bar (contact force up to " + Fmt(force_max) + " N)");
    }
    if (c.min_bar_clearance_m) {
      const bool ok = !std::isnan(clearance) && clearance >= *c.min_bar_clearance_m;
      Add(&r, "min_bar_clearance_m", clearance, *c.min_bar_clearance_m, ok,
          std::isnan(clearance) ? "never entered jump"
                                : "wheel clearance over the bar " + Fmt(clearance * 1e3) +
                                      " mm (plan " + Fmt(planned.clearance_m * 1e3) +
                                      " mm, bound " + Fmt(*c.min_bar_clearance_m * 1e3) + " mm)");
    }
  }
  if (sc.planner && c.max_landed_height_error_m) {
    // The landing ground in the world: the task's frame raised by origin_z_m (a ledge's platform).
    const double want =
        planned.wheel_radius_m + sc.planner->origin_z_m + sc.planner->landing_ground_m;
    const double e = std::abs(r.jump_final_axle_height_m - want);
    Add(&r, "max_landed_height_error_m", e, *c.max_landed_height_error_m,
        !std::isnan(e) && e <= *c.max_landed_height_error_m,
        "axle " + Fmt(r.jump_final_axle_height_m) + " m high at the end, on the landing ground: " +
            Fmt(want) + " m (bound " + Fmt(*c.max_landed_height_error_m) + " m)");
  }

  // Pushes: recovered = not down and settled before the next push.
  for (std::size_t i = 0; i < sc.pushes.size(); ++i) {
    const ScenarioPush& p = sc.pushes[i];
    // Up to (not including) the next push.
    const double next = i + 1 < sc.pushes.size() ? sc.pushes[i + 1].at_s - 1e-9 : t_end;
    PushOutcome o;
    o.name = p.name;
    o.at_s = p.at_s;
    o.impulse_ns = p.impulse_ns;
    bool down = false;
    for (const auto& s : samples) {
      if (s.t_s >= p.at_s && s.t_s <= next && IsDown(s.mode)) down = true;
    }
    o.settle_s = SettleTime(samples, p.at_s, next, c.settle_pitch_rad, c.settle_speed_mps,
                            std::min(c.settle_hold_s, 0.5 * (next - p.at_s)));
    o.recovered = !down && !std::isnan(o.settle_s) && p.at_s <= t_end;
    if (o.recovered) {
      r.largest_push_recovered_ns = std::max(r.largest_push_recovered_ns, std::abs(p.impulse_ns));
    }
    r.pushes.push_back(o);
  }

  r.success = true;
  for (const auto& cr : r.criteria) {
    if (!cr.pass) {
      r.success = false;
      if (r.failure.empty()) r.failure = cr.name + ": " + cr.detail;
    }
  }
  return r;
}

}  // namespace wheelleg::sim
