#pragma once
/// @file two_wheel_model.hpp
/// The two-wheel self-balancing robot of seed 000 and seed 001 section 2 (eqs. 2.1.30, 2.2.11,
/// 2.2.12, 2.2.19; seed 000 eqs. 26, 29, 30, 32). Derivation, the convention chosen, and the
/// seeds' disagreements: docs/models/two_wheel.md.
///
/// State X: 0 x [m] axle-centre position, 1 dx [m/s], 2 psi [rad] body pitch from vertical,
/// 3 dpsi [rad/s], 4 phi [rad] yaw, 5 dphi [rad/s]. Input u: 0 T_L, 1 T_R [N*m] wheel torques.
/// Signs (seed 001's convention): x > 0 forward; psi > 0 when the body CoM is ahead of the axle
/// (CoM at x + L sin psi); phi = (x_R - x_L) / D, i.e. counter-clockwise seen from above (z up),
/// a right wheel ahead of the left one turns the robot left. T > 0 drives a wheel forward and
/// pitches the body backwards (reaction). Seed 000 uses delta = (x_L - x_R)/d = -phi.
///
/// Decoupled inputs: T_bal = T_L + T_R (balance), T_yaw with T_L = (T_bal - T_yaw)/2,
/// T_R = (T_bal + T_yaw)/2, so that T_yaw > 0 accelerates phi positively.

#include <Eigen/Core>
#include <array>
#include <cmath>

namespace wheelleg::dynamics {

struct TwoWheelParams {
  double body_mass_kg = 0.0;        ///< M_p
  double wheel_mass_kg = 0.0;       ///< M_r, each side
  double wheel_radius_m = 0.0;      ///< R
  double track_width_m = 0.0;       ///< D, wheel to wheel
  double com_height_m = 0.0;        ///< L, axle to body CoM
  double wheel_inertia_kgm2 = 0.0;  ///< J_r, each wheel
  double pitch_inertia_kgm2 = 0.0;  ///< J_psi, body about its CoM (pitch)
  double yaw_inertia_kgm2 = 0.0;    ///< J_phi, body about the vertical (yaw)
  double gravity_mps2 = 9.8;
  /// The numbers of seed 001's section 2.1 MATLAB script (coaxial mecanum robot):
  /// R = 0.07625, D = 0.31, L = 0.05, M_r = 2 * 0.741, M_p = 4.886, J_r = M_r R^2 / 2,
  /// J_psi = M_p L^2 / 3, J_phi = M_p D^2 / 12, g = 9.8.
  static TwoWheelParams Seed001();
  void Validate() const;
};

using TwoWheelState = Eigen::Matrix<double, 6, 1>;
using TwoWheelInput = Eigen::Matrix<double, 2, 1>;

/// The seed's printed entries of eq. (2.1.30), with the errata applied (M_p^2 in A23, wheel
/// mass in B61).
struct TwoWheelSeedEntries {
  double a23, a43, b21, b41, b61;
};

class TwoWheelModel {
 public:
  explicit TwoWheelModel(const TwoWheelParams& params);
  [[nodiscard]] const TwoWheelParams& params() const { return params_; }

  void Dynamics(const TwoWheelState& x, const TwoWheelInput& u, TwoWheelState* xdot) const;
  void Jacobians(const TwoWheelState& x, const TwoWheelInput& u, TwoWheelState* xdot,
                 Eigen::Matrix<double, 6, 6>* fx, Eigen::Matrix<double, 6, 2>* fu) const;
  void Hessians(const TwoWheelState& x, const TwoWheelInput& u,
                std::array<Eigen::Matrix<double, 8, 8>, 6>* hessians) const;
  /// The 6-state A, B of eq. (2.1.30) at the upright equilibrium.
  void Linearize(Eigen::Matrix<double, 6, 6>* a, Eigen::Matrix<double, 6, 2>* b) const;
  /// Balance subsystem, state [x, dx, psi, dpsi]: eq. (29) with input T_bal = T_L + T_R, or,
  /// with `per_wheel_input`, eq. (30) with input T_L = T_R (so B doubles).
  void BalanceSubsystem(bool per_wheel_input, Eigen::Matrix4d* a,
                        Eigen::Matrix<double, 4, 1>* b) const;
  /// Steering subsystem, state [phi, dphi], input T_yaw: eq. (32).
  void SteeringSubsystem(Eigen::Matrix2d* a, Eigen::Matrix<double, 2, 1>* b) const;
  /// The seed's closed-form entries (2.1.27)-(2.1.29), corrected.
  [[nodiscard]] TwoWheelSeedEntries SeedEntries() const;

  /// Eqs. (2.2.11), (2.2.12) (nonlinear, J_psi in the denominator) and (2.2.19), generic in S.
  template <typename S>
  static void Evaluate(const TwoWheelParams& p, const S* x, const S* u, S* xdot) {
    using std::cos;
    using std::sin;
    const S s = sin(x[2]), c = cos(x[2]);
    const S t_sum = u[0] + u[1];
    const double mpl = p.body_mass_kg * p.com_height_m;
    const double R = p.wheel_radius_m;
    const double m11 = p.body_mass_kg + 2 * p.wheel_mass_kg + 2 * p.wheel_inertia_kgm2 / (R * R);
    const S m12 = mpl * c;
    const double m22 = p.pitch_inertia_kgm2 + mpl * p.com_height_m;
    const S b1 = t_sum / R + mpl * x[3] * x[3] * s;
    const S b2 = (mpl * p.gravity_mps2) * s - t_sum;
    const S inv_det = 1.0 / (m11 * m22 - m12 * m12);
    const double D = p.track_width_m;
    const double yaw_gain =
        D / (D * D * (p.wheel_mass_kg * R + p.wheel_inertia_kgm2 / R) + 2 * p.yaw_inertia_kgm2 * R);
    xdot[0] = x[1];
    xdot[1] = (m22 * b1 - m12 * b2) * inv_det;
    xdot[2] = x[3];
    xdot[3] = (m11 * b2 - m12 * b1) * inv_det;
    xdot[4] = x[5];
    xdot[5] = yaw_gain * (u[1] - u[0]);
  }

 private:
  TwoWheelParams params_;
};

}  // namespace wheelleg::dynamics
