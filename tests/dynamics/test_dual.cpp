#include <gtest/gtest.h>

#include "wheelleg/dynamics/dual.hpp"
#include "wheelleg/dynamics/jet2.hpp"

namespace wheelleg::dynamics {
namespace {

TEST(Dual, ProductQuotientAndTrigonometryByHand) {
  // f(a, b) = sin(a) * b / (1 + a^2) at a = 0.5, b = 2.
  // df/da = b [cos a (1 + a^2) - 2 a sin a] / (1 + a^2)^2 = 2 [0.877583*1.25 - 0.479426] / 1.5625
  //       = 0.790401..., df/db = sin a / (1 + a^2) = 0.383540...
  using D = Dual<double, 2>;
  const D a(0.5, 0), b(2.0, 1);
  const D f = sin(a) * b / (1.0 + a * a);
  EXPECT_NEAR(f.v, 2 * std::sin(0.5) / 1.25, 1e-15);
  EXPECT_NEAR(f.d[0], 2 * (std::cos(0.5) * 1.25 - 1.0 * std::sin(0.5)) / 1.5625, 1e-14);
  EXPECT_NEAR(f.d[1], std::sin(0.5) / 1.25, 1e-15);
}

TEST(Jet2, SecondDerivativesByHand) {
  // f(a, b) = a^2 b / (1 + b) + cos(a) b - 3 at a = 0.7, b = 2 (hand calculation):
  //   f_a  = 2 a b / (1 + b) - sin(a) b,          f_b  = a^2 / (1 + b)^2 + cos(a),
  //   f_aa = 2 b / (1 + b) - cos(a) b,            f_ab = 2 a / (1 + b)^2 - sin(a),
  //   f_bb = -2 a^2 / (1 + b)^3.
  using J = Jet2<2>;
  const double av = 0.7, bv = 2.0;
  const J a(av, 0), b(bv, 1);
  const J f = a * a * b / (1.0 + b) + cos(a) * b - 3.0;
  EXPECT_NEAR(f.v, av * av * bv / 3.0 + std::cos(av) * bv - 3.0, 1e-15);
  EXPECT_NEAR(f.g[0], 2 * av * bv / 3.0 - std::sin(av) * bv, 1e-15);
  EXPECT_NEAR(f.g[1], av * av / 9.0 + std::cos(av), 1e-15);
  EXPECT_NEAR(f.h[J::Index(0, 0)], 2 * bv / 3.0 - std::cos(av) * bv, 1e-15);
  EXPECT_NEAR(f.h[J::Index(0, 1)], 2 * av / 9.0 - std::sin(av), 1e-15);
  EXPECT_NEAR(f.h[J::Index(1, 1)], -2 * av * av / 27.0, 1e-15);
  // 1 / (a b) - sin(b) / 2: (1/x)'' = 2 / x^3 through the chain rule; f_ab = 1 / (a^2 b^2).
  const J g = 1.0 / (a * b) - sin(b) / 2.0;
  EXPECT_NEAR(g.h[J::Index(0, 1)], 1.0 / (av * av * bv * bv), 1e-14);
  EXPECT_NEAR(g.h[J::Index(1, 1)], 2.0 / (av * bv * bv * bv) + std::sin(bv) / 2.0, 1e-14);
  EXPECT_NEAR(g.h[J::Index(0, 0)], 2.0 / (av * av * av * bv), 1e-14);
}

TEST(Dual, NestedGivesSecondDerivative) {
  // g(a) = cos(a)^2: g'' = -2 cos(2a); at a = 0.3: -2 cos(0.6) = -1.650671...
  using D1 = Dual<double, 1>;
  using D2 = Dual<D1, 1>;
  D2 a;
  a.v = D1(0.3, 0);
  a.d[0] = D1(1.0);
  const D2 g = cos(a) * cos(a);
  EXPECT_NEAR(g.d[0].d[0], -2 * std::cos(0.6), 1e-14);
  EXPECT_NEAR(g.d[0].v, -std::sin(0.6), 1e-14);
  const D2 r = sqrt(a);
  EXPECT_NEAR(r.d[0].d[0], -0.25 * std::pow(0.3, -1.5), 1e-12);
}

}  // namespace
}  // namespace wheelleg::dynamics
