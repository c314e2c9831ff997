#include "wheelleg/robot/control_config.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "wheelleg/common/range.hpp"

namespace wheelleg::robot {

using common::ConfigSection;
using common::FormatNumber;
using common::Range;

std::string_view ToString(BalanceLaw law) noexcept {
  return law == BalanceLaw::kMpc ? "mpc" : "lqr";
}

namespace {

/// The number at `key` if present, else `value` unchanged (kDerived stays kDerived).
double OptionalNumber(const ConfigSection& s, std::string_view key, double value,
                      const Range& range) {
  return s.Has(key) ? s.Number(key, range) : value;
}

void ReadModes(const ConfigSection& s, ModeThresholds* m) {
  m->fall_pitch_rad = s.NumberOr("fall_pitch_rad", m->fall_pitch_rad, Range::Positive(1.5));
  m->fall_leg_angle_rad =
      s.NumberOr("fall_leg_angle_rad", m->fall_leg_angle_rad, Range::Positive(1.5));
  m->fall_roll_rad = s.NumberOr("fall_roll_rad", m->fall_roll_rad, Range::Positive(1.5));
  m->motor_max_age_s = s.NumberOr("motor_max_age_s", m->motor_max_age_s, Range::Positive(1.0));
  m->imu_max_age_s = s.NumberOr("imu_max_age_s", m->imu_max_age_s, Range::Positive(1.0));
  m->operator_max_age_s =
      s.NumberOr("operator_max_age_s", m->operator_max_age_s, Range::Positive(10.0));
  m->stand_up_timeout_s =
      s.NumberOr("stand_up_timeout_s", m->stand_up_timeout_s, Range::Positive(600.0));
  m->recover_timeout_s =
      s.NumberOr("recover_timeout_s", m->recover_timeout_s, Range::Positive(600.0));
  m->zero_torque_s = s.NumberOr("zero_torque_s", m->zero_torque_s, Range::NonNegative(10.0));
  s.Finish();
}

}  // namespace

ControlConfig ControlConfigFromSection(const ConfigSection& s, const dynamics::WheelLegParams& d) {
  ControlConfig c;
  c.balance =
      s.StringOr("balance", "lqr", {"lqr", "mpc"}) == "mpc" ? BalanceLaw::kMpc : BalanceLaw::kLqr;
  if (const auto w = s.OptionalSection("balance_weights")) {
    const std::vector<double> q = w->Numbers("q", 6, Range::NonNegative(1e12));
    const std::vector<double> r = w->Numbers("r", 2, Range::Positive(1e12));
    for (int i = 0; i < 6; ++i) c.balance_q[i] = q[static_cast<std::size_t>(i)];
    for (int i = 0; i < 2; ++i) c.balance_r[i] = r[static_cast<std::size_t>(i)];
    c.has_balance_weights = true;
    w->Finish();
  }
  const std::string stator = s.StringOr("wheel_stator", "link2", {"link2", "link3", "virtual_leg"});
  c.wheel_stator = stator == "link3"         ? WheelStator::kLink3
                   : stator == "virtual_leg" ? WheelStator::kVirtualLeg
                                             : WheelStator::kLink2;
  c.latency_compensation_periods = static_cast<int>(
      s.Has("latency_compensation_periods") ? s.Integer("latency_compensation_periods", 0, 1) : 1);
  const Range in_model = Range::Closed(d.leg_length_min_m, d.leg_length_max_m);
  if (s.Has("leg_length_range_m")) {
    const std::vector<double> r = s.Numbers("leg_length_range_m", 2, in_model);
    if (!(r[0] < r[1])) {
      s.Fail("leg_length_range_m", "[" + FormatNumber(r[0]) + ", " + FormatNumber(r[1]) + "]",
             "must be [lo, hi] with lo < hi");
    }
    c.leg_length_range_m = {r[0], r[1]};
  }
  c.stand_leg_length_m = OptionalNumber(s, "stand_leg_length_m", c.stand_leg_length_m, in_model);
  if (std::isfinite(c.stand_leg_length_m) && std::isfinite(c.leg_length_range_m[0]) &&
      (c.stand_leg_length_m < c.leg_length_range_m[0] ||
       c.stand_leg_length_m > c.leg_length_range_m[1])) {
    s.Fail("stand_leg_length_m", FormatNumber(c.stand_leg_length_m),
           "must be within control.leg_length_range_m [" + FormatNumber(c.leg_length_range_m[0]) +
               ", " + FormatNumber(c.leg_length_range_m[1]) + "]");
  }
  if (const auto leg = s.OptionalSection("leg_length")) {
    c.leg_natural_frequency_radps = leg->NumberOr(
        "natural_frequency_radps", c.leg_natural_frequency_radps, Range::Positive(500.0));
    c.leg_damping_ratio = leg->NumberOr("damping_ratio", c.leg_damping_ratio, Range::Positive(10));
    c.leg_max_rate_mps = leg->NumberOr("max_rate_mps", c.leg_max_rate_mps, Range::Positive(10));
    leg->Finish();
  }
  if (const auto split = s.OptionalSection("anti_split")) {
    c.split_stiffness_ratio =
        split->NumberOr("stiffness_ratio", c.split_stiffness_ratio, Range::NonNegative(100));
    c.split_damping_ratio =
        split->NumberOr("damping_ratio", c.split_damping_ratio, Range::NonNegative(10));
    split->Finish();
  }
  if (const auto yaw = s.OptionalSection("yaw")) {
    c.yaw_rate_gain_nm_per_radps = OptionalNumber(
        *yaw, "rate_gain_nm_per_radps", c.yaw_rate_gain_nm_per_radps, Range::NonNegative(1e3));
    c.max_yaw_rate_radps =
        yaw->NumberOr("max_rate_radps", c.max_yaw_rate_radps, Range::NonNegative(20));
    yaw->Finish();
  }
  if (const auto roll = s.OptionalSection("roll")) {
    c.roll_stiffness_n_per_rad = OptionalNumber(
        *roll, "stiffness_n_per_rad", c.roll_stiffness_n_per_rad, Range::NonNegative(1e5));
    c.roll_damping_n_s_per_rad = OptionalNumber(
        *roll, "damping_n_s_per_rad", c.roll_damping_n_s_per_rad, Range::NonNegative(1e4));
    c.roll_loop_gain = roll->NumberOr("loop_gain", c.roll_loop_gain, Range::NonNegative(100));
    roll->Finish();
  }
  c.track_width_m = OptionalNumber(s, "track_width_m", c.track_width_m, Range::Positive(5.0));
  c.axle_speed_gain = s.NumberOr("axle_speed_gain", c.axle_speed_gain, Range::Closed(0.0, 1.0));
  if (const auto speed = s.OptionalSection("speed")) {
    c.max_speed_mps = speed->NumberOr("max_mps", c.max_speed_mps, Range::NonNegative(20));
    c.max_accel_mps2 = speed->NumberOr("max_accel_mps2", c.max_accel_mps2, Range::Positive(50));
    c.max_position_error_m =
        speed->NumberOr("max_position_error_m", c.max_position_error_m, Range::Positive(10));
    speed->Finish();
  }
  c.damping_nm_per_radps =
      OptionalNumber(s, "damping_nm_per_radps", c.damping_nm_per_radps, Range::NonNegative(100));
  if (const auto st = s.OptionalSection("stand_up")) {
    c.stand_up_tolerance_m =
        st->NumberOr("tolerance_m", c.stand_up_tolerance_m, Range::Positive(0.1));
    c.stand_up_settle_s = st->NumberOr("settle_s", c.stand_up_settle_s, Range::NonNegative(10));
    st->Finish();
  }
  if (const auto m = s.OptionalSection("mpc")) {
    c.mpc_max_age_s = m->NumberOr("max_age_s", c.mpc_max_age_s, Range::Positive(1.0));
    c.mpc_blend_s = m->NumberOr("blend_s", c.mpc_blend_s, Range::NonNegative(1.0));
    // The spelling of optim::ParseLinearSolver (the owner of the choice).
    c.mpc_linear_solver =
        m->StringOr("linear_solver", c.mpc_linear_solver, {"mumps", "suitesparse"});
    m->Finish();
  }
  if (const auto p = s.OptionalSection("planner")) {
    c.planner_linear_solver =
        p->StringOr("linear_solver", c.planner_linear_solver, {"mumps", "suitesparse"});
    p->Finish();
  }
  if (const auto m = s.OptionalSection("modes")) ReadModes(*m, &c.modes);
  s.Finish();
  return c;
}

void ResolveControlDefaults(const dynamics::WheelLegParams& d, ControlConfig* c) {
  const double lo = d.leg_length_min_m, hi = d.leg_length_max_m;
  if (!std::isfinite(c->leg_length_range_m[0])) {
    c->leg_length_range_m = {lo + 0.2 * (hi - lo), hi};
  }
  if (!std::isfinite(c->stand_leg_length_m)) c->stand_leg_length_m = 0.5 * (lo + hi);
  const double half_body = 0.5 * d.body_mass_kg;
  const double l_mid = 0.5 * (lo + hi);
  // Yaw: each wheel's torque per rad/s of yaw-rate error. Turning on the spot is resisted mostly by
  // the tyres' scrub, which grows with the weight on them: k = 0.6 m_total g R per rad/s (the
  // torque that moves the robot's weight at the wheel radius, 60 % of it per rad/s). Measured on
  // the SIL (RuntimeSil.FollowsAYawRateCommandInItsSense): 0.91 (dm) / 0.93 (rm) of a 1 rad/s
  // command; the rigid-body estimate Izz / 0.1 s gave 0.04 / 0.06 of it.
  if (!std::isfinite(c->yaw_rate_gain_nm_per_radps)) {
    const double m_total = d.body_mass_kg + d.leg_mass_kg + d.wheel_mass_kg;
    c->yaw_rate_gain_nm_per_radps = 0.6 * m_total * d.gravity_mps2 * d.wheel_radius_m;
  }
  if (!std::isfinite(c->track_width_m)) c->track_width_m = 6.0 * d.wheel_radius_m;
  // Roll (docs/runtime.md section 9): a roll r changes the legs' lengths by -+ r D / 2 and the
  // leg-length PD (k_L = m_leg w_L^2, m_leg = M/2 + mp/4) answers with -+ k_L r D / 2 per leg: a
  // roll stiffness k_L D^2 / 2 [N m/rad] of its own. The roll term -+ k_r r per leg adds k_r D,
  // so a steady roll moment is resisted by k_L D^2 / 2 (1 + G), G = 2 k_r / (k_L D): k_r = G k_L
  // D / 2. In the difference mode of the legs (dL = L_l - L_r = r D, per-leg mass m_leg) the
  // term is an extra stiffness: m_leg ddL = -k_L (1 + G) dL - (d_L + 2 d_r / D) ddL', so its
  // frequency is w_L sqrt(1 + G) (67 rad/s at G = 4, w_L = 30 rad/s: 0.13 rad of phase in one
  // 2 ms period) and d_r = (D / 2) (2 zeta_L m_leg w_L sqrt(1 + G) - d_L) keeps it at zeta_L.
  const double m_leg = half_body + 0.25 * d.leg_mass_kg;
  const double k_leg = m_leg * c->leg_natural_frequency_radps * c->leg_natural_frequency_radps;
  const double d_leg = 2.0 * c->leg_damping_ratio * m_leg * c->leg_natural_frequency_radps;
  const double w_diff = c->leg_natural_frequency_radps * std::sqrt(1.0 + c->roll_loop_gain);
  if (!std::isfinite(c->roll_stiffness_n_per_rad)) {
    c->roll_stiffness_n_per_rad = 0.5 * c->roll_loop_gain * k_leg * c->track_width_m;
  }
  if (!std::isfinite(c->roll_damping_n_s_per_rad)) {
    c->roll_damping_n_s_per_rad =
        0.5 * c->track_width_m * std::max(0.0, 2.0 * c->leg_damping_ratio * m_leg * w_diff - d_leg);
  }
  // Fallen damping: a joint carrying the half body at mid leg length, time constant ~0.1 s.
  if (!std::isfinite(c->damping_nm_per_radps)) {
    c->damping_nm_per_radps = half_body * l_mid * l_mid / 0.1;
  }
}

}  // namespace wheelleg::robot
