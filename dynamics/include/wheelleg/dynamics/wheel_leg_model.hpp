#pragma once
/// @file wheel_leg_model.hpp
/// The wheel-legged robot of seed 001 section 4.1 (eqs. 4.1.1-4.1.9): wheel, virtual leg (a rod
/// from the wheel axle to the hip) and body, in the sagittal plane. Derivation, sign conventions
/// and the seed's errata: docs/models/wheel_leg.md.
///
/// State X (index: symbol, meaning, unit):
///   0 theta      leg angle from vertical                        rad
///   1 dtheta     its rate                                       rad/s
///   2 x          wheel-axle displacement along the ground       m
///   3 dx         wheel-axle speed                               m/s
///   4 phi        body pitch from horizontal                     rad
///   5 dphi       its rate                                       rad/s
/// Input u:
///   0 T          wheel torque (motor on wheel, reaction on leg) N*m
///   1 Tp         hip torque (motor on leg, reaction on body)    N*m
///
/// Sign convention (side view, x forward to the right, z up):
///   x > 0 forward. theta > 0 when the hip is ahead of the wheel axle (hip at x + L0 sin theta):
///   the leg turns clockwise in this view. phi > 0 when the body's centre of mass is behind the
///   hip (CoM at hip + l(-sin phi, cos phi)): the body turns counter-clockwise, i.e. nose up.
///   T > 0 drives the wheel clockwise (rolling forward) and pushes the leg towards theta < 0.
///   Tp > 0 drives the leg towards theta > 0 and the body towards phi > 0. The hip joint angle is
///   alpha = theta + phi. Upright equilibrium: X = 0, u = 0.
///
/// The model is the seed's lumped planar robot: the two wheels and the two legs act as one
/// (masses and inertias are those of both sides together, T and Tp the sum over both sides).
/// L0 (the virtual-leg length) is a parameter, not a state: the leg CoM sits at L = ratio*L0
/// above the axle and LM = L0 - L below the hip; its inertia follows L0 (see WheelLegParams).

#include <Eigen/Core>
#include <array>

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/dynamics/differentiate.hpp"

namespace wheelleg::dynamics {

/// Indices into the wheel-leg state and input vectors.
struct WheelLegIndex {
  static constexpr int kTheta = 0;
  static constexpr int kThetaDot = 1;
  static constexpr int kX = 2;
  static constexpr int kXDot = 3;
  static constexpr int kPhi = 4;
  static constexpr int kPhiDot = 5;
  static constexpr int kWheelTorque = 0;
  static constexpr int kHipTorque = 1;
};

inline constexpr int kWheelLegNx = 6;
inline constexpr int kWheelLegNu = 2;
using WheelLegState = Eigen::Matrix<double, 6, 1>;
using WheelLegInput = Eigen::Matrix<double, 2, 1>;
using WheelLegStateMatrix = Eigen::Matrix<double, 6, 6>;
using WheelLegInputMatrix = Eigen::Matrix<double, 6, 2>;
/// Second derivatives over z = [X; u] (8 x 8).
using WheelLegZMatrix = Eigen::Matrix<double, 8, 8>;

/// How the leg's inertia about its CoM depends on the leg length.
enum class LegInertiaModel {
  kRodWithWidth,  ///< Ip = mp (L0^2 + w^2) / 12 (the seed's get_k_length)
  kGiven,         ///< a constant Ip
};

/// Physical parameters of the robot, validated. Masses and inertias are lumped over both sides.
struct WheelLegParams {
  double gravity_mps2 = 9.8;
  double wheel_radius_m = 0.0;      ///< R
  double wheel_mass_kg = 0.0;       ///< mw
  double wheel_inertia_kgm2 = 0.0;  ///< Iw (about the axle)
  double leg_mass_kg = 0.0;         ///< mp
  double leg_com_ratio = 0.5;       ///< L / L0: 0 at the axle, 1 at the hip
  LegInertiaModel leg_inertia_model = LegInertiaModel::kRodWithWidth;
  double leg_inertia_width_m = 0.0;  ///< w, for kRodWithWidth
  double leg_inertia_kgm2 = 0.0;     ///< Ip, for kGiven
  double body_mass_kg = 0.0;         ///< M
  double body_com_offset_m = 0.0;    ///< l: hip to body CoM
  double body_inertia_kgm2 = 0.0;    ///< IM (about the body CoM)
  double leg_length_min_m = 0.0;     ///< usable virtual-leg range
  double leg_length_max_m = 0.0;

  /// Reads the `dynamics:` section (see config/dm_balance.yaml). Throws common::ConfigError
  /// naming file, key, value and allowed range. Calls Finish() on the section.
  static WheelLegParams FromConfig(const common::ConfigSection& section);
  /// Throws common::ConfigError (source "parameters") if a field is invalid.
  void Validate() const;
};

/// The parameters at one leg length: the symbols of seed 001 table 4.1.
struct WheelLegPhysical {
  double R = 0.0, L = 0.0, LM = 0.0, l = 0.0;
  double mw = 0.0, mp = 0.0, M = 0.0;
  double Iw = 0.0, Ip = 0.0, IM = 0.0, g = 0.0;
};

/// Actuator and state limits of the lumped model (used by the MPC and by safety checks).
struct WheelLegLimits {
  double wheel_torque_max_nm = 0.0;  ///< |T| bound (both wheels together)
  double hip_torque_max_nm = 0.0;    ///< |Tp| bound (both legs together)
  double theta_max_rad = 0.0;        ///< |theta| bound for planning
  double phi_max_rad = 0.0;          ///< |phi| bound for planning
  /// Reads the `limits:` section; throws common::ConfigError.
  static WheelLegLimits FromConfig(const common::ConfigSection& section);
};

/// The nonlinear model dX/dt = f(X, u; L0) with exact derivatives. Immutable; all evaluation
/// methods are const, allocate nothing and never throw.
class WheelLegModel {
 public:
  explicit WheelLegModel(const WheelLegParams& params);

  [[nodiscard]] const WheelLegParams& params() const { return params_; }
  /// The symbols R, L, LM, l, mw, mp, M, Iw, Ip, IM, g at leg length L0.
  [[nodiscard]] WheelLegPhysical PhysicalAt(double leg_length_m) const;

  /// dX/dt.
  void Dynamics(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                WheelLegState* xdot) const;
  /// dX/dt and its Jacobians df/dX, df/du.
  void Jacobians(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                 WheelLegState* xdot, WheelLegStateMatrix* fx, WheelLegInputMatrix* fu) const;
  /// d2 f_r / dz2 for each of the 6 outputs, z = [X; u].
  void Hessians(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                std::array<WheelLegZMatrix, 6>* hessians) const;
  /// sum_r weights_r d2 f_r / dz2 (for a Lagrangian Hessian).
  void WeightedHessian(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                       const WheelLegState& weights, WheelLegZMatrix* hessian) const;
  /// A = df/dX, B = df/du at the upright equilibrium X = 0, u = 0.
  void Linearize(double leg_length_m, WheelLegStateMatrix* a, WheelLegInputMatrix* b) const;

  /// The closed form, generic in the scalar type (double or dual numbers):
  /// accelerations from the 3 x 3 mass-matrix form of eqs. 4.1.1-4.1.9, solved by the adjugate.
  template <typename S>
  static void Evaluate(const WheelLegPhysical& p, const S* x, const S* u, S* xdot);

  /// Entries of z = [X; u] the model depends on (x, index 2, does not appear).
  static constexpr std::array<int, 6> kActive = {0, 1, 4, 5, 6, 7};

 private:
  WheelLegParams params_;
};

template <typename S>
void WheelLegModel::Evaluate(const WheelLegPhysical& p, const S* x, const S* u, S* xdot) {
  using std::cos;
  using std::sin;
  const S& th = x[0];
  const S& dth = x[1];
  const S& ph = x[4];
  const S& dph = x[5];
  const S& T = u[0];
  const S& Tp = u[1];
  const double H = p.L + p.LM;            // wheel axle to hip
  const double a = p.mp * p.L + p.M * H;  // first moment of leg + body about the axle
  const S sth = sin(th), cth = cos(th), sph = sin(ph), cph = cos(ph);
  const S sa = sin(th + ph), ca = cos(th + ph);
  // Mass matrix over q = (theta, x, phi), symmetric.
  const double m11 = p.mp * p.L * p.L + p.Ip + p.M * H * H;
  const S m12 = a * cth;
  const S m13 = -(p.M * H * p.l) * ca;
  const double m22 = p.mw + p.Iw / (p.R * p.R) + p.mp + p.M;
  const S m23 = -(p.M * p.l) * cph;
  const double m33 = p.M * p.l * p.l + p.IM;
  // Right-hand side: generalized forces minus velocity and gravity terms.
  const S dth2 = dth * dth, dph2 = dph * dph;
  const S b1 = Tp - T - (p.M * H * p.l) * sa * dph2 + (a * p.g) * sth;
  const S b2 = T / p.R + a * sth * dth2 - (p.M * p.l) * sph * dph2;
  const S b3 = Tp - (p.M * H * p.l) * sa * dth2 + (p.M * p.g * p.l) * sph;
  // Adjugate of the symmetric 3 x 3 mass matrix.
  const S c11 = m22 * m33 - m23 * m23;
  const S c12 = m13 * m23 - m12 * m33;
  const S c13 = m12 * m23 - m13 * m22;
  const S c22 = m11 * m33 - m13 * m13;
  const S c23 = m12 * m13 - m11 * m23;
  const S c33 = m11 * m22 - m12 * m12;
  const S inv_det = 1.0 / (m11 * c11 + m12 * c12 + m13 * c13);
  xdot[0] = dth;
  xdot[1] = (c11 * b1 + c12 * b2 + c13 * b3) * inv_det;
  xdot[2] = x[3];
  xdot[3] = (c12 * b1 + c22 * b2 + c23 * b3) * inv_det;
  xdot[4] = dph;
  xdot[5] = (c13 * b1 + c23 * b2 + c33 * b3) * inv_det;
}

}  // namespace wheelleg::dynamics
