// sim::simd::F2: two doubles processed lane by lane (like Box2D's b2FloatW), the one SIMD
// abstraction of the integrators. On x86-64 (SSE2 is its baseline) it is one __m128d register; with
// STAPLESIM_SCALAR, or without SSE2, it is a pair of doubles. Every operation is an IEEE add,
// subtract, multiply, divide, square root or sign flip applied to each lane separately, the same in
// both builds, so both give the same bits (tests/sim/implicit_scalar_test.cpp,
// xpbd_scalar_test.cpp); nothing here fuses or reorders (no FMA: -ffp-contract=off, DESIGN.md §3).
#pragma once
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
#include <emmintrin.h>
#define STAPLESIM_F2_SSE2 1
#else
#include <cmath>
#endif

namespace sim::simd {

// The two builds live in different inline namespaces, so a test that compiles an integrator a second
// time with STAPLESIM_SCALAR links both without mixing their (inline) functions.
#if defined(STAPLESIM_F2_SSE2)
inline namespace sse2 {

struct F2 {
  __m128d v;
};
inline F2 load(const double* p) { return {_mm_loadu_pd(p)}; }            // (p[0], p[1])
inline F2 load_aligned(const double* p) { return {_mm_load_pd(p)}; }     // p 16-byte aligned
inline F2 gather(const double* p0, const double* p1) { return {_mm_loadh_pd(_mm_load_sd(p0), p1)}; }
inline void store(double* p, F2 a) { _mm_storeu_pd(p, a.v); }
inline void store_aligned(double* p, F2 a) { _mm_store_pd(p, a.v); }
inline void scatter(double* p0, double* p1, F2 a) {
  _mm_storel_pd(p0, a.v);
  _mm_storeh_pd(p1, a.v);
}
inline F2 splat(double x) { return {_mm_set1_pd(x)}; }
inline F2 make(double lo, double hi) { return {_mm_set_pd(hi, lo)}; }
inline F2 zero() { return {_mm_setzero_pd()}; }
inline double lo(F2 a) { return _mm_cvtsd_f64(a.v); }
inline double hi(F2 a) { return _mm_cvtsd_f64(_mm_unpackhi_pd(a.v, a.v)); }
inline F2 dup_lo(F2 a) { return {_mm_unpacklo_pd(a.v, a.v)}; }  // (lo, lo)
inline F2 dup_hi(F2 a) { return {_mm_unpackhi_pd(a.v, a.v)}; }  // (hi, hi)
inline F2 operator+(F2 a, F2 b) { return {_mm_add_pd(a.v, b.v)}; }
inline F2 operator-(F2 a, F2 b) { return {_mm_sub_pd(a.v, b.v)}; }
inline F2 operator*(F2 a, F2 b) { return {_mm_mul_pd(a.v, b.v)}; }
inline F2 operator/(F2 a, F2 b) { return {_mm_div_pd(a.v, b.v)}; }
inline F2 operator-(F2 a) { return {_mm_xor_pd(a.v, _mm_set1_pd(-0.0))}; }  // sign flip, as unary -
inline F2 sqrt(F2 a) { return {_mm_sqrt_pd(a.v)}; }
inline F2 add_lo(F2 a, double x) { return {_mm_add_sd(a.v, _mm_set_sd(x))}; }  // (lo + x, hi)
inline bool both_positive(F2 a) { return _mm_movemask_pd(_mm_cmpgt_pd(a.v, _mm_setzero_pd())) == 3; }
// Bit 0: lo(a) > lo(b), bit 1: hi(a) > hi(b) (false with a NaN, as the scalar comparison).
inline int greater_mask(F2 a, F2 b) { return _mm_movemask_pd(_mm_cmpgt_pd(a.v, b.v)); }

}  // namespace sse2
#else
inline namespace scalar {

struct F2 {
  double l, h;
};
inline F2 load(const double* p) { return {p[0], p[1]}; }
inline F2 load_aligned(const double* p) { return {p[0], p[1]}; }
inline F2 gather(const double* p0, const double* p1) { return {*p0, *p1}; }
inline void store(double* p, F2 a) {
  p[0] = a.l;
  p[1] = a.h;
}
inline void store_aligned(double* p, F2 a) { store(p, a); }
inline void scatter(double* p0, double* p1, F2 a) {
  *p0 = a.l;
  *p1 = a.h;
}
inline F2 splat(double x) { return {x, x}; }
inline F2 make(double lo, double hi) { return {lo, hi}; }
inline F2 zero() { return {0.0, 0.0}; }
inline double lo(F2 a) { return a.l; }
inline double hi(F2 a) { return a.h; }
inline F2 dup_lo(F2 a) { return {a.l, a.l}; }
inline F2 dup_hi(F2 a) { return {a.h, a.h}; }
inline F2 operator+(F2 a, F2 b) { return {a.l + b.l, a.h + b.h}; }
inline F2 operator-(F2 a, F2 b) { return {a.l - b.l, a.h - b.h}; }
inline F2 operator*(F2 a, F2 b) { return {a.l * b.l, a.h * b.h}; }
inline F2 operator/(F2 a, F2 b) { return {a.l / b.l, a.h / b.h}; }
inline F2 operator-(F2 a) { return {-a.l, -a.h}; }
inline F2 sqrt(F2 a) { return {std::sqrt(a.l), std::sqrt(a.h)}; }
inline F2 add_lo(F2 a, double x) { return {a.l + x, a.h}; }
inline bool both_positive(F2 a) { return a.l > 0 && a.h > 0; }
inline int greater_mask(F2 a, F2 b) { return (a.l > b.l ? 1 : 0) | (a.h > b.h ? 2 : 0); }

}  // namespace scalar
#endif

// lo + hi: the horizontal sum, in that order (F2 of either build; found by argument lookup).
inline double sum(F2 a) { return lo(a) + hi(a); }

}  // namespace sim::simd
