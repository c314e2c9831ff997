#pragma once
/// @file cart_pole_model.hpp
/// The cart-pole of seed 001 section 1 (eqs. 1.2.8, 1.2.11-1.2.12). Derivation and errata:
/// docs/models/cart_pole.md.
///
/// State X (seed order): 0 x [m] cart position, 1 theta [rad] pole angle from vertical,
/// 2 dx [m/s], 3 dtheta [rad/s]. Input u: 0 F [N] horizontal force on the cart.
/// Signs: x > 0 to the right; theta > 0 when the pole's top is to the right of the pivot
/// (pole CoM at x + l sin theta, l cos theta); F > 0 pushes the cart to the right.
/// Upright equilibrium: X = 0, u = 0.

#include <Eigen/Core>
#include <array>
#include <cmath>

namespace wheelleg::dynamics {

struct CartPoleParams {
  double cart_mass_kg = 2.0;        ///< M
  double pole_mass_kg = 0.1;        ///< m
  double pole_half_length_m = 0.5;  ///< l (pivot to pole CoM; I = m l^2 / 3)
  double gravity_mps2 = 9.81;       ///< g
  /// The numbers of the seed's section 1.3 MATLAB script.
  static CartPoleParams Seed001() { return {}; }
  /// Throws common::ConfigError on a non-positive or non-finite value.
  void Validate() const;
};

using CartPoleState = Eigen::Matrix<double, 4, 1>;
using CartPoleInput = Eigen::Matrix<double, 1, 1>;

class CartPoleModel {
 public:
  explicit CartPoleModel(const CartPoleParams& params);
  [[nodiscard]] const CartPoleParams& params() const { return params_; }

  void Dynamics(const CartPoleState& x, const CartPoleInput& u, CartPoleState* xdot) const;
  void Jacobians(const CartPoleState& x, const CartPoleInput& u, CartPoleState* xdot,
                 Eigen::Matrix4d* fx, Eigen::Matrix<double, 4, 1>* fu) const;
  void Hessians(const CartPoleState& x, const CartPoleInput& u,
                std::array<Eigen::Matrix<double, 5, 5>, 4>* hessians) const;
  /// A, B as derivatives of the nonlinear model at X = 0, u = 0.
  void Linearize(Eigen::Matrix4d* a, Eigen::Matrix<double, 4, 1>* b) const;
  /// A, B typed from the seed's closed forms (1.2.11), (1.2.12).
  void SeedLinearization(Eigen::Matrix4d* a, Eigen::Matrix<double, 4, 1>* b) const;

  /// Eq. (1.2.8) solved for the accelerations, generic in the scalar type.
  template <typename S>
  static void Evaluate(const CartPoleParams& p, const S* x, const S* u, S* xdot) {
    using std::cos;
    using std::sin;
    const S s = sin(x[1]), c = cos(x[1]);
    const double ml = p.pole_mass_kg * p.pole_half_length_m;
    // [M+m, ml c; ml c, 4/3 m l^2] [ddx; ddth] = [F + ml dth^2 s; m g l s]
    const double m11 = p.cart_mass_kg + p.pole_mass_kg;
    const S m12 = ml * c;
    const double m22 = 4.0 / 3.0 * ml * p.pole_half_length_m;
    const S b1 = u[0] + ml * x[3] * x[3] * s;
    const S b2 = (ml * p.gravity_mps2) * s;
    const S inv_det = 1.0 / (m11 * m22 - m12 * m12);
    xdot[0] = x[2];
    xdot[1] = x[3];
    xdot[2] = (m22 * b1 - m12 * b2) * inv_det;
    xdot[3] = (m11 * b2 - m12 * b1) * inv_det;
  }

 private:
  CartPoleParams params_;
};

}  // namespace wheelleg::dynamics
