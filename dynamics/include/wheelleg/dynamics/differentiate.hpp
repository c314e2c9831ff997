#pragma once
/// @file differentiate.hpp
/// Exact first and second derivatives of a model xdot = f(x, u) written once as a template on
/// its scalar type. `f` is any callable `f(const S* x, const S* u, S* xdot)` that is generic in S
/// (a C++20 generic lambda is the usual form). The derivatives come from forward-mode dual
/// numbers (dual.hpp), so they are exact to rounding: no finite differences. All storage is
/// fixed-size; nothing allocates.
///
/// The decision vector is z = [x; u] (size NX + NU). Second derivatives are computed only over
/// the `active` entries of z (the ones f depends on non-linearly or at all); the others get zero
/// rows/columns. The caller asserts by its choice of `active` that f does not depend on the rest;
/// tests check this against finite differences.

#include <Eigen/Core>
#include <array>

#include "wheelleg/dynamics/dual.hpp"

namespace wheelleg::dynamics {

template <int NX, int NU>
struct ModelDerivatives {
  static constexpr int kNz = NX + NU;
  using StateVector = Eigen::Matrix<double, NX, 1>;
  using InputVector = Eigen::Matrix<double, NU, 1>;
  using StateMatrix = Eigen::Matrix<double, NX, NX>;
  using InputMatrix = Eigen::Matrix<double, NX, NU>;
  using ZMatrix = Eigen::Matrix<double, kNz, kNz>;
};

/// xdot = f(x, u) in double.
template <int NX, int NU, typename F>
void EvalValue(const F& f, const Eigen::Matrix<double, NX, 1>& x,
               const Eigen::Matrix<double, NU, 1>& u, Eigen::Matrix<double, NX, 1>* xdot) {
  f(x.data(), u.data(), xdot->data());
}

/// xdot, df/dx (NX x NX) and df/du (NX x NU).
template <int NX, int NU, typename F>
void EvalJacobian(const F& f, const Eigen::Matrix<double, NX, 1>& x,
                  const Eigen::Matrix<double, NU, 1>& u, Eigen::Matrix<double, NX, 1>* xdot,
                  Eigen::Matrix<double, NX, NX>* fx, Eigen::Matrix<double, NX, NU>* fu) {
  constexpr int kNz = NX + NU;
  using D = Dual<double, kNz>;
  std::array<D, NX> xd;
  std::array<D, NU> ud;
  std::array<D, NX> out;
  for (int i = 0; i < NX; ++i) xd[i] = D(x[i], i);
  for (int j = 0; j < NU; ++j) ud[j] = D(u[j], NX + j);
  f(xd.data(), ud.data(), out.data());
  for (int r = 0; r < NX; ++r) {
    if (xdot) (*xdot)[r] = out[r].v;
    for (int c = 0; c < NX; ++c) (*fx)(r, c) = out[r].d[c];
    for (int c = 0; c < NU; ++c) (*fu)(r, c) = out[r].d[NX + c];
  }
}

/// Second derivatives d2 f_r / dz2 for every output r, over the `active` entries of z.
/// `hessians[r]` is (NX+NU) x (NX+NU), symmetric; inactive rows/columns are zero.
template <int NX, int NU, int K, typename F>
void EvalHessians(const F& f, const Eigen::Matrix<double, NX, 1>& x,
                  const Eigen::Matrix<double, NU, 1>& u, const std::array<int, K>& active,
                  std::array<Eigen::Matrix<double, NX + NU, NX + NU>, NX>* hessians) {
  constexpr int kNz = NX + NU;
  using D1 = Dual<double, K>;
  using D2 = Dual<D1, K>;
  std::array<D2, kNz> z;
  for (int i = 0; i < NX; ++i) z[i] = D2(x[i]);
  for (int j = 0; j < NU; ++j) z[NX + j] = D2(u[j]);
  for (int k = 0; k < K; ++k) {
    const int i = active[k];
    const double value = i < NX ? x[i] : u[i - NX];
    D2 zi;
    zi.v = D1(value, k);  // inner direction k
    zi.d.fill(D1(0.0));
    zi.d[k] = D1(1.0);  // outer direction k
    z[i] = zi;
  }
  std::array<D2, NX> out;
  f(z.data(), z.data() + NX, out.data());
  for (int r = 0; r < NX; ++r) {
    auto& h = (*hessians)[r];
    h.setZero();
    for (int a = 0; a < K; ++a) {
      for (int b = 0; b < K; ++b) h(active[a], active[b]) = out[r].d[a].d[b];
    }
  }
}

/// sum_r weights[r] * d2 f_r / dz2 (the model's part of a Lagrangian Hessian).
template <int NX, int NU, int K, typename F>
void EvalWeightedHessian(const F& f, const Eigen::Matrix<double, NX, 1>& x,
                         const Eigen::Matrix<double, NU, 1>& u, const std::array<int, K>& active,
                         const Eigen::Matrix<double, NX, 1>& weights,
                         Eigen::Matrix<double, NX + NU, NX + NU>* hessian) {
  std::array<Eigen::Matrix<double, NX + NU, NX + NU>, NX> all;
  EvalHessians<NX, NU, K>(f, x, u, active, &all);
  hessian->setZero();
  for (int r = 0; r < NX; ++r) {
    if (weights[r] != 0.0) *hessian += weights[r] * all[r];
  }
}

}  // namespace wheelleg::dynamics
