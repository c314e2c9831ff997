#pragma once
/// @file five_bar_generic.hpp
/// The closed-form five-bar kinematics of five_bar.hpp, generic in the scalar type S: double
/// (what kinematics::FiveBar evaluates, bit for bit) or a forward-mode dual number such as
/// dynamics::Dual<double, N> and the nested dynamics::Dual<dynamics::Dual<double, N>, N> (exact
/// first and second derivatives, e.g. for the planner's joint-torque constraints). Frame, angles,
/// assembly mode and the regularised Jacobian: five_bar.hpp, docs/kinematics.md.
///
/// S requirements: +, -, *, / among S and with double; sin, cos, sqrt found by argument-dependent
/// lookup (std:: for double); for a non-double S, members `v` (the value, itself a valid S) and
/// `d` (a std::array of derivatives of the type of `v`), the layout of dynamics::Dual. This header
/// does not include dynamics/: the two functions a dual lacks (atan2, acos) are defined here on
/// that layout. Branches (reachability, the singular band, the clamp of a cosine) are taken on
/// the value; a clamped quantity is a constant (zero derivative).
///
/// Everything is allocation-free, exception-free and noexcept for double and for dual numbers
/// (fixed-size std::array storage).

#include <cmath>
#include <cstddef>
#include <numbers>
#include <type_traits>

#include "wheelleg/kinematics/five_bar.hpp"

namespace wheelleg::kinematics::generic {

/// Slack of the joint-limit tests [rad] (IK round trips land on a limit to within rounding).
inline constexpr double kJointLimitSlackRad = 1e-12;

/// The whole-turn shift 2*pi*k [rad] that puts a joint angle into its limit window [lo, hi]:
/// the representative angle + 2*pi*k inside the window (with kJointLimitSlackRad) if one exists,
/// else the one nearest to the window's middle. The one owner of the joint angles' window (the
/// IK of kinematics::FiveBar and the planner's joint rows); a constant, so adding it to a dual
/// number keeps the derivatives of the closed form.
inline double JointWindowShiftRad(double angle_rad, double lo_rad, double hi_rad) noexcept {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  const auto inside = [&](double a) {
    return a >= lo_rad - kJointLimitSlackRad && a <= hi_rad + kJointLimitSlackRad;
  };
  double shift = std::round((0.5 * (lo_rad + hi_rad) - angle_rad) / kTwoPi) * kTwoPi;
  for (const double cand : {shift - kTwoPi, shift + kTwoPi}) {
    if (inside(angle_rad + cand) && !inside(angle_rad + shift)) shift = cand;
  }
  return shift;
}

/// The value of a double or of a (nested) dual number.
template <typename S>
constexpr double ValueOf(const S& a) noexcept {
  if constexpr (std::is_floating_point_v<S>) {
    return static_cast<double>(a);
  } else {
    return ValueOf(a.v);
  }
}

/// atan2(y, x) with d atan2 = (x dy - y dx) / (x^2 + y^2).
template <typename S>
S Atan2(const S& y, const S& x) noexcept {
  if constexpr (std::is_floating_point_v<S>) {
    return std::atan2(y, x);
  } else {
    S r;
    r.v = Atan2(y.v, x.v);
    const auto den = x.v * x.v + y.v * y.v;
    for (std::size_t i = 0; i < r.d.size(); ++i) r.d[i] = (x.v * y.d[i] - y.v * x.d[i]) / den;
    return r;
  }
}

/// acos(u), |u| < 1 for finite derivatives: d acos = -du / sqrt(1 - u^2).
template <typename S>
S Acos(const S& u) noexcept {
  if constexpr (std::is_floating_point_v<S>) {
    return std::acos(u);
  } else {
    using std::sqrt;
    S r;
    r.v = Acos(u.v);
    const auto k = -1.0 / sqrt(1.0 - u.v * u.v);
    for (std::size_t i = 0; i < r.d.size(); ++i) r.d[i] = k * u.d[i];
    return r;
  }
}

/// std::clamp on the value: a clamped result is the constant bound.
template <typename S>
S ClampValue(const S& a, double lo, double hi) noexcept {
  const double v = ValueOf(a);
  if (v < lo) return S(lo);
  if (hi < v) return S(hi);
  return a;
}

/// Everything FK computes, in S. Vectors as (x, y) components in the five-bar frame.
template <typename S>
struct Pose {
  S u1x, u1y;  ///< (cos phi1, sin phi1)
  S u2x, u2y;  ///< direction of BC
  S u3x, u3y;  ///< direction of DC
  S u4x, u4y;  ///< (cos phi4, sin phi4)
  S bx, by;    ///< knee B [m]
  S cx, cy;    ///< wheel axle C [m]
  S dx, dy;    ///< knee D [m]
  S mcx, mcy;  ///< C - M [m]
  S leg_length;
  /// J = d(L0, phi0)/d(phi1, phi4), row-major: j00 = dL0/dphi1, j01 = dL0/dphi4,
  /// j10 = dphi0/dphi1, j11 = dphi0/dphi4 (regularised when near_singular, five_bar.hpp).
  S j00, j01, j10, j11;
  S knee_sin;  ///< sin(phi3 - phi2)
  bool near_singular = false;
};

/// Rounding slack of a cosine argument before it counts as out of [-1, 1] (unreachable).
inline constexpr double kCosSlack = 1e-12;

/// Forward kinematics and the closed-form J (eqs. 4.2.1-4.2.8 and 4.2.14-4.2.17 of seed 001
/// with the errata of docs/kinematics.md). Returns false (pose partly written) when the links
/// cannot close: B == D, |cos| beyond 1 + kCosSlack, or C at M. The angles phi2, phi3, phi0 are
/// not computed here (ForwardAngles), J needs none.
template <typename S>
bool Forward(const FiveBarGeometry& g, double singular_sin_min, const S& phi1, const S& phi4,
             Pose<S>* p) noexcept {
  using std::cos;
  using std::sin;
  using std::sqrt;
  // Unit vectors u_i = (cos phi_i, sin phi_i); sin(phi_a - phi_b) = u_b x u_a and
  // cos(phi_a - phi_b) = u_a . u_b, so J needs no further trigonometry.
  p->u1x = cos(phi1);
  p->u1y = sin(phi1);
  p->u4x = cos(phi4);
  p->u4y = sin(phi4);
  p->bx = g.l1_m * p->u1x;
  p->by = g.l1_m * p->u1y;
  p->dx = g.l5_m + g.l4_m * p->u4x;
  p->dy = 0.0 + g.l4_m * p->u4y;
  // Eq. 4.2.3: A0 cos(phi2) + B0 sin(phi2) = C0, i.e. cos(phi2 - psi) = C0 / (2 l2 |BD|) with psi
  // the direction B->D. The root with sin(phi2 - psi) >= 0 puts C on the +y (wheel) side of
  // B->D; it is the seed's 4.2.6 without its arctan, so no quadrant is lost.
  const S bdx = p->dx - p->bx;
  const S bdy = p->dy - p->by;
  const S l_bd = sqrt(bdx * bdx + bdy * bdy);
  if (!(ValueOf(l_bd) > 1e-12 * (g.l2_m + g.l3_m))) return false;
  S cos_arg = (g.l2_m * g.l2_m + l_bd * l_bd - g.l3_m * g.l3_m) / (2.0 * g.l2_m * l_bd);
  if (!(std::abs(ValueOf(cos_arg)) <= 1.0 + kCosSlack)) return false;
  cos_arg = ClampValue(cos_arg, -1.0, 1.0);
  const S sin_arg = sqrt(1.0 - cos_arg * cos_arg);
  const S bux = bdx / l_bd;
  const S buy = bdy / l_bd;
  p->u2x = cos_arg * bux - sin_arg * buy;
  p->u2y = sin_arg * bux + cos_arg * buy;
  p->cx = p->bx + g.l2_m * p->u2x;  // eq. 4.2.7
  p->cy = p->by + g.l2_m * p->u2y;
  const S dcx = p->cx - p->dx;
  const S dcy = p->cy - p->dy;
  const S l_dc = sqrt(dcx * dcx + dcy * dcy);  // = l3 up to rounding
  if (!(ValueOf(l_dc) > 0.0)) return false;
  p->u3x = dcx / l_dc;
  p->u3y = dcy / l_dc;
  p->mcx = p->cx - 0.5 * g.l5_m;
  p->mcy = p->cy;
  p->leg_length = sqrt(p->mcx * p->mcx + p->mcy * p->mcy);  // eq. 4.2.8
  if (!(ValueOf(p->leg_length) > 1e-9 * (g.l1_m + g.l2_m))) return false;
  const S u0x = p->mcx / p->leg_length;
  const S u0y = p->mcy / p->leg_length;
  auto cross = [](const S& ax, const S& ay, const S& vx, const S& vy) { return ax * vy - ay * vx; };
  auto dot = [](const S& ax, const S& ay, const S& vx, const S& vy) { return ax * vx + ay * vy; };

  // Closed-form J (seed route 4.2.14-4.2.17 with l1 in the B velocity; docs/kinematics.md):
  //   dL0/dphi1 = l1 sin(phi0 - phi3) sin(phi1 - phi2) / sin(phi3 - phi2), and its siblings.
  p->knee_sin = cross(p->u2x, p->u2y, p->u3x, p->u3y);  // sin(phi3 - phi2)
  p->near_singular = ValueOf(p->knee_sin) < singular_sin_min;
  const S s = p->near_singular ? S(singular_sin_min) : p->knee_sin;  // std::max(knee_sin, s_min)
  const S a1 = g.l1_m * cross(p->u2x, p->u2y, p->u1x, p->u1y) / s;   // l1 sin(phi1 - phi2) / s
  const S a4 = g.l4_m * cross(p->u4x, p->u4y, p->u3x, p->u3y) / s;   // l4 sin(phi3 - phi4) / s
  p->j00 = a1 * cross(p->u3x, p->u3y, u0x, u0y);                     // sin(phi0 - phi3)
  p->j10 = a1 * dot(u0x, u0y, p->u3x, p->u3y) / p->leg_length;       // cos(phi0 - phi3)
  p->j01 = a4 * cross(p->u2x, p->u2y, u0x, u0y);                     // sin(phi0 - phi2)
  p->j11 = a4 * dot(u0x, u0y, p->u2x, p->u2y) / p->leg_length;       // cos(phi0 - phi2)
  return true;
}

/// The link angles of a pose [rad], each in (-pi, pi]: phi2 (BC), phi3 (DC), phi0 (virtual leg).
template <typename S>
void ForwardAngles(const Pose<S>& p, S* phi2, S* phi3, S* phi0) noexcept {
  *phi2 = Atan2(p.u2y, p.u2x);
  *phi3 = Atan2(p.u3y, p.u3x);
  *phi0 = Atan2(p.mcy, p.mcx);  // eq. 4.2.8 with atan2
}

/// Inverse kinematics of the virtual leg (L0 [m], phi0 [rad]) in the assembly mode: each side is
/// a two-link chain (A-B-C, E-D-C), law of cosines for the angle at the motor. Writes the joint
/// angles (not moved into any 2*pi window) and the target C; returns false when a chain cannot
/// reach C (|cos| beyond 1 + kCosSlack, or C on a motor axis). The caller must still check that
/// FK of the result reproduces C (the wheel below B->D: the FK branch).
template <typename S>
bool Inverse(const FiveBarGeometry& g, AssemblyMode mode, const S& leg_length, const S& phi0,
             S* phi1, S* phi4, S* cx, S* cy) noexcept {
  using std::cos;
  using std::sin;
  using std::sqrt;
  *cx = 0.5 * g.l5_m + leg_length * cos(phi0);
  *cy = leg_length * sin(phi0);
  const S ex = *cx - g.l5_m;
  const S ey = *cy - 0.0;
  const S r1 = sqrt(*cx * *cx + *cy * *cy);
  const S r4 = sqrt(ex * ex + ey * ey);
  if (!(ValueOf(r1) > 0.0) || !(ValueOf(r4) > 0.0)) return false;
  const S cos1 = (g.l1_m * g.l1_m + r1 * r1 - g.l2_m * g.l2_m) / (2.0 * g.l1_m * r1);
  const S cos4 = (g.l4_m * g.l4_m + r4 * r4 - g.l3_m * g.l3_m) / (2.0 * g.l4_m * r4);
  if (!(std::abs(ValueOf(cos1)) <= 1.0 + kCosSlack) ||
      !(std::abs(ValueOf(cos4)) <= 1.0 + kCosSlack)) {
    return false;
  }
  // Knees out: B behind the line A->C (phi1 above its direction), D in front of E->C.
  const double knee = mode == AssemblyMode::kKneesOut ? 1.0 : -1.0;
  *phi1 = Atan2(*cy, *cx) + knee * Acos(ClampValue(cos1, -1.0, 1.0));
  *phi4 = Atan2(*cy, *cx - g.l5_m) - knee * Acos(ClampValue(cos4, -1.0, 1.0));
  return true;
}

}  // namespace wheelleg::kinematics::generic
