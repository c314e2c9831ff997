#include "wheelleg/dynamics/two_wheel_model.hpp"

#include "wheelleg/common/config_section.hpp"
#include "wheelleg/dynamics/differentiate.hpp"

namespace wheelleg::dynamics {

TwoWheelParams TwoWheelParams::Seed001() {
  TwoWheelParams p;
  p.wheel_radius_m = 0.07625;
  p.track_width_m = 0.31;
  p.com_height_m = 0.05;
  p.wheel_mass_kg = 0.741 * 2;
  p.body_mass_kg = 4.886;
  p.wheel_inertia_kgm2 = 0.5 * p.wheel_mass_kg * p.wheel_radius_m * p.wheel_radius_m;
  p.pitch_inertia_kgm2 = p.body_mass_kg * p.com_height_m * p.com_height_m / 3.0;
  p.yaw_inertia_kgm2 = p.body_mass_kg * p.track_width_m * p.track_width_m / 12.0;
  p.gravity_mps2 = 9.8;
  return p;
}

void TwoWheelParams::Validate() const {
  const common::Range r = common::Range::Positive(1e4);
  auto check = [&](const char* name, double v) {
    common::RequireInRange("two-wheel parameters", name, v, r);
  };
  check("body_mass_kg", body_mass_kg);
  check("wheel_mass_kg", wheel_mass_kg);
  check("wheel_radius_m", wheel_radius_m);
  check("track_width_m", track_width_m);
  check("com_height_m", com_height_m);
  check("wheel_inertia_kgm2", wheel_inertia_kgm2);
  check("pitch_inertia_kgm2", pitch_inertia_kgm2);
  check("yaw_inertia_kgm2", yaw_inertia_kgm2);
  check("gravity_mps2", gravity_mps2);
}

TwoWheelModel::TwoWheelModel(const TwoWheelParams& params) : params_(params) { params_.Validate(); }

void TwoWheelModel::Dynamics(const TwoWheelState& x, const TwoWheelInput& u,
                             TwoWheelState* xdot) const {
  Evaluate(params_, x.data(), u.data(), xdot->data());
}

void TwoWheelModel::Jacobians(const TwoWheelState& x, const TwoWheelInput& u, TwoWheelState* xdot,
                              Eigen::Matrix<double, 6, 6>* fx,
                              Eigen::Matrix<double, 6, 2>* fu) const {
  auto f = [this](const auto* xs, const auto* us, auto* out) { Evaluate(params_, xs, us, out); };
  EvalJacobian<6, 2>(f, x, u, xdot, fx, fu);
}

void TwoWheelModel::Hessians(const TwoWheelState& x, const TwoWheelInput& u,
                             std::array<Eigen::Matrix<double, 8, 8>, 6>* hessians) const {
  auto f = [this](const auto* xs, const auto* us, auto* out) { Evaluate(params_, xs, us, out); };
  constexpr std::array<int, 4> kActive = {2, 3, 6, 7};  // psi, dpsi, T_L, T_R
  EvalHessians<6, 2, 4>(f, x, u, kActive, hessians);
}

void TwoWheelModel::Linearize(Eigen::Matrix<double, 6, 6>* a,
                              Eigen::Matrix<double, 6, 2>* b) const {
  Jacobians(TwoWheelState::Zero(), TwoWheelInput::Zero(), nullptr, a, b);
}

void TwoWheelModel::BalanceSubsystem(bool per_wheel_input, Eigen::Matrix4d* a,
                                     Eigen::Matrix<double, 4, 1>* b) const {
  Eigen::Matrix<double, 6, 6> a6;
  Eigen::Matrix<double, 6, 2> b6;
  Linearize(&a6, &b6);
  *a = a6.topLeftCorner<4, 4>();
  // T_L = T_R = T_bal / 2: column sum / 2; eq. (30) with T_L as input: the column sum.
  const Eigen::Matrix<double, 4, 1> sum = b6.topRows<4>().col(0) + b6.topRows<4>().col(1);
  *b = per_wheel_input ? sum : Eigen::Matrix<double, 4, 1>(0.5 * sum);
}

void TwoWheelModel::SteeringSubsystem(Eigen::Matrix2d* a, Eigen::Matrix<double, 2, 1>* b) const {
  Eigen::Matrix<double, 6, 6> a6;
  Eigen::Matrix<double, 6, 2> b6;
  Linearize(&a6, &b6);
  *a = a6.bottomRightCorner<2, 2>();
  // T_L = -T_yaw / 2, T_R = +T_yaw / 2.
  *b = 0.5 * (b6.bottomRows<2>().col(1) - b6.bottomRows<2>().col(0));
}

TwoWheelSeedEntries TwoWheelModel::SeedEntries() const {
  const auto& p = params_;
  const double Mp = p.body_mass_kg, Mr = p.wheel_mass_kg, R = p.wheel_radius_m;
  const double L = p.com_height_m, Jr = p.wheel_inertia_kgm2, Jpsi = p.pitch_inertia_kgm2;
  const double Jphi = p.yaw_inertia_kgm2, D = p.track_width_m, g = p.gravity_mps2;
  const double q_eq = Jpsi * Mp + (Jpsi + Mp * L * L) * (2 * Mr + 2 * Jr / (R * R));
  TwoWheelSeedEntries e;
  e.a23 = -(Mp * Mp * L * L * g) / q_eq;
  e.a43 = Mp * L * g * (Mp + 2 * Mr + 2 * Jr / (R * R)) / q_eq;
  e.b21 = (Jpsi + Mp * L * L + Mp * L * R) / (q_eq * R);
  e.b41 = -(Mp * L / R + Mp + 2 * Mr + 2 * Jr / (R * R)) / q_eq;
  e.b61 = -D / (D * D * (Mr * R + Jr / R) + 2 * Jphi * R);
  return e;
}

}  // namespace wheelleg::dynamics
