#pragma once
/// @file planar_model.hpp
/// The planar (sagittal) jump model of the planner: the wheel-leg robot of
/// dynamics/wheel_leg_model.hpp with a variable leg length L0 driven by a leg force F, and a
/// flight phase. Masses and inertias are those of dynamics::WheelLegParams (lumped over both
/// sides; T, Tp, F are sums over both sides). Derivation: docs/models/planar_jump.md.
///
/// Generalized coordinates q (5) and the state s = [q; dq] (10):
///   0 x        wheel-axle position along the ground, forward              m
///   1 z        wheel-axle height above the ground plane z = 0             m
///   2 theta    leg angle from vertical, > 0 hip ahead of the axle         rad
///   3 L0       virtual-leg length, axle to hip                            m
///   4 phi      body pitch, > 0 body CoM behind the hip (nose up)          rad
///   5..9       their rates (m/s, m/s, rad/s, m/s, rad/s)
/// Input u (3):
///   0 T        wheel torque (on the wheel; reaction on the leg)           N*m
///   1 Tp       hip torque (on the leg towards theta > 0; reaction on body) N*m
///   2 F        leg force, > 0 pushes the hip away from the axle           N
/// Signs of theta, phi, T, Tp: exactly those of dynamics/wheel_leg_model.hpp (its owner). Bodies:
/// wheel (mw, Iw, radius R) at the axle; leg (mp, Ip(L0)) with its CoM at ratio * L0 from the
/// axle along the leg; body (M, IM) with its CoM at hip + l (-sin phi, cos phi).
/// The body's position: hip = axle + L0 (sin theta, cos theta) (the "body x, z" of the issue are
/// functions of q, see BodyCom).
///
/// Phases:
///   kStance  the wheel rolls without slipping on flat ground at height ground_z_m: z = R +
///            ground_z_m and dz = 0 are held (their derivatives are returned 0), the wheel spin
///            is dx / R. Ground force on the wheel: normal Fn (up) and tangential Ft (forward),
///            from the total momentum balance (ContactForces).
///   kFlight  no ground force: the centre of mass is ballistic. The wheel spin is not a state
///            (the wheel is axisymmetric, its spin is decoupled from q); T still acts on the leg
///            (its reaction), the planner holds T = 0 in flight so the spin stays constant.
/// At fixed leg length (dL0 = 0 and F the force that keeps ddL0 = 0, FixedLengthLegForce), the
/// stance accelerations of theta, x, phi are those of dynamics::WheelLegModel at that L0
/// (test PlanarModel.ReducesToTheWheelLegModelAtFixedLegLength).
///
/// Evaluation is const, allocation-free and exception-free; derivatives are exact (forward-mode
/// dual numbers of dynamics/dual.hpp, through the same templated Evaluate).

#include <Eigen/Core>
#include <array>
#include <cmath>

#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::planner {

inline constexpr int kNq = 5;
inline constexpr int kNs = 10;
inline constexpr int kNi = 3;
inline constexpr int kNzp = kNs + kNi;  ///< z = [s; u]
using PlanarState = Eigen::Matrix<double, kNs, 1>;
using PlanarInput = Eigen::Matrix<double, kNi, 1>;

struct PlanarIndex {
  static constexpr int kX = 0, kZ = 1, kTheta = 2, kLegLength = 3, kPhi = 4;
  static constexpr int kXDot = 5, kZDot = 6, kThetaDot = 7, kLegLengthDot = 8, kPhiDot = 9;
  static constexpr int kWheelTorque = 0, kHipTorque = 1, kLegForce = 2;
};

enum class Phase { kStance, kFlight };
const char* ToString(Phase phase);

/// The constant parameters (from dynamics::WheelLegParams, validated there).
struct PlanarParams {
  double g = 9.8, R = 0.0, mw = 0.0, Iw = 0.0, mp = 0.0, ratio = 0.5, M = 0.0, l = 0.0, IM = 0.0;
  bool rod_inertia = true;  ///< Ip = mp (L0^2 + w^2) / 12, else Ip = ip_given
  double w = 0.0, ip_given = 0.0;
  double ground_z_m = 0.0;
  [[nodiscard]] double total_mass_kg() const { return mw + mp + M; }
};

class PlanarModel {
 public:
  explicit PlanarModel(const dynamics::WheelLegParams& params, double ground_z_m = 0.0);
  [[nodiscard]] const PlanarParams& params() const { return p_; }

  /// ds/dt.
  void Dynamics(Phase phase, const PlanarState& s, const PlanarInput& u, PlanarState* sdot) const;
  /// Stance ground force [Fn, Ft] on the wheel (N); zero in flight.
  [[nodiscard]] Eigen::Vector2d ContactForces(Phase phase, const PlanarState& s,
                                              const PlanarInput& u) const;
  /// The leg force that keeps ddL0 = 0 in stance (accelerations are affine in F).
  [[nodiscard]] double FixedLengthLegForce(const PlanarState& s, double wheel_torque_nm,
                                           double hip_torque_nm) const;
  /// Centre of mass of the whole robot [x, z, dx, dz] (m, m/s).
  [[nodiscard]] Eigen::Vector4d CenterOfMass(const PlanarState& s) const;

  /// Exact derivatives at z = [s; u] (13): out = [sdot (10); Fn; Ft] (12), its Jacobian
  /// (12 x 13, row-major, may be null) and sum_r w_r d2 out_r / dz2 (13 x 13 symmetric, row-major).
  void Derivatives(Phase phase, const double* z, double* out, double* jacobian) const;
  void WeightedHessian(Phase phase, const double* z, const double* weights, double* hessian) const;
  /// apex(s) = z_com + dz_com^2 / (2 g): the CoM apex height of a ballistic flight starting at s
  /// (m), its gradient (10) and Hessian (10 x 10, row-major) over s.
  double ApexHeight(const double* s, double* gradient, double* hessian) const;
  /// dz_com(s): the CoM's vertical speed (m/s), its gradient and Hessian over s (as ApexHeight).
  double ComVerticalSpeed(const double* s, double* gradient, double* hessian) const;

  /// The flight's invariants at s: [x_com, z_com, dx_com, dz_com, h_com] (m, m, m/s, m/s,
  /// kg*m^2/s). h_com is the angular momentum about the CoM of the modelled bodies (positive
  /// counter-clockwise seen with x forward and z up, i.e. nose up; the leg turns at -dtheta, the
  /// body at +dphi), the wheel's spin excluded: in flight the wheel spin is decoupled and constant
  /// (T = 0), so with no external force but gravity the CoM is ballistic and h_com is conserved
  /// (test PlanarModel.FlightConservesTheCentroidalMomentum). Value (5) and its Jacobian over s
  /// (5 x 10, row-major, may be null).
  void FlightInvariants(const double* s, double* value, double* jacobian) const;
  /// sum_r weights_r d2 invariant_r / ds2 (10 x 10, row-major).
  void FlightInvariantsHessian(const double* s, const double* weights, double* hessian) const;

  /// The closed form, generic in the scalar type S (double or dual numbers). out: sdot (10)
  /// followed by [Fn, Ft] (2).
  template <typename S>
  static void Evaluate(const PlanarParams& p, Phase phase, const S* s, const S* u, S* out);
  template <typename S>
  static void CenterOfMassOf(const PlanarParams& p, const S* s, S* out);
  /// out: the 5 flight invariants of FlightInvariants.
  template <typename S>
  static void FlightInvariantsOf(const PlanarParams& p, const S* s, S* out);

 private:
  PlanarParams p_;
};

namespace detail {
/// Solves A y = b for a symmetric positive definite n x n A (row-major, n <= 5) by Cholesky
/// without pivoting (valid for a mass matrix); generic in the scalar type.
template <typename S, int N>
void SolveSpd(std::array<S, N * N> a, std::array<S, N> b, S* y) {
  using std::sqrt;
  for (int j = 0; j < N; ++j) {
    S d = a[j * N + j];
    for (int k = 0; k < j; ++k) d -= a[j * N + k] * a[j * N + k];
    d = sqrt(d);
    a[j * N + j] = d;
    for (int i = j + 1; i < N; ++i) {
      S v = a[i * N + j];
      for (int k = 0; k < j; ++k) v -= a[i * N + k] * a[j * N + k];
      a[i * N + j] = v / d;
    }
  }
  for (int i = 0; i < N; ++i) {  // L w = b
    S v = b[i];
    for (int k = 0; k < i; ++k) v -= a[i * N + k] * b[k];
    b[i] = v / a[i * N + i];
  }
  for (int i = N - 1; i >= 0; --i) {  // L' y = w
    S v = b[i];
    for (int k = i + 1; k < N; ++k) v -= a[k * N + i] * b[k];
    b[i] = v / a[i * N + i];
  }
  for (int i = 0; i < N; ++i) y[i] = b[i];
}
}  // namespace detail

template <typename S>
void PlanarModel::CenterOfMassOf(const PlanarParams& p, const S* s, S* out) {
  using std::cos;
  using std::sin;
  const S &x = s[0], &z = s[1], &th = s[2], &L = s[3], &ph = s[4];
  const S &dx = s[5], &dz = s[6], &dth = s[7], &dL = s[8], &dph = s[9];
  const S sth = sin(th), cth = cos(th), sph = sin(ph), cph = cos(ph);
  const double m = p.total_mass_kg();
  const double c = p.ratio;
  // Leg CoM: axle + c L (s, c); body CoM: axle + L (s, c) + l (-sin phi, cos phi).
  out[0] = x + (p.mp * c + p.M) * L * sth / m - (p.M * p.l / m) * sph;
  out[1] = z + (p.mp * c + p.M) * L * cth / m + (p.M * p.l / m) * cph;
  out[2] = dx + (p.mp * c + p.M) * (dL * sth + L * cth * dth) / m - (p.M * p.l / m) * cph * dph;
  out[3] = dz + (p.mp * c + p.M) * (dL * cth - L * sth * dth) / m - (p.M * p.l / m) * sph * dph;
}

template <typename S>
void PlanarModel::FlightInvariantsOf(const PlanarParams& p, const S* s, S* out) {
  using std::cos;
  using std::sin;
  CenterOfMassOf(p, s, out);
  const S &th = s[2], &L = s[3], &ph = s[4];
  const S &dth = s[7], &dL = s[8], &dph = s[9];
  const S sth = sin(th), cth = cos(th), sph = sin(ph), cph = cos(ph);
  const double c = p.ratio, m = p.total_mass_kg();
  // Positions and velocities relative to the axle (h_com does not depend on x, z, dx, dz).
  const S rpx = c * L * sth, rpz = c * L * cth;
  const S upx = c * (dL * sth + L * cth * dth), upz = c * (dL * cth - L * sth * dth);
  const S rbx = L * sth - p.l * sph, rbz = L * cth + p.l * cph;
  const S ubx = dL * sth + L * cth * dth - p.l * cph * dph;
  const S ubz = dL * cth - L * sth * dth - p.l * sph * dph;
  const S rcx = (p.mp * rpx + p.M * rbx) / m, rcz = (p.mp * rpz + p.M * rbz) / m;
  const S ucx = (p.mp * upx + p.M * ubx) / m, ucz = (p.mp * upz + p.M * ubz) / m;
  const S ip = p.rod_inertia ? p.mp * (L * L + p.w * p.w) / 12.0 : S(p.ip_given);
  // sum m_i (r_i - r_c) x (u_i - u_c) = sum m_i r_i x u_i - m r_c x u_c, a x b = a_x b_z - a_z b_x.
  out[4] = p.mp * (rpx * upz - rpz * upx) + p.M * (rbx * ubz - rbz * ubx) -
           m * (rcx * ucz - rcz * ucx) - ip * dth + p.IM * dph;
}

template <typename S>
void PlanarModel::Evaluate(const PlanarParams& p, Phase phase, const S* s, const S* u, S* out) {
  using std::cos;
  using std::sin;
  const S &th = s[2], &L = s[3], &ph = s[4];
  const S &dth = s[7], &dL = s[8], &dph = s[9];
  const S &T = u[0], &Tp = u[1], &F = u[2];
  const S sth = sin(th), cth = cos(th), sph = sin(ph), cph = cos(ph);
  const double c = p.ratio, mp = p.mp, M = p.M, l = p.l;
  // Leg inertia about its CoM and its derivative in L0.
  const S ip = p.rod_inertia ? mp * (L * L + p.w * p.w) / 12.0 : S(p.ip_given);
  const S dip = p.rod_inertia ? mp * L / 6.0 : S(0.0);
  // Point Jacobians (rows x, z; columns q = x, z, theta, L0, phi) and q'' = 0 accelerations.
  // Leg CoM: (x + c L s, z + c L c).
  const S jp_xt = c * L * cth, jp_xl = c * sth, jp_zt = -c * L * sth, jp_zl = c * cth;
  const S ap_x = 2.0 * c * dL * cth * dth - c * L * sth * dth * dth;
  const S ap_z = -2.0 * c * dL * sth * dth - c * L * cth * dth * dth;
  // Body CoM: (x + L s - l sin phi, z + L c + l cos phi).
  const S jb_xt = L * cth, jb_xl = sth, jb_xp = -l * cph, jb_zt = -L * sth, jb_zl = cth,
          jb_zp = -l * sph;
  const S ab_x = 2.0 * dL * cth * dth - L * sth * dth * dth + l * sph * dph * dph;
  const S ab_z = -2.0 * dL * sth * dth - L * cth * dth * dth - l * cph * dph * dph;
  // Mass matrix M(q) = sum m J'J + rotational terms (symmetric, row-major 5 x 5).
  std::array<S, 25> mm;
  const double mt = p.mw + mp + M;
  auto set = [&mm](int r, int col, const S& v) {
    mm[r * 5 + col] = v;
    mm[col * 5 + r] = v;
  };
  set(0, 0, S(mt));
  set(0, 1, S(0.0));
  set(0, 2, mp * jp_xt + M * jb_xt);
  set(0, 3, mp * jp_xl + M * jb_xl);
  set(0, 4, M * jb_xp);
  set(1, 1, S(mt));
  set(1, 2, mp * jp_zt + M * jb_zt);
  set(1, 3, mp * jp_zl + M * jb_zl);
  set(1, 4, M * jb_zp);
  set(2, 2, mp * (jp_xt * jp_xt + jp_zt * jp_zt) + M * (jb_xt * jb_xt + jb_zt * jb_zt) + ip);
  set(2, 3, mp * (jp_xt * jp_xl + jp_zt * jp_zl) + M * (jb_xt * jb_xl + jb_zt * jb_zl));
  set(2, 4, M * (jb_xt * jb_xp + jb_zt * jb_zp));
  set(3, 3, mp * (jp_xl * jp_xl + jp_zl * jp_zl) + M * (jb_xl * jb_xl + jb_zl * jb_zl));
  set(3, 4, M * (jb_xl * jb_xp + jb_zl * jb_zp));
  set(4, 4, M * (jb_xp * jb_xp + jb_zp * jb_zp) + p.IM);
  // Generalized forces minus velocity terms (sum m J' a0, leg inertia terms) and gravity.
  std::array<S, 5> b;
  const double g = p.g;
  b[0] = -(mp * ap_x + M * ab_x);
  b[1] = -(mp * ap_z + M * ab_z) - mt * g;
  b[2] = Tp - T - (mp * (jp_xt * ap_x + jp_zt * ap_z) + M * (jb_xt * ab_x + jb_zt * ab_z)) -
         dip * dL * dth - (mp * jp_zt + M * jb_zt) * g;
  b[3] = F - (mp * (jp_xl * ap_x + jp_zl * ap_z) + M * (jb_xl * ab_x + jb_zl * ab_z)) +
         0.5 * dip * dth * dth - (mp * jp_zl + M * jb_zl) * g;
  b[4] = Tp - M * (jb_xp * ab_x + jb_zp * ab_z) - M * jb_zp * g;
  std::array<S, 5> qdd;
  if (phase == Phase::kStance) {
    // z held: drop row/column 1; the wheel spin dx/R adds Iw/R^2 to M_xx and T/R to the x force.
    std::array<S, 16> m4;
    std::array<S, 4> b4;
    constexpr std::array<int, 4> kKeep = {0, 2, 3, 4};
    for (int i = 0; i < 4; ++i) {
      b4[i] = b[kKeep[i]];
      for (int j = 0; j < 4; ++j) m4[i * 4 + j] = mm[kKeep[i] * 5 + kKeep[j]];
    }
    m4[0] += p.Iw / (p.R * p.R);
    b4[0] += T / p.R;
    std::array<S, 4> y;
    detail::SolveSpd<S, 4>(m4, b4, y.data());
    qdd = {y[0], S(0.0), y[1], y[2], y[3]};
  } else {
    detail::SolveSpd<S, 5>(mm, b, qdd.data());
  }
  for (int i = 0; i < 5; ++i) out[i] = s[5 + i];
  if (phase == Phase::kStance) out[1] = S(0.0);
  for (int i = 0; i < 5; ++i) out[5 + i] = qdd[i];
  // Ground force = rate of the total momentum + weight (stance); 0 in flight.
  if (phase == Phase::kStance) {
    const S ax_p = qdd[0] + jp_xt * qdd[2] + jp_xl * qdd[3] + ap_x;
    const S az_p = jp_zt * qdd[2] + jp_zl * qdd[3] + ap_z;
    const S ax_b = qdd[0] + jb_xt * qdd[2] + jb_xl * qdd[3] + jb_xp * qdd[4] + ab_x;
    const S az_b = jb_zt * qdd[2] + jb_zl * qdd[3] + jb_zp * qdd[4] + ab_z;
    out[10] = mp * az_p + M * az_b + mt * g;
    out[11] = p.mw * qdd[0] + mp * ax_p + M * ax_b;
  } else {
    out[10] = S(0.0);
    out[11] = S(0.0);
  }
}

}  // namespace wheelleg::planner
