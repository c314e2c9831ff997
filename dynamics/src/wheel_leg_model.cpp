#include "wheelleg/dynamics/wheel_leg_model.hpp"

#include <array>
#include <cmath>
#include <string>

#include "wheelleg/dynamics/jet2.hpp"

namespace wheelleg::dynamics {

using common::ConfigError;
using common::ConfigSection;
using common::FormatNumber;
using common::Range;

namespace {

// Sanity bounds: a desktop robot to a large RM robot, with margin. Values outside are typos.
constexpr double kMaxMassKg = 200.0;
constexpr double kMaxLengthM = 5.0;
constexpr double kMaxInertiaKgm2 = 100.0;

}  // namespace

WheelLegParams WheelLegParams::FromConfig(const ConfigSection& s) {
  WheelLegParams p;
  p.gravity_mps2 = s.Number("gravity_mps2", Range::Closed(9.7, 9.9));

  const ConfigSection wheel = s.Section("wheel");
  p.wheel_radius_m = wheel.Number("radius_m", Range::Positive(1.0));
  p.wheel_mass_kg = wheel.Number("mass_kg", Range::Positive(kMaxMassKg));
  const ConfigSection wi = wheel.Section("inertia");
  const std::string wmodel = wi.String("model", {"solid_disk", "given"});
  if (wi.Bad("model")) {
    wi.MarkAllRead();  // collecting mode: the keys a bad model selects are unknown
  } else if (wmodel == "solid_disk") {
    p.wheel_inertia_kgm2 = 0.5 * p.wheel_mass_kg * p.wheel_radius_m * p.wheel_radius_m;
  } else {
    p.wheel_inertia_kgm2 = wi.Number("kgm2", Range::Positive(kMaxInertiaKgm2));
  }
  wi.Finish();
  wheel.Finish();

  const ConfigSection leg = s.Section("leg");
  p.leg_mass_kg = leg.Number("mass_kg", Range::Positive(kMaxMassKg));
  p.leg_com_ratio = leg.Number("com_ratio", Range::Closed(0.0, 1.0));
  const ConfigSection li = leg.Section("inertia");
  const std::string lmodel = li.String("model", {"rod_with_width", "given"});
  if (li.Bad("model")) {
    li.MarkAllRead();
  } else if (lmodel == "rod_with_width") {
    p.leg_inertia_model = LegInertiaModel::kRodWithWidth;
    p.leg_inertia_width_m = li.Number("width_m", Range::NonNegative(kMaxLengthM));
  } else {
    p.leg_inertia_model = LegInertiaModel::kGiven;
    p.leg_inertia_kgm2 = li.Number("kgm2", Range::Positive(kMaxInertiaKgm2));
  }
  li.Finish();
  leg.Finish();

  const ConfigSection body = s.Section("body");
  p.body_mass_kg = body.Number("mass_kg", Range::Positive(kMaxMassKg));
  p.body_com_offset_m = body.Number("com_offset_m", Range::NonNegative(kMaxLengthM));
  const ConfigSection bi = body.Section("inertia");
  const std::string bmodel = bi.String("model", {"box", "given"});
  if (bi.Bad("model")) {
    bi.MarkAllRead();
  } else if (bmodel == "box") {
    const double a = bi.Number("length_m", Range::Positive(kMaxLengthM));
    const double b = bi.Number("height_m", Range::Positive(kMaxLengthM));
    p.body_inertia_kgm2 = p.body_mass_kg * (a * a + b * b) / 12.0;
  } else {
    p.body_inertia_kgm2 = bi.Number("kgm2", Range::Positive(kMaxInertiaKgm2));
  }
  bi.Finish();
  body.Finish();

  const std::vector<double> range =
      s.Numbers("leg_length_range_m", 2, Range::Positive(kMaxLengthM));
  if (!(range[0] < range[1])) {
    std::string text = "[";  // appended piecewise (GCC 12 -Wrestrict false positive on "[" + s)
    text += FormatNumber(range[0]);
    text += ", ";
    text += FormatNumber(range[1]);
    text += "]";
    s.Reject("leg_length_range_m", text, "the minimum must be below the maximum");
  }
  p.leg_length_min_m = range[0];
  p.leg_length_max_m = range[1];
  s.Finish();
  return p;
}

void WheelLegParams::Validate() const {
  auto check = [](const char* name, double v, const Range& r) {
    common::RequireInRange("parameters", name, v, r);
  };
  check("gravity_mps2", gravity_mps2, Range::Closed(9.7, 9.9));
  check("wheel_radius_m", wheel_radius_m, Range::Positive(1.0));
  check("wheel_mass_kg", wheel_mass_kg, Range::Positive(kMaxMassKg));
  check("wheel_inertia_kgm2", wheel_inertia_kgm2, Range::Positive(kMaxInertiaKgm2));
  check("leg_mass_kg", leg_mass_kg, Range::Positive(kMaxMassKg));
  check("leg_com_ratio", leg_com_ratio, Range::Closed(0.0, 1.0));
  if (leg_inertia_model == LegInertiaModel::kRodWithWidth) {
    check("leg_inertia_width_m", leg_inertia_width_m, Range::NonNegative(kMaxLengthM));
  } else {
    check("leg_inertia_kgm2", leg_inertia_kgm2, Range::Positive(kMaxInertiaKgm2));
  }
  check("body_mass_kg", body_mass_kg, Range::Positive(kMaxMassKg));
  check("body_com_offset_m", body_com_offset_m, Range::NonNegative(kMaxLengthM));
  check("body_inertia_kgm2", body_inertia_kgm2, Range::Positive(kMaxInertiaKgm2));
  check("leg_length_min_m", leg_length_min_m, Range::Positive(kMaxLengthM));
  check("leg_length_max_m", leg_length_max_m, Range{leg_length_min_m, kMaxLengthM, true, false});
}

WheelLegLimits WheelLegLimits::FromConfig(const ConfigSection& s) {
  WheelLegLimits l;
  l.wheel_torque_max_nm = s.Number("wheel_torque_max_nm", Range::Positive(500.0));
  l.hip_torque_max_nm = s.Number("hip_torque_max_nm", Range::Positive(500.0));
  l.theta_max_rad = s.Number("theta_max_rad", Range{0.0, 1.5, true, false});
  l.phi_max_rad = s.Number("phi_max_rad", Range{0.0, 1.5, true, false});
  s.Finish();
  return l;
}

WheelLegModel::WheelLegModel(const WheelLegParams& params) : params_(params) { params_.Validate(); }

WheelLegPhysical WheelLegModel::PhysicalAt(double leg_length_m) const {
  WheelLegPhysical p;
  p.R = params_.wheel_radius_m;
  p.L = params_.leg_com_ratio * leg_length_m;
  p.LM = leg_length_m - p.L;
  p.l = params_.body_com_offset_m;
  p.mw = params_.wheel_mass_kg;
  p.mp = params_.leg_mass_kg;
  p.M = params_.body_mass_kg;
  p.Iw = params_.wheel_inertia_kgm2;
  p.Ip = params_.leg_inertia_model == LegInertiaModel::kRodWithWidth
             ? p.mp *
                   (leg_length_m * leg_length_m +
                    params_.leg_inertia_width_m * params_.leg_inertia_width_m) /
                   12.0
             : params_.leg_inertia_kgm2;
  p.IM = params_.body_inertia_kgm2;
  p.g = params_.gravity_mps2;
  return p;
}

void WheelLegModel::Dynamics(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                             WheelLegState* xdot) const {
  Evaluate(PhysicalAt(leg_length_m), x.data(), u.data(), xdot->data());
}

void WheelLegModel::Jacobians(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                              WheelLegState* xdot, WheelLegStateMatrix* fx,
                              WheelLegInputMatrix* fu) const {
  const WheelLegPhysical p = PhysicalAt(leg_length_m);
  auto f = [&p](const auto* xs, const auto* us, auto* out) { Evaluate(p, xs, us, out); };
  EvalJacobian<6, 2>(f, x, u, xdot, fx, fu);
}

void WheelLegModel::Hessians(const WheelLegState& x, const WheelLegInput& u, double leg_length_m,
                             std::array<WheelLegZMatrix, 6>* hessians) const {
  const WheelLegPhysical p = PhysicalAt(leg_length_m);
  auto f = [&p](const auto* xs, const auto* us, auto* out) { Evaluate(p, xs, us, out); };
  EvalHessians<6, 2, 6>(f, x, u, kActive, hessians);
}

void WheelLegModel::WeightedHessian(const WheelLegState& x, const WheelLegInput& u,
                                    double leg_length_m, const WheelLegState& weights,
                                    WheelLegZMatrix* hessian) const {
  const WheelLegPhysical p = PhysicalAt(leg_length_m);
  // One evaluation in second-order jets over the 6 active entries of z (jet2.hpp; the nested
  // duals of Hessians() give the same derivatives at about 1.7x the cost), then the weighted sum.
  using J = Jet2<6>;
  std::array<J, 8> z;
  for (int i = 0; i < 6; ++i) z[i] = J(x[i]);
  for (int j = 0; j < 2; ++j) z[6 + j] = J(u[j]);
  for (int k = 0; k < 6; ++k) {
    const int i = kActive[k];
    z[i] = J(i < 6 ? x[i] : u[i - 6], k);
  }
  std::array<J, 6> out;
  Evaluate(p, z.data(), z.data() + 6, out.data());
  std::array<double, J::kHessianEntries> sum{};
  for (int r = 0; r < 6; ++r) {
    if (weights[r] == 0.0) continue;
    for (int e = 0; e < J::kHessianEntries; ++e) sum[e] += weights[r] * out[r].h[e];
  }
  hessian->setZero();
  for (int a = 0; a < 6; ++a) {
    for (int b = a; b < 6; ++b) {
      const double v = sum[J::Index(a, b)];
      (*hessian)(kActive[a], kActive[b]) = v;
      (*hessian)(kActive[b], kActive[a]) = v;
    }
  }
}

void WheelLegModel::Linearize(double leg_length_m, WheelLegStateMatrix* a,
                              WheelLegInputMatrix* b) const {
  Jacobians(WheelLegState::Zero(), WheelLegInput::Zero(), leg_length_m, nullptr, a, b);
}

}  // namespace wheelleg::dynamics
