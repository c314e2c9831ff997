#include "wheelleg/dynamics/cart_pole_model.hpp"

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/dynamics/differentiate.hpp"

namespace wheelleg::dynamics {

void CartPoleParams::Validate() const {
  const common::Range r = common::Range::Positive(1e4);
  auto check = [&](const char* name, double v) {
    common::RequireInRange("cart-pole parameters", name, v, r);
  };
  check("cart_mass_kg", cart_mass_kg);
  check("pole_mass_kg", pole_mass_kg);
  check("pole_half_length_m", pole_half_length_m);
  check("gravity_mps2", gravity_mps2);
}

CartPoleModel::CartPoleModel(const CartPoleParams& params) : params_(params) { params_.Validate(); }

void CartPoleModel::Dynamics(const CartPoleState& x, const CartPoleInput& u,
                             CartPoleState* xdot) const {
  Evaluate(params_, x.data(), u.data(), xdot->data());
}

void CartPoleModel::Jacobians(const CartPoleState& x, const CartPoleInput& u, CartPoleState* xdot,
                              Eigen::Matrix4d* fx, Eigen::Matrix<double, 4, 1>* fu) const {
  auto f = [this](const auto* xs, const auto* us, auto* out) { Evaluate(params_, xs, us, out); };
  EvalJacobian<4, 1>(f, x, u, xdot, fx, fu);
}

void CartPoleModel::Hessians(const CartPoleState& x, const CartPoleInput& u,
                             std::array<Eigen::Matrix<double, 5, 5>, 4>* hessians) const {
  auto f = [this](const auto* xs, const auto* us, auto* out) { Evaluate(params_, xs, us, out); };
  constexpr std::array<int, 3> kActive = {1, 3, 4};  // theta, dtheta, F
  EvalHessians<4, 1, 3>(f, x, u, kActive, hessians);
}

void CartPoleModel::Linearize(Eigen::Matrix4d* a, Eigen::Matrix<double, 4, 1>* b) const {
  Jacobians(CartPoleState::Zero(), CartPoleInput::Zero(), nullptr, a, b);
}

void CartPoleModel::SeedLinearization(Eigen::Matrix4d* a, Eigen::Matrix<double, 4, 1>* b) const {
  const double M = params_.cart_mass_kg, m = params_.pole_mass_kg;
  const double l = params_.pole_half_length_m, g = params_.gravity_mps2;
  *a << 0, 0, 1, 0,  //
      0, 0, 0, 1,    //
      0, -3 * m * g / (4 * M + m), 0, 0, 0, 3 * (M + m) * g / ((4 * M + m) * l), 0, 0;
  *b << 0, 0, 4 / (4 * M + m), -3 / ((4 * M + m) * l);
}

}  // namespace wheelleg::dynamics
