#include "wheelleg/mpc/feedback_law.hpp"

#include <algorithm>
#include <cmath>

namespace wheelleg::mpc {
namespace {

State FiniteOrZero(const State& x) {
  State out = x;
  for (int i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out(i))) out(i) = 0.0;
  }
  return out;
}

}  // namespace

State ReferenceState(const MpcReference& reference, double t_s) noexcept {
  State r = State::Zero();
  r(dynamics::WheelLegIndex::kX) = reference.position_m + reference.speed_mps * t_s;
  r(dynamics::WheelLegIndex::kXDot) = reference.speed_mps;
  return r;
}

Input SaturateInput(const Input& u, const dynamics::WheelLegLimits& limits) noexcept {
  Input out;
  const double wt = limits.wheel_torque_max_nm, hp = limits.hip_torque_max_nm;
  out(0) = std::isfinite(u(0)) ? std::clamp(u(0), -wt, wt) : 0.0;
  out(1) = std::isfinite(u(1)) ? std::clamp(u(1), -hp, hp) : 0.0;
  return out;
}

Input LqrLawInput(const Gain& k_lqr, const State& x, const State& x_ref,
                  const dynamics::WheelLegLimits& limits) noexcept {
  return SaturateInput(-(k_lqr * FiniteOrZero(x - x_ref)), limits);
}

Input SensitivityLawInput(const Input& u0, const Gain& k_mpc, const State& x, const State& x0,
                          const dynamics::WheelLegLimits& limits) noexcept {
  return SaturateInput(u0 + k_mpc * FiniteOrZero(x - x0), limits);
}

}  // namespace wheelleg::mpc
