#pragma once
/// @file dual.hpp
/// Forward-mode dual numbers with a fixed number of derivative directions, for the exact first
/// and (nested, Dual<Dual<double, N>, N>) second derivatives of the models. Fixed-size storage:
/// no heap, usable on the real-time path. Only the operations the models need are defined.

#include <array>
#include <cmath>

namespace wheelleg::dynamics {

/// a + sum_i d_i eps_i with eps_i eps_j = 0. T is double or another Dual (for second order).
template <typename T, int N>
struct Dual {
  T v{};
  std::array<T, N> d{};

  Dual() = default;
  // Implicit from a constant (derivatives zero), so model code can mix doubles and duals.
  Dual(double value) : v(value) {  // NOLINT(google-explicit-constructor)
    d.fill(T(0.0));
  }
  Dual(const T& value, int direction) : v(value) {
    d.fill(T(0.0));
    d[direction] = T(1.0);
  }

  Dual& operator+=(const Dual& o) {
    v += o.v;
    for (int i = 0; i < N; ++i) d[i] += o.d[i];
    return *this;
  }
  Dual& operator-=(const Dual& o) {
    v -= o.v;
    for (int i = 0; i < N; ++i) d[i] -= o.d[i];
    return *this;
  }
  Dual& operator*=(const Dual& o) {
    for (int i = 0; i < N; ++i) d[i] = d[i] * o.v + v * o.d[i];
    v *= o.v;
    return *this;
  }
  Dual& operator/=(const Dual& o) {
    const T inv = T(1.0) / o.v;
    v *= inv;
    for (int i = 0; i < N; ++i) d[i] = (d[i] - v * o.d[i]) * inv;
    return *this;
  }
};

template <typename T, int N>
Dual<T, N> operator-(const Dual<T, N>& a) {
  Dual<T, N> r;
  r.v = -a.v;
  for (int i = 0; i < N; ++i) r.d[i] = -a.d[i];
  return r;
}
template <typename T, int N>
Dual<T, N> operator+(Dual<T, N> a, const Dual<T, N>& b) {
  return a += b;
}
template <typename T, int N>
Dual<T, N> operator-(Dual<T, N> a, const Dual<T, N>& b) {
  return a -= b;
}
template <typename T, int N>
Dual<T, N> operator*(Dual<T, N> a, const Dual<T, N>& b) {
  return a *= b;
}
template <typename T, int N>
Dual<T, N> operator/(Dual<T, N> a, const Dual<T, N>& b) {
  return a /= b;
}
// Mixed with plain doubles (cheaper than promoting the constant).
template <typename T, int N>
Dual<T, N> operator*(Dual<T, N> a, double s) {
  a.v *= s;
  for (int i = 0; i < N; ++i) a.d[i] *= s;
  return a;
}
template <typename T, int N>
Dual<T, N> operator*(double s, Dual<T, N> a) {
  return a * s;
}
template <typename T, int N>
Dual<T, N> operator+(Dual<T, N> a, double s) {
  a.v += s;
  return a;
}
template <typename T, int N>
Dual<T, N> operator+(double s, Dual<T, N> a) {
  a.v += s;
  return a;
}
template <typename T, int N>
Dual<T, N> operator-(Dual<T, N> a, double s) {
  a.v -= s;
  return a;
}
template <typename T, int N>
Dual<T, N> operator-(double s, const Dual<T, N>& a) {
  Dual<T, N> r = -a;
  r.v += s;
  return r;
}
template <typename T, int N>
Dual<T, N> operator/(Dual<T, N> a, double s) {
  return a * (1.0 / s);
}
template <typename T, int N>
Dual<T, N> operator/(double s, const Dual<T, N>& a) {
  return Dual<T, N>(s) / a;
}

template <typename T, int N>
Dual<T, N> sin(const Dual<T, N>& a) {
  using std::cos;
  using std::sin;
  Dual<T, N> r;
  r.v = sin(a.v);
  const T c = cos(a.v);
  for (int i = 0; i < N; ++i) r.d[i] = c * a.d[i];
  return r;
}
template <typename T, int N>
Dual<T, N> cos(const Dual<T, N>& a) {
  using std::cos;
  using std::sin;
  Dual<T, N> r;
  r.v = cos(a.v);
  const T s = -sin(a.v);
  for (int i = 0; i < N; ++i) r.d[i] = s * a.d[i];
  return r;
}
template <typename T, int N>
Dual<T, N> sqrt(const Dual<T, N>& a) {
  using std::sqrt;
  Dual<T, N> r;
  r.v = sqrt(a.v);
  const T k = 0.5 / r.v;
  for (int i = 0; i < N; ++i) r.d[i] = k * a.d[i];
  return r;
}

/// Value part of a double or of a (nested) dual.
inline double ValueOf(double a) { return a; }
template <typename T, int N>
double ValueOf(const Dual<T, N>& a) {
  return ValueOf(a.v);
}

}  // namespace wheelleg::dynamics
