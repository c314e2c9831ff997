#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "alloc_counter.hpp"
#include "model_derivative_check.hpp"
#include "wheel_leg_test_params.hpp"
#include "wheelleg/dynamics/wheel_leg_model.hpp"

namespace wheelleg::dynamics {
namespace {

using testing::SampleGenerator;
using testing::SeedGetKLengthParams;

constexpr int kSamples = 200;

struct Sample {
  WheelLegState x;
  WheelLegInput u;
  double leg_length_m;
};

Sample Draw(SampleGenerator* g) {
  Sample s;
  s.x << g->Uniform(-1.0, 1.0), g->Uniform(-5, 5), g->Uniform(-2, 2), g->Uniform(-3, 3),
      g->Uniform(-0.8, 0.8), g->Uniform(-5, 5);
  s.u << g->Uniform(-3, 3), g->Uniform(-5, 5);
  s.leg_length_m = g->Uniform(0.065, 0.18);
  return s;
}

// Seed 001 eqs. (4.1.1)-(4.1.9) taken literally, as a linear system in the seven unknowns
// [ddtheta, ddx, ddphi, N, P, NM, PM] (independent of the product's eliminated closed form).
Eigen::Vector3d NewtonAccelerations(const WheelLegPhysical& p, const WheelLegState& x,
                                    const WheelLegInput& u) {
  const double th = x[0], dth = x[1], ph = x[4], dph = x[5], T = u[0], Tp = u[1];
  const double H = p.L + p.LM;
  Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
  enum { kTh, kX, kPh, kN, kP, kNM, kPM };
  // (4.1.7): NM = M d2/dt2 (x + H sin th - l sin ph)
  A(0, kNM) = 1;
  A(0, kX) = -p.M;
  A(0, kTh) = -p.M * H * std::cos(th);
  A(0, kPh) = p.M * p.l * std::cos(ph);
  b(0) = -p.M * H * std::sin(th) * dth * dth + p.M * p.l * std::sin(ph) * dph * dph;
  // (4.1.4): N - NM = mp d2/dt2 (x + L sin th)
  A(1, kN) = 1;
  A(1, kNM) = -1;
  A(1, kX) = -p.mp;
  A(1, kTh) = -p.mp * p.L * std::cos(th);
  b(1) = -p.mp * p.L * std::sin(th) * dth * dth;
  // (4.1.8): PM - M g = M d2/dt2 (H cos th + l cos ph)
  A(2, kPM) = 1;
  A(2, kTh) = p.M * H * std::sin(th);
  A(2, kPh) = p.M * p.l * std::sin(ph);
  b(2) = p.M * p.g - p.M * H * std::cos(th) * dth * dth - p.M * p.l * std::cos(ph) * dph * dph;
  // (4.1.5): P - PM - mp g = mp d2/dt2 (L cos th)
  A(3, kP) = 1;
  A(3, kPM) = -1;
  A(3, kTh) = p.mp * p.L * std::sin(th);
  b(3) = p.mp * p.g - p.mp * p.L * std::cos(th) * dth * dth;
  // (4.1.3): ddx (Iw/R + mw R) = T - N R
  A(4, kX) = p.Iw / p.R + p.mw * p.R;
  A(4, kN) = p.R;
  b(4) = T;
  // (4.1.6): Ip ddth = (P L + PM LM) sin th - (N L + NM LM) cos th - T + Tp
  A(5, kTh) = p.Ip;
  A(5, kP) = -p.L * std::sin(th);
  A(5, kPM) = -p.LM * std::sin(th);
  A(5, kN) = p.L * std::cos(th);
  A(5, kNM) = p.LM * std::cos(th);
  b(5) = Tp - T;
  // (4.1.9): IM ddph = Tp + NM l cos ph + PM l sin ph
  A(6, kPh) = p.IM;
  A(6, kNM) = -p.l * std::cos(ph);
  A(6, kPM) = -p.l * std::sin(ph);
  b(6) = Tp;
  const Eigen::Matrix<double, 7, 1> sol = A.fullPivLu().solve(b);
  return {sol[kTh], sol[kX], sol[kPh]};
}

// An independent Lagrangian of the same three bodies, evaluated numerically: the kinetic energy
// is built from the centre-of-mass velocities (wheel, leg, body) and the accelerations come from
// d/dt dKE/dqdot - dKE/dq + dV/dq = Q with the derivatives by finite differences.
struct Lagrangian {
  WheelLegPhysical p;
  // Generalized coordinates q = (theta, x, phi).
  double Kinetic(const Eigen::Vector3d& q, const Eigen::Vector3d& v) const {
    const double H = p.L + p.LM;
    const double vlx = v[1] + p.L * std::cos(q[0]) * v[0];
    const double vlz = -p.L * std::sin(q[0]) * v[0];
    const double vbx = v[1] + H * std::cos(q[0]) * v[0] - p.l * std::cos(q[2]) * v[2];
    const double vbz = -H * std::sin(q[0]) * v[0] - p.l * std::sin(q[2]) * v[2];
    return 0.5 * p.mw * v[1] * v[1] + 0.5 * p.Iw * (v[1] / p.R) * (v[1] / p.R) +
           0.5 * p.mp * (vlx * vlx + vlz * vlz) + 0.5 * p.Ip * v[0] * v[0] +
           0.5 * p.M * (vbx * vbx + vbz * vbz) + 0.5 * p.IM * v[2] * v[2];
  }
  double Potential(const Eigen::Vector3d& q) const {
    const double H = p.L + p.LM;
    return p.mp * p.g * p.L * std::cos(q[0]) +
           p.M * p.g * (H * std::cos(q[0]) + p.l * std::cos(q[2]));
  }
  // Mass matrix by polarization of the kinetic energy (exact: KE is quadratic in v).
  Eigen::Matrix3d MassMatrix(const Eigen::Vector3d& q) const {
    Eigen::Matrix3d m;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d ei = Eigen::Vector3d::Unit(i), ej = Eigen::Vector3d::Unit(j);
        m(i, j) = (Kinetic(q, ei + ej) - Kinetic(q, ei - ej)) / 2.0;
      }
    }
    return m;
  }
  Eigen::Vector3d Accelerations(const Eigen::Vector3d& q, const Eigen::Vector3d& v,
                                const WheelLegInput& u) const {
    const double h = 1e-5;
    const Eigen::Matrix3d m = MassMatrix(q);
    // dKE/dv = M(q) v, so d/dt dKE/dv = M a + sum_k dM/dq_k v_k v and dKE/dq_k = v' dM/dq_k v / 2.
    Eigen::Vector3d bias = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d qp = q, qm = q;
      qp[k] += h;
      qm[k] -= h;
      const Eigen::Matrix3d dm = (MassMatrix(qp) - MassMatrix(qm)) / (2 * h);
      bias += dm * v * v[k];
      bias[k] -= 0.5 * v.dot(dm * v);
      bias[k] += (Potential(qp) - Potential(qm)) / (2 * h);
    }
    // Generalized forces from the virtual work of the two motors: the wheel motor turns the
    // wheel (angle x/R, clockwise) against the leg (angle theta, clockwise); the hip motor turns
    // the leg (theta) against the body (phi counter-clockwise, so the relative angle is theta+phi).
    const Eigen::Vector3d gen(u[1] - u[0], u[0] / p.R, u[1]);
    return m.lu().solve(gen - bias);
  }
};

TEST(WheelLegModel, EquilibriumIsUpright) {
  const WheelLegModel model(SeedGetKLengthParams());
  for (double L0 : {0.065, 0.1, 0.14, 0.18}) {
    WheelLegState xdot;
    model.Dynamics(WheelLegState::Zero(), WheelLegInput::Zero(), L0, &xdot);
    EXPECT_EQ(xdot.norm(), 0.0) << "L0 = " << L0;
  }
}

TEST(WheelLegModel, MirrorSymmetry) {
  const WheelLegModel model(SeedGetKLengthParams());
  SampleGenerator gen(7);
  for (int i = 0; i < kSamples; ++i) {
    const Sample s = Draw(&gen);
    WheelLegState f1, f2;
    model.Dynamics(s.x, s.u, s.leg_length_m, &f1);
    model.Dynamics(-s.x, -s.u, s.leg_length_m, &f2);
    EXPECT_LE((f1 + f2).norm(), 1e-12 * (1 + f1.norm())) << "sample " << i;
  }
}

TEST(WheelLegModel, ClosedFormMatchesSeedNewtonEquationsSolvedAsLinearSystem) {
  const WheelLegModel model(SeedGetKLengthParams());
  SampleGenerator gen(11);
  double worst = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const Sample s = Draw(&gen);
    WheelLegState f;
    model.Dynamics(s.x, s.u, s.leg_length_m, &f);
    const Eigen::Vector3d newton = NewtonAccelerations(model.PhysicalAt(s.leg_length_m), s.x, s.u);
    const Eigen::Vector3d mine(f[1], f[3], f[5]);
    worst = std::max(worst, (mine - newton).cwiseAbs().maxCoeff() / std::max(1.0, newton.norm()));
    EXPECT_EQ(f[0], s.x[1]);
    EXPECT_EQ(f[2], s.x[3]);
    EXPECT_EQ(f[4], s.x[5]);
  }
  EXPECT_LE(worst, 1e-10);
}

TEST(WheelLegModel, ClosedFormMatchesIndependentLagrangian) {
  const WheelLegModel model(SeedGetKLengthParams());
  SampleGenerator gen(13);
  for (int i = 0; i < kSamples; ++i) {
    const Sample s = Draw(&gen);
    WheelLegState f;
    model.Dynamics(s.x, s.u, s.leg_length_m, &f);
    const Lagrangian lag{model.PhysicalAt(s.leg_length_m)};
    const Eigen::Vector3d a =
        lag.Accelerations({s.x[0], s.x[2], s.x[4]}, {s.x[1], s.x[3], s.x[5]}, s.u);
    const Eigen::Vector3d mine(f[1], f[3], f[5]);
    // Finite differences of the energy: agreement to ~1e-6 relative.
    EXPECT_LE((mine - a).norm(), 1e-6 * std::max(1.0, a.norm())) << "sample " << i;
  }
}

TEST(WheelLegModel, JacobiansAndHessiansMatchCentralDifferences) {
  const WheelLegModel model(SeedGetKLengthParams());
  SampleGenerator gen(17);
  // Each sample has its own leg length, so each one is checked on its own.
  double worst_j = 0.0, worst_h = 0.0, worst_sym = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const Sample s = Draw(&gen);
    Eigen::VectorXd z(8);
    z << s.x, s.u;
    const double l0 = s.leg_length_m;
    const auto e = testing::CheckModelDerivatives<6>(
        [&](const Eigen::VectorXd& zz) {
          WheelLegState out;
          model.Dynamics(zz.head<6>(), zz.tail<2>(), l0, &out);
          return Eigen::VectorXd(out);
        },
        [&](const Eigen::VectorXd& zz) {
          WheelLegStateMatrix fx;
          WheelLegInputMatrix fu;
          model.Jacobians(zz.head<6>(), zz.tail<2>(), l0, nullptr, &fx, &fu);
          Eigen::MatrixXd j(6, 8);
          j << fx, fu;
          return j;
        },
        [&](const Eigen::VectorXd& zz) {
          std::array<WheelLegZMatrix, 6> h;
          model.Hessians(zz.head<6>(), zz.tail<2>(), l0, &h);
          return h;
        },
        {z});
    worst_j = std::max(worst_j, e.jacobian);
    worst_h = std::max(worst_h, e.hessian);
    worst_sym = std::max(worst_sym, e.asymmetry);
  }
  EXPECT_LE(worst_j, 1e-7);
  EXPECT_LE(worst_h, 1e-6);
  EXPECT_LE(worst_sym, 1e-12);
}

TEST(WheelLegModel, WeightedHessianIsTheWeightedSum) {
  const WheelLegModel model(SeedGetKLengthParams());
  SampleGenerator gen(23);
  for (int i = 0; i < 50; ++i) {
    const Sample s = Draw(&gen);
    std::array<WheelLegZMatrix, 6> hess;
    model.Hessians(s.x, s.u, s.leg_length_m, &hess);
    WheelLegState w;
    for (int r = 0; r < 6; ++r) w[r] = gen.Uniform(-2, 2);
    WheelLegZMatrix sum = WheelLegZMatrix::Zero(), got;
    for (int r = 0; r < 6; ++r) sum += w[r] * hess[r];
    model.WeightedHessian(s.x, s.u, s.leg_length_m, w, &got);
    EXPECT_LE((sum - got).norm(), 1e-12 * (1 + sum.norm()));
  }
}

TEST(WheelLegModel, LinearizationIsJacobianAtEquilibriumAndMatchesLagrangian) {
  const WheelLegModel model(SeedGetKLengthParams());
  for (int i = 0; i <= 23; ++i) {  // L0 = 0.065, 0.070, ..., 0.18 m
    const double L0 = 0.065 + 0.005 * i;
    WheelLegStateMatrix a, fx;
    WheelLegInputMatrix b, fu;
    model.Linearize(L0, &a, &b);
    model.Jacobians(WheelLegState::Zero(), WheelLegInput::Zero(), L0, nullptr, &fx, &fu);
    EXPECT_EQ((a - fx).norm(), 0.0);
    EXPECT_EQ((b - fu).norm(), 0.0);
    WheelLegStateMatrix a_lag;
    WheelLegInputMatrix b_lag;
    testing::LagrangianLinearization(model.PhysicalAt(L0), &a_lag, &b_lag);
    EXPECT_LE(testing::MaxScaledError(a, a_lag), 1e-10) << "L0 = " << L0;
    EXPECT_LE(testing::MaxScaledError(b, b_lag), 1e-10) << "L0 = " << L0;
  }
}

TEST(WheelLegModel, EvaluationAllocatesNothing) {
  const WheelLegModel model(SeedGetKLengthParams());
  WheelLegState x = WheelLegState::Constant(0.1), f, w = WheelLegState::Ones();
  WheelLegInput u = WheelLegInput::Constant(0.2);
  WheelLegStateMatrix fx;
  WheelLegInputMatrix fu;
  WheelLegZMatrix h;
  std::array<WheelLegZMatrix, 6> hs;
  testing::AllocationScope scope;
  model.Dynamics(x, u, 0.12, &f);
  model.Jacobians(x, u, 0.12, &f, &fx, &fu);
  model.Hessians(x, u, 0.12, &hs);
  model.WeightedHessian(x, u, 0.12, w, &h);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace wheelleg::dynamics
