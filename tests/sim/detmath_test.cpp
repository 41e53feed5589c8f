// Deterministic elementary functions against libm (allowed here: tests are not the state path).
#include <gtest/gtest.h>

#include <cmath>

#include "sim/detmath.hpp"

namespace {
// Exact-ish reference in long double (64-bit mantissa) for angles that are fractions of a turn:
// double libm suffers from the rounding of 2 pi num / den itself.
long double turn_sin(long long num, long long den) { return sinl(2.0L * M_PIl * num / den); }
long double turn_cos(long long num, long long den) { return cosl(2.0L * M_PIl * num / den); }
constexpr double kUlp1 = 2.220446049250313e-16;  // ulp of 1.0
}  // namespace

TEST(DetMath, SinCosWithinTwoUlpOfLibm) {
  for (int k = -20000; k <= 20000; ++k) {
    const double x = k * 0.00157;  // about -31..31 rad
    double s, c;
    sim::det::sincos(x, &s, &c);
    EXPECT_NEAR(s, std::sin(x), 4e-16);
    EXPECT_NEAR(c, std::cos(x), 4e-16);
  }
  // Exact values where they exist.
  EXPECT_EQ(sim::det::sin(0.0), 0.0);
  EXPECT_EQ(sim::det::cos(0.0), 1.0);
  EXPECT_NEAR(sim::det::sin(sim::det::kPi / 6), 0.5, 1.2e-16);
  EXPECT_NEAR(sim::det::cos(sim::det::kPi / 3), 0.5, 1.2e-16);
  EXPECT_NEAR(sim::det::sin(sim::det::kPi / 2), 1.0, 1.2e-16);
}

TEST(DetMath, CircleSamplesMatchExactValues) {
  // The particle circle of C = 20: every angle 2 pi j / C, checked against high-precision libm and the
  // symmetry the grid relies on (j and C - j mirror).
  const int C = 20;
  for (int j = 0; j < C; ++j) {
    double s, c, s2, c2;
    sim::det::sincos_turn(j, C, &s, &c);
    sim::det::sincos_turn(C - j, C, &s2, &c2);
    EXPECT_NEAR(s, static_cast<double>(turn_sin(j, C)), kUlp1);
    EXPECT_NEAR(c, static_cast<double>(turn_cos(j, C)), kUlp1);
    EXPECT_EQ(s, -s2);  // exact mirror symmetry
    EXPECT_EQ(c, c2);
    EXPECT_NEAR(s * s + c * c, 1.0, 3e-16);
  }
}

TEST(DetMath, TurnFractionsHaveExactSymmetries) {
  for (int den : {3, 7, 12, 20, 35, 48}) {
    for (int num = 0; num < den; ++num) {
      double s, c, s2, c2;
      sim::det::sincos_turn(num, den, &s, &c);
      EXPECT_NEAR(s, static_cast<double>(turn_sin(num, den)), kUlp1);
      EXPECT_NEAR(c, static_cast<double>(turn_cos(num, den)), kUlp1);
      if (den % 4 == 0) {  // a quarter turn later: (s, c) -> (c, -s) exactly
        sim::det::sincos_turn(num + den / 4, den, &s2, &c2);
        EXPECT_EQ(s2, c);
        EXPECT_EQ(c2, -s);
      }
    }
  }
  double s, c;
  sim::det::sincos_turn(1, 4, &s, &c);
  EXPECT_EQ(s, 1.0);
  EXPECT_EQ(c, 0.0);
  sim::det::sincos_turn(1, 8, &s, &c);
  EXPECT_NEAR(s, c, 2.3e-16);  // the two kernels round differently by at most one ulp
}

TEST(DetMath, Atan2AndAcos) {
  for (int a = -50; a <= 50; ++a)
    for (int b = -50; b <= 50; ++b) {
      const double y = a * 0.37, x = b * 0.29;
      EXPECT_NEAR(sim::det::atan2(y, x), std::atan2(y, x), 1e-15) << y << " " << x;
    }
  for (int k = -100; k <= 100; ++k) EXPECT_NEAR(sim::det::acos(k / 100.0), std::acos(k / 100.0), 2e-15);
  EXPECT_NEAR(sim::det::acos(1.0), 0.0, 0.0);
  EXPECT_NEAR(sim::det::acos(-1.0), M_PI, 1e-15);
}
