// sim::simd::F4: four doubles in one AVX (256-bit) register, lane by lane the same IEEE operations
// as sim/simd_pair.hpp's F2 and the scalar code (add, subtract, multiply, divide, square root, sign
// flip; nothing fused: no "fma" in the target, -ffp-contract=off). Only for code that runs when
// sim::simd::active_path() is Path::avx2 (sim/simd_path.hpp): every function here, and every function
// that uses them, is compiled for target("avx2") by attribute (STAPLESIM_AVX2 / STAPLESIM_AVX2_INLINE)
// inside the ordinary translation units; nothing is built with -mavx2, so inline functions and
// templates of other headers stay baseline x86-64 code (no AVX instruction can leak into code the
// linker shares with the SSE2 path).
#pragma once
#if defined(__x86_64__) && !defined(STAPLESIM_SCALAR)
#include <immintrin.h>
#define STAPLESIM_HAVE_AVX2_PATH 1
#define STAPLESIM_AVX2 __attribute__((target("avx2")))
#define STAPLESIM_AVX2_INLINE inline __attribute__((target("avx2"), always_inline))

namespace sim::simd::avx2 {

struct F4 {
  __m256d v;
};
STAPLESIM_AVX2_INLINE F4 set(double a, double b, double c, double d) { return {_mm256_set_pd(d, c, b, a)}; }
STAPLESIM_AVX2_INLINE F4 splat(double x) { return {_mm256_set1_pd(x)}; }
STAPLESIM_AVX2_INLINE F4 zero() { return {_mm256_setzero_pd()}; }
STAPLESIM_AVX2_INLINE F4 load(const double* p) { return {_mm256_loadu_pd(p)}; }
STAPLESIM_AVX2_INLINE void store(double* p, F4 a) { _mm256_storeu_pd(p, a.v); }
STAPLESIM_AVX2_INLINE F4 operator+(F4 a, F4 b) { return {_mm256_add_pd(a.v, b.v)}; }
STAPLESIM_AVX2_INLINE F4 operator-(F4 a, F4 b) { return {_mm256_sub_pd(a.v, b.v)}; }
STAPLESIM_AVX2_INLINE F4 operator*(F4 a, F4 b) { return {_mm256_mul_pd(a.v, b.v)}; }
STAPLESIM_AVX2_INLINE F4 operator/(F4 a, F4 b) { return {_mm256_div_pd(a.v, b.v)}; }
STAPLESIM_AVX2_INLINE F4 operator-(F4 a) { return {_mm256_xor_pd(a.v, _mm256_set1_pd(-0.0))}; }
STAPLESIM_AVX2_INLINE F4 sqrt(F4 a) { return {_mm256_sqrt_pd(a.v)}; }
// Bit k: lane k of a > lane k of b (ordered, non-signalling: false with a NaN, as the scalar >).
STAPLESIM_AVX2_INLINE int greater_mask(F4 a, F4 b) { return _mm256_movemask_pd(_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)); }
STAPLESIM_AVX2_INLINE double lane(F4 a, int k) {
  alignas(32) double t[4];
  _mm256_store_pd(t, a.v);
  return t[k];
}

}  // namespace sim::simd::avx2
#endif
