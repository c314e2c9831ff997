#include "wheelleg/runtime/joint_stop.hpp"

#include <algorithm>
#include <cmath>

namespace wheelleg::runtime {
namespace {

/// The factor of a torque of sign tau at angle phi in [lo, hi].
double StopFactor(double lo, double hi, double band, double phi, double tau) noexcept {
  const double room = tau > 0.0 ? hi - phi : tau < 0.0 ? phi - lo : band;
  return std::clamp(room / band, 0.0, 1.0);
}

bool InsideLimits(const kinematics::FiveBar& leg, double l0, double phi0) noexcept {
  kinematics::JointVector q;
  const kinematics::FiveBarStatus st = leg.Inverse(l0, phi0, &q);
  return st == kinematics::FiveBarStatus::kOk || st == kinematics::FiveBarStatus::kNearSingular;
}

}  // namespace

bool LimitTorqueTowardStops(const kinematics::JointLimits& limits, double band_rad, double phi1_rad,
                            double phi4_rad, double* tau1_nm, double* tau4_nm) noexcept {
  if (!(band_rad > 0.0) || !std::isfinite(phi1_rad) || !std::isfinite(phi4_rad)) return false;
  const double k1 =
      StopFactor(limits.phi1_min_rad, limits.phi1_max_rad, band_rad, phi1_rad, *tau1_nm);
  const double k4 =
      StopFactor(limits.phi4_min_rad, limits.phi4_max_rad, band_rad, phi4_rad, *tau4_nm);
  *tau1_nm *= k1;
  *tau4_nm *= k4;
  return k1 < 1.0 || k4 < 1.0;
}

double LegLengthWithinJointLimits(const kinematics::FiveBar& leg, double phi0_rad,
                                  double measured_m, double reference_m) noexcept {
  if (!std::isfinite(phi0_rad) || !std::isfinite(measured_m) || !std::isfinite(reference_m)) {
    return std::isfinite(measured_m) ? measured_m : reference_m;
  }
  if (InsideLimits(leg, reference_m, phi0_rad)) return reference_m;
  if (!InsideLimits(leg, measured_m, phi0_rad)) return measured_m;
  double inside = measured_m;
  double outside = reference_m;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (inside + outside);
    (InsideLimits(leg, mid, phi0_rad) ? inside : outside) = mid;
  }
  return inside;
}

}  // namespace wheelleg::runtime
