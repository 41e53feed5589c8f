// Deterministic elementary functions (DESIGN.md section 3, rule 4). glibc's sin/cos/atan2 may take
// different code paths on different CPUs; these use only + - * / and sqrt, so the same inputs give
// the same bits on every x86-64 and with every compiler that keeps -ffp-contract=off.
// Accuracy: within a few ulp of the exact value (tests/sim/detmath_test.cpp states the bounds).
#pragma once

namespace sim::det {

inline constexpr double kPi = 3.141592653589793238462643383279502884;

double sin(double x);
double cos(double x);
void sincos(double x, double* s, double* c);
// sin and cos of the fraction num/den of a full turn (2 pi num / den), reduced with integers to
// the first octant, so the symmetries of a sampled circle (j and den - j, quadrants) hold exactly.
void sincos_turn(long long num, long long den, double* s, double* c);
double atan(double x);
double atan2(double y, double x);
double acos(double x);  // x clamped to [-1, 1]
inline constexpr double deg2rad(double d) { return d * (kPi / 180.0); }
inline constexpr double rad2deg(double r) { return r * (180.0 / kPi); }

}  // namespace sim::det
