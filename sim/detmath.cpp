#include "sim/detmath.hpp"

#include <cmath>

namespace sim::det {
namespace {

// pi/2 split in three parts (Cody-Waite) so that k * kPio2_1 is exact for |k| < 2^20.
constexpr double kPio2_1 = 1.57079632673412561417e+00;   // first 33 bits of pi/2
constexpr double kPio2_2 = 6.07710050650619224932e-11;   // next 33 bits
constexpr double kPio2_3 = 2.02226624879595063154e-21;   // the rest
constexpr double kTwoOverPi = 6.36619772367581382433e-01;

// Taylor polynomials on |r| <= pi/4; truncation error below 1e-19 relative.
double sin_kernel(double r) {
  const double r2 = r * r;
  // 1/3!, 1/5!, ..., 1/17!
  double p = -1.0 / 355687428096000.0;              // -1/17!
  p = p * r2 + 1.0 / 1307674368000.0;                // 1/15!
  p = p * r2 - 1.0 / 6227020800.0;                   // 1/13!
  p = p * r2 + 1.0 / 39916800.0;                     // 1/11!
  p = p * r2 - 1.0 / 362880.0;                       // 1/9!
  p = p * r2 + 1.0 / 5040.0;                         // 1/7!
  p = p * r2 - 1.0 / 120.0;                          // 1/5!
  p = p * r2 + 1.0 / 6.0;                            // 1/3!
  return r - r * r2 * p;
}
double cos_kernel(double r) {
  const double r2 = r * r;
  double p = 1.0 / 6402373705728000.0;               // 1/18!
  p = p * r2 - 1.0 / 20922789888000.0;               // 1/16!
  p = p * r2 + 1.0 / 87178291200.0;                  // 1/14!
  p = p * r2 - 1.0 / 479001600.0;                    // 1/12!
  p = p * r2 + 1.0 / 3628800.0;                      // 1/10!
  p = p * r2 - 1.0 / 40320.0;                        // 1/8!
  p = p * r2 + 1.0 / 720.0;                          // 1/6!
  p = p * r2 - 1.0 / 24.0;                           // 1/4!
  const double hz = 0.5 * r2;
  const double w = 1.0 - hz;
  // 1 - r^2/2 + r^4 * q, with the rounding of 1 - hz compensated.
  return w + (((1.0 - w) - hz) - r2 * r2 * p);
}

// Reduces x to r in [-pi/4, pi/4] and the quadrant k mod 4. Valid for |x| < 2^20 * pi/2, far
// beyond any angle this program builds.
int reduce(double x, double* r) {
  const double kd = std::nearbyint(x * kTwoOverPi);
  const long long k = static_cast<long long>(kd);
  *r = ((x - kd * kPio2_1) - kd * kPio2_2) - kd * kPio2_3;
  return static_cast<int>(k & 3);
}

}  // namespace

void sincos(double x, double* s, double* c) {
  double r;
  const int q = reduce(x, &r);
  const double sr = sin_kernel(r), cr = cos_kernel(r);
  switch (q) {
    case 0: *s = sr; *c = cr; break;
    case 1: *s = cr; *c = -sr; break;
    case 2: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
  }
}
void sincos_turn(long long num, long long den, double* s, double* c) {
  if (den < 0) { den = -den; num = -num; }
  num %= den;
  if (num < 0) num += den;
  // 8 num = oct * den + rem: angle = (oct + rem / den) * pi / 4, rem in [0, den).
  const long long oct = (8 * num) / den, rem = (8 * num) % den;
  // Within an octant use the distance to the nearer octant edge that has a simple identity.
  double a, sa, ca;
  const bool odd = oct & 1;
  const long long r = odd ? den - rem : rem;  // odd octants: measure back from the next edge
  a = (kPi / 4) * static_cast<double>(r) / static_cast<double>(den);
  sa = sin_kernel(a);
  ca = cos_kernel(a);
  // Angle = q * pi/2 + t with t = a (even octant) or pi/2 - a (odd octant).
  double st = odd ? ca : sa, ct = odd ? sa : ca;
  switch ((oct / 2) & 3) {
    case 0: *s = st; *c = ct; break;
    case 1: *s = ct; *c = -st; break;
    case 2: *s = -st; *c = -ct; break;
    default: *s = -ct; *c = st; break;
  }
}

double sin(double x) { double s, c; sincos(x, &s, &c); return s; }
double cos(double x) { double s, c; sincos(x, &s, &c); return c; }

double atan(double x) {
  if (std::isnan(x)) return x;
  const bool neg = x < 0;
  double t = neg ? -x : x;
  double base = 0;
  if (t > 1.0) { t = 1.0 / t; base = kPi / 2; }           // atan x = pi/2 - atan(1/x)
  // Two half-angle reductions: atan t = 2 atan(t / (1 + sqrt(1 + t^2))), |t| <= tan(pi/16) ~ 0.199.
  t = t / (1.0 + std::sqrt(1.0 + t * t));
  t = t / (1.0 + std::sqrt(1.0 + t * t));
  const double t2 = t * t;
  double p = 0;
  for (int n = 14; n >= 1; --n) p = p * t2 + ((n & 1) ? -1.0 : 1.0) / (2.0 * n + 1.0);
  double a = 4.0 * (t + t * t2 * p);
  a = base > 0 ? base - a : a;
  return neg ? -a : a;
}

double atan2(double y, double x) {
  if (std::isnan(x) || std::isnan(y)) return x + y;
  if (x == 0 && y == 0) return std::signbit(x) ? (std::signbit(y) ? -kPi : kPi) : y;
  if (x == 0) return y > 0 ? kPi / 2 : -kPi / 2;
  const double a = atan(y / x);
  if (x > 0) return a;
  return y >= 0 ? a + kPi : a - kPi;
}

double acos(double x) {
  if (x > 1) x = 1;
  if (x < -1) x = -1;
  return atan2(std::sqrt((1.0 - x) * (1.0 + x)), x);
}

}  // namespace sim::det
