#pragma once
/// @file support_force.hpp
/// Ground (normal) force per wheel from the measured joint torques, and an off-ground detector
/// with hysteresis (docs/estimation.md section 6).
///
/// Per leg, with the virtual wrench (F, Tp) = J^-T T from the measured joint torques
/// (kinematics::FiveBar::JointToVirtual), the measured wheel torque T_w (model sense) and the leg
/// treated as massless, the vertical force the leg pushes the wheel down with is (from the model's
/// eq. 4.1.6 and the force along the leg, docs/estimation.md E6.1)
///     P = F cos(theta) + (T_w - Tp) sin(theta) / L0,
/// the wheel's vertical acceleration (wheel below the hip: z_w = z_hip - L0 cos(theta))
///     ddz_w = ddz_hip - ddL0 cos th + 2 dL0 dth sin th + L0 ddth sin th + L0 dth^2 cos th,
/// and the ground force on the wheel
///     F_N = P + m_w g + m_w ddz_w.                                             (E6.2)
/// ddL0 and ddtheta are filtered derivatives of dL0 and dtheta: a first-order low-pass
/// differentiator with cut-off derivative_cutoff_hz, alpha = dt / (tau + dt), tau = 1/(2 pi fc):
///     d+ = d + alpha ((r - r_prev)/dt - d)                                      (E6.3)
/// (the first step after Reset gives 0). ddz_hip is the IMU's world vertical acceleration.

#include <cstdint>

#include "wheelleg/estimation/leg_estimate.hpp"
#include "wheelleg/estimation/status.hpp"

namespace wheelleg::estimation {

struct SupportForceConfig {
  double wheel_mass_kg = 0.0;  ///< m_w of ONE wheel (with its motor) [kg]
  double gravity_mps2 = 9.81;
  double derivative_cutoff_hz = 30.0;  ///< of the leg-acceleration filter (E6.3)
  double max_dt_s = 0.1;
  void Validate() const;  ///< throws common::ConfigError naming the field
};

struct SupportForce {
  double normal_force_n = 0.0;         ///< F_N (E6.2), > 0 ground pushes up
  double leg_push_n = 0.0;             ///< P
  double leg_force_n = 0.0;            ///< F (virtual, along the leg)
  double leg_torque_nm = 0.0;          ///< Tp (virtual, per leg)
  double leg_length_accel_mps2 = 0.0;  ///< filtered ddL0
  double theta_accel_radps2 = 0.0;     ///< filtered ddtheta
  double wheel_vertical_accel_mps2 = 0.0;
};

/// One leg's support-force estimator (holds the derivative filter state).
class SupportForceEstimator {
 public:
  explicit SupportForceEstimator(const SupportForceConfig& config);  ///< throws ConfigError
  void Reset() noexcept;
  /// kInvalidInput/kInvalidDt: nothing changes. kSingular: JointToVirtual cannot invert J here;
  /// the derivative filters are updated, *out untouched. kOk otherwise.
  [[nodiscard]] EstimationStatus Step(double dt_s, const kinematics::FiveBar& leg,
                                      const LegEstimate& estimate, const LegReading& reading,
                                      double hip_vertical_accel_mps2, SupportForce* out) noexcept;

 private:
  SupportForceConfig config_;
  bool primed_ = false;
  double prev_dl0_ = 0.0;
  double prev_dtheta_ = 0.0;
  double ddl0_ = 0.0;
  double ddtheta_ = 0.0;
};

/// Off-ground detector thresholds. Hysteresis: lift-off below lift_off_below_n held for
/// lift_off_hold_s; touch-down above touch_down_above_n held for touch_down_hold_s.
struct ContactConfig {
  double lift_off_below_n = 5.0;
  double touch_down_above_n = 10.0;  ///< must exceed lift_off_below_n
  double lift_off_hold_s = 0.03;
  double touch_down_hold_s = 0.01;
  bool start_on_ground = true;
  void Validate() const;  ///< throws common::ConfigError naming the field
};

enum class ContactState { kOnGround, kOffGround };

/// The detector. Step() is allocation-free and noexcept.
class ContactDetector {
 public:
  explicit ContactDetector(const ContactConfig& config);  ///< throws ConfigError
  void Reset() noexcept;
  /// Feeds one support force. kInvalidInput / kInvalidDt: state held, hold timer restarted.
  [[nodiscard]] EstimationStatus Step(double dt_s, double normal_force_n) noexcept;
  [[nodiscard]] ContactState state() const { return state_; }
  [[nodiscard]] bool on_ground() const { return state_ == ContactState::kOnGround; }
  /// Number of state changes since construction.
  [[nodiscard]] std::uint64_t transitions() const { return transitions_; }

 private:
  ContactConfig config_;
  ContactState state_;
  double timer_s_ = 0.0;
  std::uint64_t transitions_ = 0;
};

}  // namespace wheelleg::estimation
