#include "wheelleg/runtime/runtime.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/lqr/riccati.hpp"
#include "wheelleg/mpc/feedback_law.hpp"
#include "wheelleg/runtime/joint_stop.hpp"

namespace wheelleg::runtime {

namespace {

using common::ConfigError;
using dynamics::WheelLegIndex;
using kinematics::LegSide;
using robot::LegJoint;

constexpr double kNsToS = 1e-9;
double Seconds(std::int64_t ns) noexcept { return static_cast<double>(ns) * kNsToS; }
constexpr double kVeryOld = 1e300;
/// Largest |v_R - v_L - yaw rate x track| [m/s] with the wheels taken as not slipping against
/// each other: 10x the SIL's odometry noise (mm/s), a tenth of a typical push's speed step.
constexpr double kWheelAgreementMps = 0.1;
constexpr LegSide kSides[2] = {LegSide::kLeft, LegSide::kRight};
constexpr LegJoint kJoints[3] = {LegJoint::kJoint1, LegJoint::kJoint4, LegJoint::kWheel};

ModeConfig ModeConfigOf(const robot::ControlConfig& c) {
  ModeConfig m;
  m.fall_pitch_rad = c.modes.fall_pitch_rad;
  m.fall_leg_angle_rad = c.modes.fall_leg_angle_rad;
  m.fall_roll_rad = c.modes.fall_roll_rad;
  m.motor_max_age_s = c.modes.motor_max_age_s;
  m.imu_max_age_s = c.modes.imu_max_age_s;
  m.operator_max_age_s = c.modes.operator_max_age_s;
  m.stand_up_timeout_s = c.modes.stand_up_timeout_s;
  m.recover_timeout_s = c.modes.recover_timeout_s;
  m.zero_torque_s = c.modes.zero_torque_s;
  return m;
}

estimation::SupportForceConfig SupportConfigOf(const robot::RobotConfig& r) {
  estimation::SupportForceConfig c;
  c.wheel_mass_kg = 0.5 * r.dynamics.wheel_mass_kg;
  c.gravity_mps2 = r.dynamics.gravity_mps2;
  return c;
}

/// Contact thresholds from the static load of one wheel (the DM robot's ~10 N per wheel gives
/// the estimation defaults 5 / 10 N, docs/estimation.md section 6): lift off below 25 %, touch
/// down above 50 % of it.
estimation::ContactConfig ContactConfigOf(const robot::RobotConfig& r) {
  const auto& d = r.dynamics;
  const double per_wheel =
      0.5 * (d.body_mass_kg + d.leg_mass_kg) * d.gravity_mps2;  // above the wheel
  estimation::ContactConfig c;
  c.lift_off_below_n = 0.25 * per_wheel;
  c.touch_down_above_n = 0.5 * per_wheel;
  return c;
}

estimation::WheelStatorLink StatorOf(robot::WheelStator s) {
  switch (s) {
    case robot::WheelStator::kLink3:
      return estimation::WheelStatorLink::kLink3;
    case robot::WheelStator::kVirtualLeg:
      return estimation::WheelStatorLink::kVirtualLeg;
    case robot::WheelStator::kLink2:
      break;
  }
  return estimation::WheelStatorLink::kLink2;
}

double Clamp(double v, double lo, double hi) noexcept { return std::min(hi, std::max(lo, v)); }
double Slew(double current, double target, double max_step) noexcept {
  return current + Clamp(target - current, -max_step, max_step);
}
bool Finite(double v) noexcept { return std::isfinite(v); }

}  // namespace

estimation::ImuSample ToEstimationImu(const drivers::ImuSample& sample) noexcept {
  estimation::ImuSample in;
  in.roll_rad = sample.attitude_rad[0];
  in.pitch_rad = sample.attitude_rad[1];
  in.yaw_rad = sample.attitude_rad[2];
  in.gyro_x_radps = sample.angular_rate_radps[0];
  in.gyro_y_radps = sample.angular_rate_radps[1];
  in.gyro_z_radps = sample.angular_rate_radps[2];
  in.accel_x_mps2 = sample.acceleration_mps2[0];
  in.accel_y_mps2 = sample.acceleration_mps2[1];
  in.accel_z_mps2 = sample.acceleration_mps2[2];
  return in;
}

lqr::LqrDesign BalanceDesign(const robot::RobotConfig& robot) {
  lqr::LqrDesign d = robot.lqr;
  if (robot.control.has_balance_weights) {
    d.q_diag = robot.control.balance_q;
    d.r_diag = robot.control.balance_r;
  }
  return d;
}

lqr::GainScheduleResult DesignBalanceSchedule(const robot::RobotConfig& robot) {
  const lqr::LqrDesign design = BalanceDesign(robot);
  lqr::GainScheduleOptions opt;
  opt.step_m = design.schedule_step_m;
  opt.degree = design.fit_degree;
  opt.dt_s = robot.loop_period_s();
  return lqr::ComputeGainSchedule(dynamics::WheelLegModel(robot.dynamics), design, opt);
}

Runtime::Runtime(const robot::RobotConfig& robot, const RuntimeIo& io)
    : robot_(robot),
      io_(io),
      model_(robot.dynamics),
      five_bar_(robot.five_bar.params),
      velocity_(estimation::VelocityFilterConfig{}),
      support_{estimation::SupportForceEstimator(SupportConfigOf(robot)),
               estimation::SupportForceEstimator(SupportConfigOf(robot))},
      contact_{estimation::ContactDetector(ContactConfigOf(robot)),
               estimation::ContactDetector(ContactConfigOf(robot))},
      modes_(ModeConfigOf(robot.control)),
      recover_(robot) {
  const std::string where = robot.file + ": runtime: ";
  if (io.imu == nullptr) throw ConfigError(where + "no IMU given");
  if (io.operator_source == nullptr) throw ConfigError(where + "no operator source given");
  if (io.buses.size() != robot.can.buses.size()) {
    throw ConfigError(where + std::to_string(io.buses.size()) +
                      " motor buses given, can.buses has " +
                      std::to_string(robot.can.buses.size()));
  }
  for (std::size_t b = 0; b < io.buses.size(); ++b) {
    if (io.buses[b] == nullptr)
      throw ConfigError(where + "motor bus " + std::to_string(b) + " is null");
    if (io.buses[b]->name() != robot.can.buses[b].name) {
      throw ConfigError(where + "motor bus " + std::to_string(b) + " is '" + io.buses[b]->name() +
                        "', can.buses entry " + std::to_string(b) + " is '" +
                        robot.can.buses[b].name + "'");
    }
  }
  for (int s = 0; s < 2; ++s) {
    for (int j = 0; j < 3; ++j) {
      const drivers::MotorConfig& m = robot.motor(kSides[s], kJoints[j]);
      bool found = false;
      for (std::size_t b = 0; b < io.buses.size() && !found; ++b) {
        if (io.buses[b]->name() != m.bus) continue;
        if (auto i = io.buses[b]->Find(m.name)) {
          refs_[s][j] = {b, *i};
          found = true;
        }
      }
      if (!found) {
        throw ConfigError(where + "motor '" + m.name + "' (legs." +
                          (s == 0 ? std::string("left.") : std::string("right.")) +
                          std::string(robot::KeyOf(kJoints[j])) + ") is not on bus '" + m.bus +
                          "'");
      }
    }
  }
  const double period = robot.loop_period_s();
  lqr::GainScheduleResult res = DesignBalanceSchedule(robot);
  if (!res.ok) throw ConfigError(where + "LQR gain schedule: " + res.message);
  schedule_ = std::move(res.schedule);
  schedule_.loop_period_s = period;
  for (double l0 : schedule_.leg_lengths_m) {
    dynamics::WheelLegStateMatrix a;
    dynamics::WheelLegInputMatrix b;
    model_.Linearize(l0, &a, &b);
    Eigen::MatrixXd ad, bd;
    lqr::DiscretizeZoh(a, b, period, &ad, &bd);
    ad_.emplace_back(ad);
    bd_.emplace_back(bd);
  }
  stator_ = StatorOf(robot.control.wheel_stator);
  const auto& d = robot.dynamics;
  const auto& c = robot.control;
  leg_mass_kg_ = 0.5 * d.body_mass_kg + 0.25 * d.leg_mass_kg;
  leg_kp_ = leg_mass_kg_ * c.leg_natural_frequency_radps * c.leg_natural_frequency_radps;
  leg_kd_ = leg_mass_kg_ * 2.0 * c.leg_damping_ratio * c.leg_natural_frequency_radps;
  yaw_gain_ = c.yaw_rate_gain_nm_per_radps;
  roll_kp_ = c.roll_stiffness_n_per_rad;
  roll_kd_ = c.roll_damping_n_s_per_rad;
  damping_ = c.damping_nm_per_radps;
  leg_ref_m_ = leg_target_m_ = c.stand_leg_length_m;
}

const drivers::MotorState& Runtime::State(int side, LegJoint j) const noexcept {
  const MotorRef& r = refs_[side][static_cast<int>(j)];
  return io_.buses[r.bus]->state(r.motor);
}

mpc::State Runtime::Predict(const mpc::State& x, const mpc::Input& u,
                            double leg_length_m) const noexcept {
  const std::vector<double>& l = schedule_.leg_lengths_m;
  const std::size_t n = l.size();
  std::size_t i = 0;
  double w = 0.0;
  if (n >= 2) {
    const double lc = Clamp(leg_length_m, l.front(), l.back());
    while (i + 2 < n && lc > l[i + 1]) ++i;
    w = (lc - l[i]) / (l[i + 1] - l[i]);
  }
  const std::size_t j = n >= 2 ? i + 1 : 0;
  mpc::State out = ((1.0 - w) * ad_[i] + w * ad_[j]) * x + ((1.0 - w) * bd_[i] + w * bd_[j]) * u;
  return out;
}

bool Runtime::ReadAndEstimate(std::int64_t now_ns) noexcept {
  const auto& d = robot_.dynamics;
  // Motors: one sampling instant = the feedback of the last bus cycle.
  motor_error_ = false;
  bool motors_fresh = true;
  std::int64_t oldest_ns = std::numeric_limits<std::int64_t>::max();
  for (int s = 0; s < 2; ++s) {
    for (LegJoint j : kJoints) {
      const drivers::MotorState& m = State(s, j);
      if (m.lifecycle == drivers::Lifecycle::kError) motor_error_ = true;
      if (m.freshness != drivers::Freshness::kFresh) motors_fresh = false;
      oldest_ns = std::min(oldest_ns, m.last_feedback_ns);
    }
  }
  motor_age_s_ = motors_fresh ? std::max(0.0, Seconds(now_ns - oldest_ns)) : kVeryOld;
  // IMU: the snapshot taken right after the previous Cycle (the same instant as the motors').
  if (!have_imu_snapshot_) {
    (void)io_.imu->Poll(now_ns);
    imu_snapshot_ = io_.imu->sample();
  }
  const drivers::ImuSample& imu = imu_snapshot_;
  const bool imu_ok = imu.status == drivers::ImuStatus::kOk;
  imu_age_s_ = imu_ok ? std::max(0.0, Seconds(now_ns - imu.timestamp_ns)) : kVeryOld;

  RuntimeEstimate& e = estimate_;
  const estimation::ImuSample in = ToEstimationImu(imu);
  bool valid =
      estimation::HasEstimate(estimation::EstimateAttitude(in, d.gravity_mps2, &e.attitude));
  std::array<estimation::LegReading, 2> readings;
  for (int s = 0; s < 2 && valid; ++s) {
    const drivers::MotorState& m1 = State(s, LegJoint::kJoint1);
    const drivers::MotorState& m4 = State(s, LegJoint::kJoint4);
    const drivers::MotorState& mw = State(s, LegJoint::kWheel);
    estimation::LegReading& r = readings[s];
    r.joint_angle_rad = {m1.position_rad, m4.position_rad};
    r.joint_rate_radps = {m1.velocity_radps, m4.velocity_radps};
    r.joint_torque_nm = {m1.torque_nm, m4.torque_nm};
    r.wheel_rate_radps = mw.velocity_radps;
    r.wheel_torque_nm = mw.torque_nm;
    valid = estimation::EstimateLeg(five_bar_, stator_, d.wheel_radius_m, r, e.attitude,
                                    &e.legs[s]) == estimation::EstimationStatus::kOk;
  }
  if (valid) {
    for (int s = 0; s < 2; ++s) {
      if (estimation::HasEstimate(support_[s].Step(dt_s_, five_bar_, e.legs[s], readings[s],
                                                   e.attitude.vertical_accel_mps2,
                                                   &e.support[s]))) {
        (void)contact_[s].Step(dt_s_, e.support[s].normal_force_n);
      }
      e.on_ground[s] = contact_[s].on_ground();
    }
    double wheel_speed = 0.0;
    const bool has_wheel = estimation::BodySpeedFromWheels(e.legs[0], e.on_ground[0], e.legs[1],
                                                           e.on_ground[1], &wheel_speed);
    e.wheel_speed_mps = has_wheel ? wheel_speed : 0.0;
    if (!filter_primed_) {
      velocity_.Reset(0.0, has_wheel ? wheel_speed : 0.0);
      filter_primed_ = true;
      e.filter_status = estimation::EstimationStatus::kOk;
    } else {
      // The wheels agree (no slip between them) when both are on the ground and their axle
      // speeds differ by what the yaw gyro says: v_R - v_L = yaw rate x track (REP-103, left
      // turn: the right wheel faster), within kWheelAgreementMps (a slipping wheel breaks it; the
      // gyro measures the rate directly, so a push it cannot miss). docs/estimation.md section 5.
      const double split_mps = e.legs[1].axle_speed_mps - e.legs[0].axle_speed_mps -
                               e.attitude.yaw_rate_radps * robot_.control.track_width_m;
      const bool wheels_agree =
          e.on_ground[0] && e.on_ground[1] && std::abs(split_mps) < kWheelAgreementMps;
      e.filter_status = velocity_.Step(dt_s_, e.attitude.forward_accel_mps2, has_wheel, wheel_speed,
                                       wheels_agree);
    }
    const auto& l = e.legs[0].state;
    const auto& r = e.legs[1].state;
    e.leg_length_m = 0.5 * (l.leg_length_m + r.leg_length_m);
    e.leg_length_rate_mps = 0.5 * (l.leg_length_rate_mps + r.leg_length_rate_mps);
    const double theta = 0.5 * (l.theta_rad + r.theta_rad);
    const double dtheta = 0.5 * (l.theta_rate_radps + r.theta_rate_radps);
    e.hip_position_m = velocity_.position_m();
    e.hip_speed_mps = velocity_.speed_mps();
    const estimation::AxleMotion axle = estimation::AxleFromHip(
        e.hip_position_m, e.hip_speed_mps, e.leg_length_m, e.leg_length_rate_mps, theta, dtheta);
    e.x[WheelLegIndex::kTheta] = theta;
    e.x[WheelLegIndex::kThetaDot] = dtheta;
    e.x[WheelLegIndex::kX] = axle.position_m;
    e.x[WheelLegIndex::kXDot] = axle.speed_mps;
    e.x[WheelLegIndex::kPhi] = e.attitude.phi_rad;
    e.x[WheelLegIndex::kPhiDot] = e.attitude.phi_rate_radps;
    // The speed the balance law uses: a fixed-gain (steady-state) Kalman filter of the axle
    // speed, predicted with the model the gains were designed on (the lumped ZOH model, the
    // previous sample's estimate and the input that acted since) and corrected with the axle
    // odometry (E3.1, mean of the wheels). AxleFromHip on the hip filter re-adds the leg swing
    // L0 dtheta cos(theta), whose gyro noise (L0 sigma_gyro) exceeds the odometry's (R
    // sigma_gyro): measured worse than odometry alone (docs/runtime.md section 8). Only while
    // the previous cycle ran the balance law (the model describes balance, not a robot lying
    // down) and the wheels are on the ground; otherwise the odometry (gain 1), or AxleFromHip
    // without wheels.
    {
      const bool both_down = e.on_ground[0] && e.on_ground[1];
      const double odo =
          both_down ? 0.5 * (e.legs[0].axle_speed_mps + e.legs[1].axle_speed_mps) : axle.speed_mps;
      double dx = odo;
      if (model_prior_ok_ && both_down) {
        const double prior = Predict(x_prev_, u_prev2_, e.leg_length_m)[WheelLegIndex::kXDot];
        dx = prior + robot_.control.axle_speed_gain * (odo - prior);
      }
      e.x[WheelLegIndex::kXDot] = Finite(dx) ? dx : odo;
    }
    valid = e.x.allFinite() && Finite(e.attitude.roll_rad) && Finite(e.attitude.yaw_rate_radps);
    x_prev_ = e.x;
    // Latency compensation: the sample is one bus cycle old; predict it to now with the inputs
    // applied meanwhile (the previous cycle's lumped input).
    e.x_predicted = e.x;
    for (int k = 0; k < robot_.control.latency_compensation_periods; ++k) {
      e.x_predicted = Predict(e.x_predicted, u_prev_, e.leg_length_m);
    }
  }
  e.valid = valid;
  if (!valid) ++counters_.invalid_estimates;
  // Non-finite: a reading of a fresh motor or of a live IMU is NaN/Inf, or the estimate is from
  // finite readings. (A NaN from a stale motor or IMU is reported as stale data, the more useful
  // reason; a pose the estimator refuses, e.g. |pitch| >= 1.5 rad lying on the floor, is not a
  // NaN: the fall detection below sees it.)
  bool raw_finite = true;
  for (double v : imu.attitude_rad) raw_finite = raw_finite && Finite(v);
  for (double v : imu.angular_rate_radps) raw_finite = raw_finite && Finite(v);
  for (double v : imu.acceleration_mps2) raw_finite = raw_finite && Finite(v);
  for (int s = 0; s < 2; ++s) {
    for (LegJoint j : kJoints) {
      const drivers::MotorState& m = State(s, j);
      raw_finite =
          raw_finite && Finite(m.position_rad) && Finite(m.velocity_radps) && Finite(m.torque_nm);
    }
  }
  const bool estimate_nan = valid && !(e.x_predicted.allFinite());
  non_finite_ = motors_fresh && imu_ok && (!raw_finite || estimate_nan);
  // What the fall detection sees when the estimate is refused: the raw attitude.
  if (!valid) {
    fall_phi_rad_ = Finite(imu.attitude_rad[1]) ? -imu.attitude_rad[1] : 0.0;
    fall_roll_rad_ = Finite(imu.attitude_rad[0]) ? imu.attitude_rad[0] : 0.0;
  }
  return valid;
}

void Runtime::UpdateReferences(double now_s) noexcept {
  (void)now_s;
  const auto& c = robot_.control;
  const Mode mode = modes_.mode();
  const double x = estimate_.x_predicted[WheelLegIndex::kX];
  const bool driving = mode == Mode::kBalance;
  const double speed_cmd =
      driving && Finite(command_.forward_speed_mps)
          ? Clamp(command_.forward_speed_mps, -c.max_speed_mps, c.max_speed_mps)
          : 0.0;
  speed_ref_mps_ = Slew(speed_ref_mps_, speed_cmd, c.max_accel_mps2 * dt_s_);
  yaw_rate_ref_radps_ =
      driving && Finite(command_.yaw_rate_radps)
          ? Clamp(command_.yaw_rate_radps, -c.max_yaw_rate_radps, c.max_yaw_rate_radps)
          : 0.0;
  double pos = reference_.position_m + speed_ref_mps_ * dt_s_;
  if (Finite(x)) pos = Clamp(pos, x - c.max_position_error_m, x + c.max_position_error_m);
  reference_.position_m = pos;
  reference_.speed_mps = speed_ref_mps_;
  // Leg length target: the operator's (within the operating range) in balance, else the stand
  // length; during recover the shortest operating length.
  double target = c.stand_leg_length_m;
  if (driving && Finite(command_.leg_length_m) && command_.leg_length_m > 0.0) {
    target = command_.leg_length_m;
  }
  // Recover: the self-righting's tip length (its kCatch phase balances there).
  if (mode == Mode::kRecover) target = recover_.plan().tip_leg_length_m;
  leg_target_m_ = Clamp(target, c.leg_length_range_m[0], c.leg_length_range_m[1]);
  leg_ref_m_ = Slew(leg_ref_m_, leg_target_m_, c.leg_max_rate_mps * dt_s_);
}

void Runtime::ResetReferencesToEstimate(double speed_mps) noexcept {
  const RuntimeEstimate& e = estimate_;
  leg_ref_m_ = e.valid ? Clamp(e.leg_length_m, robot_.dynamics.leg_length_min_m,
                               robot_.dynamics.leg_length_max_m)
                       : robot_.control.stand_leg_length_m;
  reference_.position_m = e.valid ? e.x_predicted[WheelLegIndex::kX] : 0.0;
  reference_.speed_mps = speed_mps;
  speed_ref_mps_ = speed_mps;
}

void Runtime::StepModes(double now_s) noexcept {
  ModeInputs in;
  in.now_s = now_s;
  in.request = command_.request;
  in.estop = command_.estop;
  in.deadman_held = command_.deadman;
  in.motor_error = motor_error_;
  in.non_finite = non_finite_;
  in.motor_age_s = motor_age_s_;
  in.imu_age_s = imu_age_s_;
  in.operator_age_s = operator_age_s_;
  const RuntimeEstimate& e = estimate_;
  if (e.valid) {
    in.phi_rad = e.x[WheelLegIndex::kPhi];
    in.theta_left_rad = e.legs[0].state.theta_rad;
    in.theta_right_rad = e.legs[1].state.theta_rad;
    in.roll_rad = e.attitude.roll_rad;
    in.both_on_ground = e.on_ground[0] && e.on_ground[1];
  } else {
    in.phi_rad = fall_phi_rad_;
    in.roll_rad = fall_roll_rad_;
    in.both_on_ground = false;
  }
  // Stand-up completes when the leg reference has reached its target, the legs follow it and the
  // robot is upright and still, for stand_up_settle_s.
  const auto& c = robot_.control;
  if (modes_.mode() == Mode::kStandUp && e.valid) {
    const bool settled = std::abs(leg_ref_m_ - leg_target_m_) < 1e-9 &&
                         std::abs(e.leg_length_m - leg_target_m_) < c.stand_up_tolerance_m &&
                         std::abs(e.x[WheelLegIndex::kPhi]) < 0.1 &&
                         std::abs(e.x[WheelLegIndex::kTheta]) < 0.1 &&
                         std::abs(e.x[WheelLegIndex::kXDot]) < 0.2;
    stand_settled_s_ = settled ? stand_settled_s_ + dt_s_ : 0.0;
  } else {
    stand_settled_s_ = 0.0;
  }
  in.stand_up_done = stand_settled_s_ >= c.stand_up_settle_s;
  // Recover: the self-righting's own completion and failure (recover.hpp).
  const bool recovering = modes_.mode() == Mode::kRecover;
  in.recover_done = recovering && recover_.done();
  in.recover_failure = recovering ? recover_.failure() : ModeReason::kNone;
  in.planner_available = jump_.loaded();  // a plan loaded before the loop (LoadJumpPlan)
  in.jump_done = modes_.mode() == Mode::kJump && jump_.done();
  const Mode before = modes_.mode();
  (void)modes_.Step(in);
  const Mode after = modes_.mode();
  if (after != before && after == Mode::kJump) jump_.Start(now_s, JumpMeasurementNow());
  if (after != before && before == Mode::kJump) jump_.Cancel();  // landed, fallen or stopped
  if (after != before && after == Mode::kRecover) recover_.Start(RecoverInputNow(now_s));
  if (after != before && before == Mode::kRecover) recover_.Cancel();
  if (after != before && (after == Mode::kStandUp || after == Mode::kRecover)) {
    // Start the references from where the robot is: no jump in the leg or position command.
    ResetReferencesToEstimate(0.0);
    blend_ = 0.0;
    have_plan_ = false;
    source_ = prev_source_ = BalanceSource::kNone;
  }
}

void Runtime::ComputeBalance(double now_s) noexcept {
  const auto& c = robot_.control;
  const RuntimeEstimate& e = estimate_;
  const mpc::State& x = e.x_predicted;
  const double l0 =
      Clamp(e.leg_length_m, schedule_.leg_lengths_m.front(), schedule_.leg_lengths_m.back());
  const mpc::Gain k = schedule_.Evaluate(l0);
  const mpc::State x_ref = mpc::ReferenceState(reference_, 0.0);
  const mpc::Input u_lqr = mpc::LqrLawInput(k, x, x_ref, robot_.limits);
  mpc::Input u = u_lqr;
  u_lqr_ = u_lqr;
  u_mpc_.setConstant(std::numeric_limits<double>::quiet_NaN());
  // MPC plan: fresh and usable -> blend towards it; otherwise blend back to the LQR (the last
  // plan's law is kept for the blend-out so the torque moves continuously).
  // The MPC balances in kBalance only: stand-up moves the leg length at up to
  // control.leg_length.max_rate_mps, which the MPC's fixed-L0 model does not describe (measured:
  // rm_infantry stood up under the MPC oscillated at +-0.2 m/s and never settled); stand-up runs
  // the LQR schedule, and the MPC blends in once balance is reached.
  bool fresh = false;
  if (c.balance == robot::BalanceLaw::kMpc && modes_.mode() == Mode::kBalance) {
    MpcPlan p;
    if (mpc_plans_.TakeLatest(&p)) {
      ++counters_.mpc_plans_taken;
      if (p.usable) {
        // Plan to plan: the previous plan's law fades out over mpc.blend_s (no torque step
        // when a new solve arrives).
        if (have_plan_) {
          plan_prev_ = plan_;
          plan_weight_ = 0.0;
        } else {
          plan_weight_ = 1.0;
        }
        plan_ = p;
        have_plan_ = true;
      } else {
        ++counters_.mpc_plans_unusable;
        last_plan_status_ = p.status;
        last_solve_time_s_ = p.solve_time_s;
      }
    }
    if (have_plan_) {
      const double age = now_s - Seconds(plan_.request_stamp_ns);
      fresh = age >= 0.0 && age <= c.mpc_max_age_s;
    }
    if (!fresh) ++counters_.mpc_stale_cycles;
  }
  const double step = c.mpc_blend_s > 0.0 ? dt_s_ / c.mpc_blend_s : 1.0;
  blend_ = Clamp(blend_ + (fresh ? step : -step), 0.0, 1.0);
  if (blend_ > 0.0 && have_plan_) {
    // The plan was solved for its reference at its instant; move x0 with the reference since.
    auto law = [&](const MpcPlan& plan) {
      const double age = now_s - Seconds(plan.request_stamp_ns);
      const mpc::State x0 = AsState(plan.x0) + x_ref - mpc::ReferenceState(plan.reference, age);
      return mpc::SensitivityLawInput(AsInput(plan.u0), AsGain(plan.k_mpc), x, x0, robot_.limits);
    };
    plan_weight_ = std::min(1.0, plan_weight_ + step);
    mpc::Input u_mpc = law(plan_);
    if (plan_weight_ < 1.0) u_mpc = plan_weight_ * u_mpc + (1.0 - plan_weight_) * law(plan_prev_);
    u = (1.0 - blend_) * u_lqr + blend_ * u_mpc;
    u_mpc_ = u_mpc;
    ++counters_.mpc_cycles;
    source_ = blend_ >= 1.0 ? BalanceSource::kMpc : BalanceSource::kBlend;
  } else {
    blend_ = 0.0;
    source_ = BalanceSource::kLqr;
  }
  u = mpc::SaturateInput(u, robot_.limits);
  if (source_ != prev_source_ && prev_source_ != BalanceSource::kNone) {
    for (int i = 0; i < 2; ++i) {
      max_switch_jump_[i] = std::max(max_switch_jump_[i], std::abs(u[i] - u_[i]));
    }
  }
  prev_source_ = source_;
  u_ = u;
}

void Runtime::ComputeControl(double now_s) noexcept {
  const RuntimeEstimate& e = estimate_;
  const auto& c = robot_.control;
  const auto& d = robot_.dynamics;
  const Mode mode = modes_.mode();
  // kJump: the plan's feed-forward + gains (runtime_jump.cpp); the balance law once it is done.
  const bool jumping = mode == Mode::kJump && ComputeJump(now_s);
  // (kRecover reaches here only in its kCatch phase: the balance law.)
  if (!jumping) ComputeBalance(now_s);
  const auto& l = e.legs[0].state;
  const auto& r = e.legs[1].state;
  const double l_mid = 0.5 * (l.leg_length_m + r.leg_length_m);
  // Anti-split PD: the difference mode theta_l - theta_r is an unstable pendulum of its own
  // (each half body toppling on its leg) that the lumped law does not see.
  const double m_half = 0.5 * d.body_mass_kg;
  const double topple = m_half * d.gravity_mps2 * l_mid;
  const double split_kp = c.split_stiffness_ratio * topple;
  const double split_kd =
      2.0 * c.split_damping_ratio * std::sqrt(split_kp * m_half * l_mid * l_mid);
  const double split = -split_kp * (l.theta_rad - r.theta_rad) -
                       split_kd * (l.theta_rate_radps - r.theta_rate_radps);
  // Yaw: REP-103 yaw rate > 0 turns left; the right wheel pushes forward to turn left.
  const bool flight = jumping && jump_cmd_.phase == JumpPhase::kFlight;  // wheel torque held 0
  const double yaw = mode == Mode::kRecover || flight
                         ? 0.0
                         : yaw_gain_ * (yaw_rate_ref_radps_ - e.attitude.yaw_rate_radps);
  // Roll (REP-103 > 0: left side up): less force on the left leg, more on the right.
  const double roll = roll_kp_ * e.attitude.roll_rad + roll_kd_ * e.attitude.roll_rate_radps;
  const double gravity = leg_mass_kg_ * d.gravity_mps2;
  bool clamped = false;
  for (int s = 0; s < 2; ++s) {
    const double sign = s == 0 ? 1.0 : -1.0;
    const auto& leg = e.legs[s].state;
    // The leg-length reference kept inside the joint limits at this leg's angle (joint_stop.hpp).
    const double ref_m = LegLengthWithinJointLimits(five_bar_, e.legs[s].pose.phi0_rad,
                                                    leg.leg_length_m, leg_ref_m_);
    const double f = jumping ? 0.5 * jump_cmd_.leg_force_n - sign * roll
                             : gravity + leg_kp_ * (ref_m - leg.leg_length_m) -
                                   leg_kd_ * leg.leg_length_rate_mps - sign * roll;
    const double tp = 0.5 * u_[1] + sign * split;
    Eigen::Vector2d joint = Eigen::Vector2d::Zero();
    if (!kinematics::HasResult(five_bar_.VirtualToJoint(e.legs[s].pose, f, tp, &joint)) ||
        !joint.allFinite()) {
      joint.setZero();
    }
    // Torque toward a joint's stop faded out in the last kJointStopBandRad (joint_stop.hpp).
    if (LimitTorqueTowardStops(five_bar_.params().limits, kJointStopBandRad,
                               e.legs[s].pose.phi1_rad, e.legs[s].pose.phi4_rad, &joint[0],
                               &joint[1])) {
      clamped = true;
    }
    // Clamp the hip pair together (keeps the direction of (F, Tp)).
    const double lim1 = robot_.motor(kSides[s], LegJoint::kJoint1).torque_limit_nm;
    const double lim4 = robot_.motor(kSides[s], LegJoint::kJoint4).torque_limit_nm;
    double scale = 1.0;
    if (std::abs(joint[0]) > lim1) scale = std::min(scale, lim1 / std::abs(joint[0]));
    if (std::abs(joint[1]) > lim4) scale = std::min(scale, lim4 / std::abs(joint[1]));
    if (scale < 1.0) clamped = true;
    commands_[s][0] = scale * joint[0];
    commands_[s][1] = scale * joint[1];
    const double limw = robot_.motor(kSides[s], LegJoint::kWheel).torque_limit_nm;
    // The yaw term keeps at most 30 % of the wheel's torque: the balance keeps the rest.
    const double yaw_side = Clamp(yaw, -0.3 * limw, 0.3 * limw);
    const double tw = 0.5 * u_[0] - sign * yaw_side;
    if (std::abs(tw) > limw) clamped = true;
    commands_[s][2] = Clamp(tw, -limw, limw);
  }
  if (clamped) ++counters_.clamped_commands;
}

void Runtime::ComputeDamping(bool zero) noexcept {
  for (int s = 0; s < 2; ++s) {
    for (int j = 0; j < 3; ++j) {
      const drivers::MotorState& m = State(s, kJoints[j]);
      const double lim = robot_.motor(kSides[s], kJoints[j]).torque_limit_nm;
      // Wheels get a tenth of the joint damping (they carry no leg load).
      const double c = j == 2 ? 0.1 * damping_ : damping_;
      const double t = zero || !Finite(m.velocity_radps) ? 0.0 : -c * m.velocity_radps;
      commands_[s][j] = Clamp(t, -lim, lim);
    }
  }
  u_.setZero();
  source_ = BalanceSource::kNone;
}

RecoverInput Runtime::RecoverInputNow(double now_s) const noexcept {
  RecoverInput in;
  in.now_s = now_s;
  const drivers::ImuSample& imu = imu_snapshot_;
  in.roll_rad = imu.attitude_rad[0];
  in.pitch_rad = imu.attitude_rad[1];
  in.gyro_x_radps = imu.angular_rate_radps[0];
  in.gyro_y_radps = imu.angular_rate_radps[1];
  in.imu_ok = imu.status == drivers::ImuStatus::kOk && Finite(in.roll_rad) &&
              Finite(in.pitch_rad) && Finite(in.gyro_x_radps) && Finite(in.gyro_y_radps);
  in.joints_ok = true;
  for (int s = 0; s < 2; ++s) {
    const drivers::MotorState& m1 = State(s, LegJoint::kJoint1);
    const drivers::MotorState& m4 = State(s, LegJoint::kJoint4);
    in.q[s] = {m1.position_rad, m4.position_rad};
    in.dq[s] = {m1.velocity_radps, m4.velocity_radps};
    in.joints_ok = in.joints_ok && m1.freshness == drivers::Freshness::kFresh &&
                   m4.freshness == drivers::Freshness::kFresh && in.q[s].allFinite() &&
                   in.dq[s].allFinite();
  }
  const RuntimeEstimate& e = estimate_;
  in.estimate_valid = e.valid;
  in.phi_rad = e.x[WheelLegIndex::kPhi];
  in.theta_rad = {e.legs[0].state.theta_rad, e.legs[1].state.theta_rad};
  in.phi_rate_radps = e.x[WheelLegIndex::kPhiDot];
  in.theta_rate_radps = e.x[WheelLegIndex::kThetaDot];
  return in;
}

void Runtime::ComputeRecover(double now_s) noexcept {
  const RecoverOutput out = recover_.Step(RecoverInputNow(now_s));
  if (out.use_balance && estimate_.valid) {
    ComputeControl(now_s);
    return;
  }
  // Joint damping everywhere (zero while waiting); the hips then take the self-righting's torques.
  ComputeDamping(out.zero_torque);
  if (out.zero_torque) return;
  if (out.damping || out.use_balance) return;  // (kCatch without a valid estimate: damping)
  for (int s = 0; s < 2; ++s) {
    commands_[s][0] = out.hip_torque_nm[s][0];
    commands_[s][1] = out.hip_torque_nm[s][1];
  }
}

void Runtime::ApplyEnablePolicy(OutputPolicy policy) noexcept {
  if (shut_down_) policy = OutputPolicy::kDisabled;  // DisableAll() latched: never re-enable
  const bool disabled = policy == OutputPolicy::kDisabled;
  const bool was_disabled = policy_applied_ && applied_policy_ == OutputPolicy::kDisabled;
  if (disabled && (!policy_applied_ || !was_disabled)) {
    for (drivers::MotorBus* b : io_.buses) b->DeactivateAll();
  } else if (!disabled && (!policy_applied_ || was_disabled)) {
    for (drivers::MotorBus* b : io_.buses) (void)b->ActivateAll();
  }
  applied_policy_ = policy;
  policy_applied_ = true;
}

void Runtime::SendCommands(std::int64_t now_ns) noexcept {
  for (int s = 0; s < 2; ++s) {
    for (int j = 0; j < 3; ++j) {
      const MotorRef& r = refs_[s][j];
      (void)io_.buses[r.bus]->SetTorque(r.motor, commands_[s][j], now_ns);
    }
  }
}

const CycleRecord& Runtime::Step(std::int64_t now_ns, std::int64_t cycle_deadline_ns) noexcept {
  const double period = robot_.loop_period_s();
  dt_s_ = have_last_ ? Seconds(now_ns - last_now_ns_) : period;
  if (!(dt_s_ > 0.0) || dt_s_ > 0.05) dt_s_ = period;  // a stall or a clock jump: nominal step
  last_now_ns_ = now_ns;
  have_last_ = true;
  const double now_s = Seconds(now_ns);

  (void)ReadAndEstimate(now_ns);
  (void)io_.operator_source->Poll(now_s, &command_);
  operator_age_s_ = OperatorAge(command_, now_s);
  if (!Finite(operator_age_s_)) operator_age_s_ = kVeryOld;
  StepModes(now_s);
  UpdateReferences(now_s);

  const OutputPolicy policy = shut_down_ ? OutputPolicy::kDisabled : modes_.policy(now_s);
  ApplyEnablePolicy(policy);
  switch (policy) {
    case OutputPolicy::kControl:
      if (modes_.mode() == Mode::kRecover) {
        ComputeRecover(now_s);
      } else if (estimate_.valid) {
        ComputeControl(now_s);
      } else {
        ComputeDamping(true);
      }
      break;
    case OutputPolicy::kDamping:
      ComputeDamping(false);
      break;
    case OutputPolicy::kZeroTorque:
    case OutputPolicy::kDisabled:
      ComputeDamping(true);
      break;
  }
  if (policy != OutputPolicy::kControl) {
    blend_ = 0.0;
    have_plan_ = false;
    prev_source_ = BalanceSource::kNone;
  }
  // The next sample's axle-speed prior is valid if this cycle ran the balance law on a valid
  // estimate (u_ then acts on the plant between that sample and the next but one: u_prev2_).
  model_prior_ok_ = policy == OutputPolicy::kControl && estimate_.valid &&
                    modes_.mode() != Mode::kRecover && source_ != BalanceSource::kNone;
  u_prev2_ = u_prev_;
  u_prev_ = u_;
  SendCommands(now_ns);
  // The MPC thread gets this cycle's state (predicted to now) and the reference.
  if (robot_.control.balance == robot::BalanceLaw::kMpc && policy == OutputPolicy::kControl &&
      estimate_.valid) {
    mpc_requests_.Publish(
        MakeMpcRequest(cycle_, now_ns, estimate_.x_predicted, reference_, estimate_.leg_length_m));
    ++counters_.mpc_requests;
  }
  for (drivers::MotorBus* b : io_.buses) {
    if (b->Cycle(cycle_deadline_ns).status != drivers::CycleStatus::kOk) ++counters_.cycle_errors;
  }
  // The IMU sample that goes with the feedback just received (one sampling instant).
  (void)io_.imu->Poll(now_ns);
  imu_snapshot_ = io_.imu->sample();
  have_imu_snapshot_ = true;
  FillRecord(now_ns);
  if (io_.log != nullptr) (void)io_.log->Push(record_);
  ++cycle_;
  ++counters_.cycles;
  return record_;
}

void Runtime::DisableAll() noexcept {
  shut_down_ = true;
  for (drivers::MotorBus* b : io_.buses) b->DeactivateAll();
  for (auto& side : commands_) side.fill(0.0);
  applied_policy_ = OutputPolicy::kDisabled;
  policy_applied_ = true;
}

void Runtime::FillRecord(std::int64_t now_ns) noexcept {
  CycleRecord& r = record_;
  const double now_s = Seconds(now_ns);
  r.cycle = cycle_;
  r.cycle_dt_s = dt_s_;
  r.time_s = now_s;
  r.mode = static_cast<std::uint64_t>(modes_.mode());
  r.mode_reason = static_cast<std::uint64_t>(modes_.mode() == Mode::kSafeStop
                                                 ? modes_.safe_stop_reason()
                                                 : modes_.last_transition().reason);
  const estimation::ImuSample imu = ToEstimationImu(imu_snapshot_);
  r.imu_roll_rad = imu.roll_rad;
  r.imu_pitch_rad = imu.pitch_rad;
  r.imu_yaw_rad = imu.yaw_rad;
  r.imu_gyro_x_radps = imu.gyro_x_radps;
  r.imu_gyro_y_radps = imu.gyro_y_radps;
  r.imu_gyro_z_radps = imu.gyro_z_radps;
  r.imu_accel_x_mps2 = imu.accel_x_mps2;
  r.imu_accel_y_mps2 = imu.accel_y_mps2;
  r.imu_accel_z_mps2 = imu.accel_z_mps2;
  const drivers::MotorState* m[2][3];
  for (int s = 0; s < 2; ++s) {
    for (int j = 0; j < 3; ++j) m[s][j] = &State(s, kJoints[j]);
  }
  r.left_phi1_rad = m[0][0]->position_rad;
  r.left_phi4_rad = m[0][1]->position_rad;
  r.left_dphi1_radps = m[0][0]->velocity_radps;
  r.left_dphi4_radps = m[0][1]->velocity_radps;
  r.left_t1_nm = m[0][0]->torque_nm;
  r.left_t2_nm = m[0][1]->torque_nm;
  r.left_wheel_radps = m[0][2]->velocity_radps;
  r.left_wheel_nm = m[0][2]->torque_nm;
  r.right_phi1_rad = m[1][0]->position_rad;
  r.right_phi4_rad = m[1][1]->position_rad;
  r.right_dphi1_radps = m[1][0]->velocity_radps;
  r.right_dphi4_radps = m[1][1]->velocity_radps;
  r.right_t1_nm = m[1][0]->torque_nm;
  r.right_t2_nm = m[1][1]->torque_nm;
  r.right_wheel_radps = m[1][2]->velocity_radps;
  r.right_wheel_nm = m[1][2]->torque_nm;
  const RuntimeEstimate& e = estimate_;
  r.est_theta_rad = e.x[WheelLegIndex::kTheta];
  r.est_dtheta_radps = e.x[WheelLegIndex::kThetaDot];
  r.est_x_m = e.x[WheelLegIndex::kX];
  r.est_dx_mps = e.x[WheelLegIndex::kXDot];
  r.est_phi_rad = e.x[WheelLegIndex::kPhi];
  r.est_dphi_radps = e.x[WheelLegIndex::kPhiDot];
  r.est_left_l0_m = e.legs[0].state.leg_length_m;
  r.est_right_l0_m = e.legs[1].state.leg_length_m;
  r.est_left_normal_n = e.support[0].normal_force_n;
  r.est_right_normal_n = e.support[1].normal_force_n;
  r.est_left_on_ground = e.on_ground[0] ? 1u : 0u;
  r.est_right_on_ground = e.on_ground[1] ? 1u : 0u;
  r.est_accel_bias_mps2 = velocity_.accel_bias_mps2();
  r.est_filter_status = static_cast<std::uint64_t>(e.filter_status);
  r.cmd_forward_speed_mps = command_.forward_speed_mps;
  r.cmd_yaw_rate_radps = command_.yaw_rate_radps;
  r.cmd_leg_length_m = command_.leg_length_m;
  r.cmd_deadman = command_.deadman ? 1u : 0u;
  r.cmd_estop = command_.estop ? 1u : 0u;
  r.out_left_t1_nm = commands_[0][0];
  r.out_left_t2_nm = commands_[0][1];
  r.out_left_wheel_nm = commands_[0][2];
  r.out_right_t1_nm = commands_[1][0];
  r.out_right_t2_nm = commands_[1][1];
  r.out_right_wheel_nm = commands_[1][2];
  if (have_plan_) {
    r.mpc_status = static_cast<std::uint64_t>(plan_.status);
    r.mpc_solve_time_s = plan_.solve_time_s;
    r.mpc_solution_age_s = now_s - Seconds(plan_.request_stamp_ns);
  } else {
    r.mpc_status = static_cast<std::uint64_t>(last_plan_status_);
    r.mpc_solve_time_s = last_solve_time_s_;
    r.mpc_solution_age_s = std::numeric_limits<double>::quiet_NaN();
  }
  r.mpc_fallbacks = counters_.mpc_plans_unusable;
  r.mode_policy = static_cast<std::uint64_t>(modes_.policy(now_s));
  r.mode_fault = static_cast<std::uint64_t>(modes_.safe_stop_reason());
  // Enum codes: FallenPose, RecoverPhase (recover.hpp), JumpPhase (jump_executor.hpp).
  r.recover_pose = static_cast<std::uint64_t>(recover_.pose());
  r.recover_phase = static_cast<std::uint64_t>(recover_.phase());
  r.jump_phase = static_cast<std::uint64_t>(jump_.phase());
  r.ctrl_source = static_cast<std::uint64_t>(source_);
  r.ctrl_blend = blend_;
  r.ctrl_t_nm = u_[0];
  r.ctrl_tp_nm = u_[1];
  r.ref_position_m = reference_.position_m;
  r.ref_speed_mps = reference_.speed_mps;
  r.ref_leg_length_m = leg_ref_m_;
  r.pred_theta_rad = e.x_predicted[WheelLegIndex::kTheta];
  r.pred_dx_mps = e.x_predicted[WheelLegIndex::kXDot];
  r.pred_phi_rad = e.x_predicted[WheelLegIndex::kPhi];
}

}  // namespace wheelleg::runtime
