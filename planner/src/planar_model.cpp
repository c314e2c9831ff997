#include "wheelleg/planner/planar_model.hpp"

#include "wheelleg/dynamics/dual.hpp"

namespace wheelleg::planner {

namespace {
/// Entries of z = [s; u] the outputs depend on non-linearly (x, z, dx, dz enter linearly or not).
constexpr std::array<int, 9> kActive = {2, 3, 4, 7, 8, 9, 10, 11, 12};
}  // namespace

const char* ToString(Phase phase) { return phase == Phase::kStance ? "stance" : "flight"; }

PlanarModel::PlanarModel(const dynamics::WheelLegParams& params, double ground_z_m) {
  params.Validate();
  p_.g = params.gravity_mps2;
  p_.R = params.wheel_radius_m;
  p_.mw = params.wheel_mass_kg;
  p_.Iw = params.wheel_inertia_kgm2;
  p_.mp = params.leg_mass_kg;
  p_.ratio = params.leg_com_ratio;
  p_.M = params.body_mass_kg;
  p_.l = params.body_com_offset_m;
  p_.IM = params.body_inertia_kgm2;
  p_.rod_inertia = params.leg_inertia_model == dynamics::LegInertiaModel::kRodWithWidth;
  p_.w = params.leg_inertia_width_m;
  p_.ip_given = params.leg_inertia_kgm2;
  p_.ground_z_m = ground_z_m;
}

void PlanarModel::Dynamics(Phase phase, const PlanarState& s, const PlanarInput& u,
                           PlanarState* sdot) const {
  std::array<double, 12> out;
  Evaluate(p_, phase, s.data(), u.data(), out.data());
  for (int i = 0; i < kNs; ++i) (*sdot)(i) = out[i];
}

Eigen::Vector2d PlanarModel::ContactForces(Phase phase, const PlanarState& s,
                                           const PlanarInput& u) const {
  std::array<double, 12> out;
  Evaluate(p_, phase, s.data(), u.data(), out.data());
  return {out[10], out[11]};
}

double PlanarModel::FixedLengthLegForce(const PlanarState& s, double wheel_torque_nm,
                                        double hip_torque_nm) const {
  PlanarInput u(wheel_torque_nm, hip_torque_nm, 0.0);
  PlanarState d0, d1;
  Dynamics(Phase::kStance, s, u, &d0);
  u(2) = 1.0;
  Dynamics(Phase::kStance, s, u, &d1);
  const double slope = d1(PlanarIndex::kLegLengthDot) - d0(PlanarIndex::kLegLengthDot);
  return -d0(PlanarIndex::kLegLengthDot) / slope;
}

Eigen::Vector4d PlanarModel::CenterOfMass(const PlanarState& s) const {
  Eigen::Vector4d c;
  CenterOfMassOf(p_, s.data(), c.data());
  return c;
}

void PlanarModel::Derivatives(Phase phase, const double* z, double* out, double* jacobian) const {
  if (jacobian == nullptr) {
    Evaluate(p_, phase, z, z + kNs, out);
    return;
  }
  using D = dynamics::Dual<double, kNzp>;
  std::array<D, kNzp> zd;
  for (int i = 0; i < kNzp; ++i) zd[i] = D(z[i], i);
  std::array<D, 12> o;
  Evaluate(p_, phase, zd.data(), zd.data() + kNs, o.data());
  for (int r = 0; r < 12; ++r) {
    out[r] = o[r].v;
    for (int c = 0; c < kNzp; ++c) jacobian[r * kNzp + c] = o[r].d[c];
  }
}

void PlanarModel::WeightedHessian(Phase phase, const double* z, const double* weights,
                                  double* hessian) const {
  constexpr int K = static_cast<int>(kActive.size());
  using D1 = dynamics::Dual<double, K>;
  using D2 = dynamics::Dual<D1, K>;
  std::array<D2, kNzp> zd;
  for (int i = 0; i < kNzp; ++i) zd[i] = D2(z[i]);
  for (int k = 0; k < K; ++k) {
    D2 zi;
    zi.v = D1(z[kActive[k]], k);
    zi.d.fill(D1(0.0));
    zi.d[k] = D1(1.0);
    zd[kActive[k]] = zi;
  }
  std::array<D2, 12> o;
  Evaluate(p_, phase, zd.data(), zd.data() + kNs, o.data());
  for (int i = 0; i < kNzp * kNzp; ++i) hessian[i] = 0.0;
  for (int r = 0; r < 12; ++r) {
    if (weights[r] == 0.0) continue;
    for (int a = 0; a < K; ++a) {
      for (int b = 0; b < K; ++b) {
        hessian[kActive[a] * kNzp + kActive[b]] += weights[r] * o[r].d[a].d[b];
      }
    }
  }
}

namespace {
using D1 = dynamics::Dual<double, kNs>;
using D2 = dynamics::Dual<D1, kNs>;

/// The state s[0..kNs) as nested duals: value s, first and second derivative seeds per entry.
std::array<D2, kNs> SecondOrderSeed(const double* s) {
  std::array<D2, kNs> sd;
  for (int k = 0; k < kNs; ++k) {
    D2 si;
    si.v = D1(s[k], k);
    si.d.fill(D1(0.0));
    si.d[k] = D1(1.0);
    sd[k] = si;
  }
  return sd;
}

/// value, gradient and Hessian over s of a scalar function of the CoM [x, z, dx, dz].
template <typename Fn>
double ComFunction(const PlanarParams& p, const double* s, double* gradient, double* hessian,
                   const Fn& fn) {
  const std::array<D2, kNs> sd = SecondOrderSeed(s);
  std::array<D2, 4> c;
  PlanarModel::CenterOfMassOf(p, sd.data(), c.data());
  const D2 value = fn(c);
  for (int a = 0; a < kNs; ++a) {
    if (gradient) gradient[a] = value.d[a].v;
    if (hessian) {
      for (int b = 0; b < kNs; ++b) hessian[a * kNs + b] = value.d[a].d[b];
    }
  }
  return value.v.v;
}
}  // namespace

void PlanarModel::FlightInvariants(const double* s, double* value, double* jacobian) const {
  if (jacobian == nullptr) {
    FlightInvariantsOf(p_, s, value);
    return;
  }
  using D = dynamics::Dual<double, kNs>;
  std::array<D, kNs> sd;
  for (int i = 0; i < kNs; ++i) sd[i] = D(s[i], i);
  std::array<D, 5> o;
  FlightInvariantsOf(p_, sd.data(), o.data());
  for (int r = 0; r < 5; ++r) {
    value[r] = o[r].v;
    for (int c = 0; c < kNs; ++c) jacobian[r * kNs + c] = o[r].d[c];
  }
}

void PlanarModel::FlightInvariantsHessian(const double* s, const double* weights,
                                          double* hessian) const {
  const std::array<D2, kNs> sd = SecondOrderSeed(s);
  std::array<D2, 5> o;
  FlightInvariantsOf(p_, sd.data(), o.data());
  for (int i = 0; i < kNs * kNs; ++i) hessian[i] = 0.0;
  for (int r = 0; r < 5; ++r) {
    if (weights[r] == 0.0) continue;
    for (int a = 0; a < kNs; ++a) {
      for (int b = 0; b < kNs; ++b) hessian[a * kNs + b] += weights[r] * o[r].d[a].d[b];
    }
  }
}

double PlanarModel::ApexHeight(const double* s, double* gradient, double* hessian) const {
  const double g = p_.g;
  return ComFunction(p_, s, gradient, hessian,
                     [g](const auto& c) { return c[1] + c[3] * c[3] / (2.0 * g); });
}

double PlanarModel::ComVerticalSpeed(const double* s, double* gradient, double* hessian) const {
  return ComFunction(p_, s, gradient, hessian, [](const auto& c) { return c[3]; });
}

}  // namespace wheelleg::planner
