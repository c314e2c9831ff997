#pragma once
/// @file feedback_law.hpp
/// The two feedback laws a fast loop applies around the MPC, in one place (the one owner of their
/// sign conventions). Both are allocation-free, never throw and never return a non-finite torque.
///
///   LQR (the fallback, and the plain LQR controller):
///       u = sat(-K_lqr (x - x_ref(t)))          K_lqr: the LQR gain, u = -K x convention
///   MPC sensitivity (between solves, while the last solve is fresh):
///       u = sat(u0 + K_mpc (x - x0))            K_mpc = du0/dx0 (PLUS sign: K_mpc ~ -K_lqr)
///
/// x_ref(t) = [0, 0, position_m + speed_mps t, speed_mps, 0, 0]: the reference of MpcReference
/// at time t after the solve (an exact trajectory of the model, upright with u = 0). sat clamps
/// each torque to its limit (|T| <= wheel_torque_max_nm, |Tp| <= hip_torque_max_nm). State,
/// input, units and signs: dynamics/wheel_leg_model.hpp.

#include <Eigen/Core>

#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::mpc {

using State = dynamics::WheelLegState;
using Input = dynamics::WheelLegInput;
/// A 2 x 6 feedback gain (N*m per state unit).
using Gain = Eigen::Matrix<double, dynamics::kWheelLegNu, dynamics::kWheelLegNx>;

/// The speed / position command: x_ref(t) = position_m + speed_mps t, dx_ref = speed_mps.
struct MpcReference {
  double position_m = 0.0;
  double speed_mps = 0.0;
};

/// x_ref(t_s) of `reference` (t_s seconds after the solve that received it).
[[nodiscard]] State ReferenceState(const MpcReference& reference, double t_s) noexcept;

/// Each torque clamped to its limit; a non-finite torque becomes 0.
[[nodiscard]] Input SaturateInput(const Input& u, const dynamics::WheelLegLimits& limits) noexcept;

/// u = sat(-K_lqr (x - x_ref)). A non-finite entry of x - x_ref counts as 0 (the torque is never
/// NaN).
[[nodiscard]] Input LqrLawInput(const Gain& k_lqr, const State& x, const State& x_ref,
                                const dynamics::WheelLegLimits& limits) noexcept;

/// u = sat(u0 + K_mpc (x - x0)), K_mpc = du0/dx0 of the solve at x0. A non-finite entry of
/// x - x0 counts as 0.
[[nodiscard]] Input SensitivityLawInput(const Input& u0, const Gain& k_mpc, const State& x,
                                        const State& x0,
                                        const dynamics::WheelLegLimits& limits) noexcept;

}  // namespace wheelleg::mpc
