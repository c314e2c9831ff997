#pragma once
/// @file jet2.hpp
/// Second-order forward-mode numbers in K variables: value, gradient and the upper triangle of
/// the symmetric Hessian (K (K + 1) / 2 entries). The same exact derivatives as the nested duals
/// Dual<Dual<double, K>, K> of dual.hpp, which carry all K x K second derivatives (both halves of
/// the symmetric matrix, and the gradient twice): a product costs about 100 multiplications here
/// against about 170 there (K = 6). Used by WheelLegModel::WeightedHessian (the MPC's Hessian
/// callback); tests compare it with the nested duals. Fixed-size storage: no heap. Only the
/// operations the models need are defined.

#include <array>
#include <cmath>

namespace wheelleg::dynamics {

template <int K>
struct Jet2 {
  static constexpr int kHessianEntries = K * (K + 1) / 2;
  /// Index of the Hessian entry (a, b), a <= b, in h (rows of the upper triangle in turn).
  static constexpr int Index(int a, int b) { return a * K - a * (a - 1) / 2 + (b - a); }

  double v = 0.0;
  std::array<double, K> g{};
  std::array<double, kHessianEntries> h{};

  Jet2() = default;
  // Implicit from a constant (derivatives zero), so model code can mix doubles and jets.
  Jet2(double value) : v(value) {}  // NOLINT(google-explicit-constructor)
  /// Variable number `variable` with value `value` (gradient: the unit vector).
  Jet2(double value, int variable) : v(value) { g[variable] = 1.0; }

  Jet2& operator+=(const Jet2& o) {
    v += o.v;
    for (int i = 0; i < K; ++i) g[i] += o.g[i];
    for (int i = 0; i < kHessianEntries; ++i) h[i] += o.h[i];
    return *this;
  }
  Jet2& operator-=(const Jet2& o) {
    v -= o.v;
    for (int i = 0; i < K; ++i) g[i] -= o.g[i];
    for (int i = 0; i < kHessianEntries; ++i) h[i] -= o.h[i];
    return *this;
  }
  // (a b)'' = a'' b + a b'' + a' b'^T + b' a'^T.
  Jet2& operator*=(const Jet2& o) {
    int k = 0;
    for (int a = 0; a < K; ++a) {
      for (int b = a; b < K; ++b, ++k) {
        h[k] = h[k] * o.v + v * o.h[k] + g[a] * o.g[b] + g[b] * o.g[a];
      }
    }
    for (int i = 0; i < K; ++i) g[i] = g[i] * o.v + v * o.g[i];
    v *= o.v;
    return *this;
  }
  Jet2& operator*=(double s) {
    v *= s;
    for (int i = 0; i < K; ++i) g[i] *= s;
    for (int i = 0; i < kHessianEntries; ++i) h[i] *= s;
    return *this;
  }
  Jet2& operator/=(const Jet2& o);
};

/// phi(a) for a scalar function with value f0, first derivative f1 and second derivative f2 at
/// a.v: gradient f1 a', Hessian f1 a'' + f2 a' a'^T.
template <int K>
Jet2<K> Chain(const Jet2<K>& a, double f0, double f1, double f2) {
  Jet2<K> r;
  r.v = f0;
  int k = 0;
  for (int i = 0; i < K; ++i) {
    for (int j = i; j < K; ++j, ++k) r.h[k] = f1 * a.h[k] + f2 * a.g[i] * a.g[j];
  }
  for (int i = 0; i < K; ++i) r.g[i] = f1 * a.g[i];
  return r;
}

template <int K>
Jet2<K>& Jet2<K>::operator/=(const Jet2& o) {
  const double inv = 1.0 / o.v;
  *this *= Chain(o, inv, -inv * inv, 2.0 * inv * inv * inv);  // 1/x: -1/x^2, 2/x^3
  return *this;
}

template <int K>
Jet2<K> operator-(Jet2<K> a) {
  a *= -1.0;
  return a;
}
template <int K>
Jet2<K> operator+(Jet2<K> a, const Jet2<K>& b) {
  return a += b;
}
template <int K>
Jet2<K> operator-(Jet2<K> a, const Jet2<K>& b) {
  return a -= b;
}
template <int K>
Jet2<K> operator*(Jet2<K> a, const Jet2<K>& b) {
  return a *= b;
}
template <int K>
Jet2<K> operator/(Jet2<K> a, const Jet2<K>& b) {
  return a /= b;
}
template <int K>
Jet2<K> operator*(Jet2<K> a, double s) {
  return a *= s;
}
template <int K>
Jet2<K> operator*(double s, Jet2<K> a) {
  return a *= s;
}
template <int K>
Jet2<K> operator+(Jet2<K> a, double s) {
  a.v += s;
  return a;
}
template <int K>
Jet2<K> operator+(double s, Jet2<K> a) {
  a.v += s;
  return a;
}
template <int K>
Jet2<K> operator-(Jet2<K> a, double s) {
  a.v -= s;
  return a;
}
template <int K>
Jet2<K> operator-(double s, const Jet2<K>& a) {
  Jet2<K> r = -a;
  r.v += s;
  return r;
}
template <int K>
Jet2<K> operator/(Jet2<K> a, double s) {
  return a *= 1.0 / s;
}
template <int K>
Jet2<K> operator/(double s, const Jet2<K>& a) {
  const double inv = 1.0 / a.v;
  return Chain(a, s * inv, -s * inv * inv, 2.0 * s * inv * inv * inv);
}
template <int K>
Jet2<K> sin(const Jet2<K>& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return Chain(a, s, c, -s);
}
template <int K>
Jet2<K> cos(const Jet2<K>& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return Chain(a, c, -s, -c);
}

}  // namespace wheelleg::dynamics
