#pragma once
/// @file mpc_link.hpp
/// What the real-time loop and the MPC thread exchange (one Mailbox each way, spsc_queue.hpp).
/// Both values are trivially copyable and fixed-size (plain arrays: Eigen's fixed-size types are
/// not trivially copyable; Map them with the helpers below), so publishing or taking one never
/// allocates, blocks or throws.
///
///   loop -> MPC thread:  MpcRequest  (the state at one sampling instant, the reference, L0)
///   MPC thread -> loop:  MpcPlan     (the solve's u0, K_mpc at x0, its status and timing)
///
/// Conventions (owner: mpc/feedback_law.hpp): the loop applies a plan while it is fresh as
///     u = sat(u0 + K_mpc (x - x0))          K_mpc = du0/dx0 (PLUS sign: K_mpc ~ -K_lqr)
/// and the LQR law u = sat(-K(L0) (x - x_ref(t))) otherwise; x_ref(t) follows `reference` from
/// request_stamp_ns on. State and input units and signs: dynamics/wheel_leg_model.hpp (lumped
/// model: x, dx, theta, dtheta, phi, dphi; T wheel, Tp hip).

#include <array>
#include <cstdint>
#include <type_traits>

#include "wheelleg/mpc/feedback_law.hpp"
#include "wheelleg/mpc/mpc_controller.hpp"

namespace wheelleg::runtime {

/// Storage of a lumped state, an input and a gain (column-major, as Eigen).
using StateArray = std::array<double, dynamics::kWheelLegNx>;
using InputArray = std::array<double, dynamics::kWheelLegNu>;
using GainArray = std::array<double, dynamics::kWheelLegNu * dynamics::kWheelLegNx>;

inline Eigen::Map<mpc::State> AsState(StateArray& a) noexcept {
  return Eigen::Map<mpc::State>(a.data());
}
inline Eigen::Map<const mpc::State> AsState(const StateArray& a) noexcept {
  return Eigen::Map<const mpc::State>(a.data());
}
inline Eigen::Map<mpc::Input> AsInput(InputArray& a) noexcept {
  return Eigen::Map<mpc::Input>(a.data());
}
inline Eigen::Map<const mpc::Input> AsInput(const InputArray& a) noexcept {
  return Eigen::Map<const mpc::Input>(a.data());
}
inline Eigen::Map<mpc::Gain> AsGain(GainArray& a) noexcept {
  return Eigen::Map<mpc::Gain>(a.data());
}
inline Eigen::Map<const mpc::Gain> AsGain(const GainArray& a) noexcept {
  return Eigen::Map<const mpc::Gain>(a.data());
}

/// The loop's request for one solve.
struct MpcRequest {
  std::uint64_t cycle = 0;      ///< loop cycle of the sampling instant
  std::int64_t stamp_ns = 0;    ///< monotonic time of the sampling instant [ns]
  StateArray x{};               ///< lumped state at stamp_ns
  mpc::MpcReference reference;  ///< speed / position command at stamp_ns
  double leg_length_m = 0.0;    ///< mean leg length L0 at stamp_ns
};

/// One solve's result as the loop uses it.
struct MpcPlan {
  std::uint64_t request_cycle = 0;    ///< MpcRequest::cycle it answers
  std::int64_t request_stamp_ns = 0;  ///< MpcRequest::stamp_ns (x0's instant)
  std::int64_t done_ns = 0;           ///< monotonic time the solve finished [ns]
  mpc::MpcStatus status = mpc::MpcStatus::kNotConverged;
  bool usable = false;          ///< a converged MPC solution with a verified K_mpc
  StateArray x0{};              ///< the state it was solved from
  InputArray u0{};              ///< the MPC's first input [N*m]
  GainArray k_mpc{};            ///< du0/dx0
  mpc::MpcReference reference;  ///< the reference it was solved for
  double leg_length_m = 0.0;
  double solve_time_s = 0.0;
  int iterations = 0;
};

/// The request for the lumped state `x` sampled at `stamp_ns` in loop cycle `cycle`.
[[nodiscard]] inline MpcRequest MakeMpcRequest(std::uint64_t cycle, std::int64_t stamp_ns,
                                               const mpc::State& x,
                                               const mpc::MpcReference& reference,
                                               double leg_length_m) noexcept {
  MpcRequest r;
  r.cycle = cycle;
  r.stamp_ns = stamp_ns;
  AsState(r.x) = x;
  r.reference = reference;
  r.leg_length_m = leg_length_m;
  return r;
}

/// The plan of one MpcController::Solve(AsState(request.x), request.reference,
/// request.leg_length_m) that finished at done_ns. usable = !fallback && has_sensitivity: only a
/// converged solution with a verified K_mpc is applied; otherwise u0/k_mpc stay zero and the loop
/// runs the LQR.
[[nodiscard]] inline MpcPlan PlanFromSolution(const MpcRequest& request,
                                              const mpc::MpcSolution& solution,
                                              std::int64_t done_ns) noexcept {
  MpcPlan p;
  p.request_cycle = request.cycle;
  p.request_stamp_ns = request.stamp_ns;
  p.done_ns = done_ns;
  p.status = solution.status;
  p.usable = !solution.fallback && solution.has_sensitivity && solution.u0_mpc.allFinite() &&
             solution.k_mpc.allFinite();
  p.x0 = request.x;
  if (p.usable) {
    AsInput(p.u0) = solution.u0_mpc;
    AsGain(p.k_mpc) = solution.k_mpc;
  }
  p.reference = request.reference;
  p.leg_length_m = request.leg_length_m;
  p.solve_time_s = solution.solve_time_s;
  p.iterations = solution.iterations;
  return p;
}

static_assert(std::is_trivially_copyable_v<MpcRequest>);
static_assert(std::is_trivially_copyable_v<MpcPlan>);

}  // namespace wheelleg::runtime
