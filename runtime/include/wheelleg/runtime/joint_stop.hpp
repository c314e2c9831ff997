#pragma once
/// @file joint_stop.hpp
/// What the runtime does near the hip joints' angle limits (the robot file's
/// five_bar.phi1_limits_rad / phi4_limits_rad, kinematics::JointLimits, five-bar frame,
/// docs/robots.md "Joint-angle limits"): the leg-length reference is kept inside them at the
/// measured leg angle, and a joint inside the stop band gets its torque toward the stop faded
/// out. Both real-time: noexcept, allocation-free, no lock.

#include "wheelleg/kinematics/five_bar.hpp"

namespace wheelleg::runtime {

/// Width of the band before each joint limit in which torque toward that limit is faded [rad].
/// 0.1 rad: at the presets' legs (dL0/dphi about 0.05-0.15 m/rad) a few cm of leg stroke, and
/// outside the band at every length of control.leg_length_range_m with the leg vertical (the
/// nearest limit is 0.6 rad away there, docs/robots.md).
inline constexpr double kJointStopBandRad = 0.1;

/// Scales each hip torque that drives its joint TOWARD the limit it is nearer to in that
/// direction: tau_i > 0 drives phi_i up (virtual work T . dq, five-bar frame), so a positive
/// torque is scaled by clamp((max_i - phi_i) / band_rad, 0, 1) and a negative one by
/// clamp((phi_i - min_i) / band_rad, 0, 1): full torque farther than band_rad from the limit, a
/// linear fade inside the band, none at or beyond the limit. A torque away from the limit is
/// unchanged (the leg may always be driven back). The two joints are scaled independently (the
/// direction of (F, Tp) is NOT kept: safety of the linkage first). A non-finite angle or a
/// band_rad <= 0 leaves the torques unchanged. Returns true when a torque was reduced (the
/// runtime counts such a cycle in counters().clamped_commands).
bool LimitTorqueTowardStops(const kinematics::JointLimits& limits, double band_rad, double phi1_rad,
                            double phi4_rad, double* tau1_nm, double* tau4_nm) noexcept;

/// The leg-length reference [m] a leg at virtual-leg angle phi0_rad (five-bar frame, the measured
/// pose) can be driven to without leaving the joint limits: reference_m itself when its inverse
/// kinematics at phi0_rad lies inside them (status kOk or kNearSingular); otherwise the length
/// nearest to it, between measured_m and reference_m, where the IK reaches a limit (bisection,
/// 40 halvings: below 1e-12 of the interval). measured_m when the measured length itself is
/// outside (or not reachable) at phi0_rad: the leg is held where it is. Non-finite input:
/// measured_m if finite, else reference_m.
double LegLengthWithinJointLimits(const kinematics::FiveBar& leg, double phi0_rad,
                                  double measured_m, double reference_m) noexcept;

}  // namespace wheelleg::runtime
