// Four hinges at a time on the AVX2 path (sim/simd_path.hpp): hinge_psi4 is sim/bending_pair.hpp's
// hinge_psi2 with sim::simd::avx2::F4 lanes, each lane performing exactly the IEEE operations of the
// scalar sim::hinge_psi in the same order (the same expression trees as hinge_psi2), so a lane's psi
// and gradient are the bits of hinge_psi for that hinge. emit_range4 / energy_range4 are
// emit_range / energy_range with the same output and the same order of the energy sum (hinge order,
// from +0), four hinges per call. Everything here is target("avx2") by attribute (sim/simd_quad.hpp)
// and only called when the path is avx2 (sim/bending.cpp). tests/sim/simd_quad_test.cpp compares
// every lane with hinge_psi and the ranges with the SSE2 ones.
#pragma once
#include "sim/simd_quad.hpp"
#if defined(STAPLESIM_HAVE_AVX2_PATH)
#include <array>
#include <vector>

#include "sim/bending.hpp"
#include "sim/force_terms.hpp"
#include "sim/state.hpp"

namespace sim::bending_avx2 {

using simd::avx2::F4;
namespace v4 = simd::avx2;

inline constexpr double kFoldLimit4 = 1e-2;  // as bending_pair.hpp's kFoldLimit

struct V4 {
  F4 x, y, z;
};
STAPLESIM_AVX2_INLINE V4 operator+(const V4& a, const V4& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
STAPLESIM_AVX2_INLINE V4 operator-(const V4& a, const V4& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
STAPLESIM_AVX2_INLINE V4 operator*(const V4& a, F4 s) { return {a.x * s, a.y * s, a.z * s}; }
STAPLESIM_AVX2_INLINE F4 dot(const V4& a, const V4& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
STAPLESIM_AVX2_INLINE V4 cross(const V4& a, const V4& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
// (x, y, z, -) of a Vec3 without reading past it (the last particle of s.x ends the array).
STAPLESIM_AVX2_INLINE __m256d load3(const Vec3& v) {
  return _mm256_maskload_pd(&v.x, _mm256_set_epi64x(0, -1, -1, -1));
}
// Point k of the four hinges: four rows (x, y, z, -) transposed to lanes.
STAPLESIM_AVX2_INLINE V4 gather(const Vec3* x, const Hinge* const h[4], int k) {
  const __m256d r0 = load3(x[h[0]->p[k]]), r1 = load3(x[h[1]->p[k]]);
  const __m256d r2 = load3(x[h[2]->p[k]]), r3 = load3(x[h[3]->p[k]]);
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1);  // x0 x1 z0 z1
  const __m256d t1 = _mm256_unpackhi_pd(r0, r1);  // y0 y1 - -
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3);  // x2 x3 z2 z3
  const __m256d t3 = _mm256_unpackhi_pd(r2, r3);  // y2 y3 - -
  return {{_mm256_permute2f128_pd(t0, t2, 0x20)}, {_mm256_permute2f128_pd(t1, t3, 0x20)},
          {_mm256_permute2f128_pd(t0, t2, 0x31)}};
}
// Lanes to rows: r[k] = (x_k, y_k, z_k, z_k).
STAPLESIM_AVX2_INLINE void rows(const V4& v, __m256d r[4]) {
  const __m256d t0 = _mm256_unpacklo_pd(v.x.v, v.y.v);  // x0 y0 x2 y2
  const __m256d t1 = _mm256_unpackhi_pd(v.x.v, v.y.v);  // x1 y1 x3 y3
  const __m256d t2 = _mm256_unpacklo_pd(v.z.v, v.z.v);  // z0 z0 z2 z2
  const __m256d t3 = _mm256_unpackhi_pd(v.z.v, v.z.v);  // z1 z1 z3 z3
  r[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  r[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}
// Row k to g[k][j]. Wide: four doubles (the fourth lands on g[k][j + 1].x, written after; j < 5).
template <bool Wide>
STAPLESIM_AVX2_INLINE void put(std::array<Vec3, 6>* const g[4], int j, const __m256d r[4]) {
  for (int k = 0; k < 4; ++k) {
    double* p = &(*g[k])[j].x;
    if (Wide) {
      _mm256_storeu_pd(p, r[k]);
    } else {
      _mm_storeu_pd(p, _mm256_castpd256_pd128(r[k]));
      _mm_store_sd(p + 2, _mm256_extractf128_pd(r[k], 1));
    }
  }
}

// hinge_psi of hinges h[0..3] (lane k: h[k]) at positions x: bit k of the result when h[k]'s psi is
// valid. psi gets all lanes; with Gradient, g[k] the gradients (written when the result is not 0).
template <bool Gradient>
STAPLESIM_AVX2_INLINE int hinge_psi4(const Vec3* x, const Hinge* const h[4], F4* psi, std::array<Vec3, 6>* const g[4]) {
  const V4 x3 = gather(x, h, 0), x4 = gather(x, h, 1);
  const F4 half = v4::splat(0.5);
  const V4 x1 = (gather(x, h, 2) + gather(x, h, 3)) * half;
  const V4 x2 = (gather(x, h, 4) + gather(x, h, 5)) * half;
  const V4 E = x4 - x3;
  const F4 le2 = dot(E, E);
  const V4 d13 = x1 - x3, d14 = x1 - x4, d24 = x2 - x4, d23 = x2 - x3;
  const V4 N1 = cross(d13, d14), N2 = cross(d24, d23);
  const F4 a1 = dot(N1, N1), a2 = dot(N2, N2);
  const F4 zero = v4::zero(), one = v4::splat(1.0);
  int valid = v4::greater_mask(le2, zero) & v4::greater_mask(a1, zero) & v4::greater_mask(a2, zero);
  if (!valid) return 0;
  const F4 le = v4::sqrt(le2);
  const F4 r1 = v4::sqrt(a1), r2 = v4::sqrt(a2);
  const F4 ile = one / le, ir1 = one / r1, ir2 = one / r2;
  const V4 n1 = N1 * ir1, n2 = N2 * ir2;
  const F4 c = dot(n1, n2);
  const F4 sn = dot(cross(n1, n2), E) * ile;
  const F4 opc = one + c;
  valid &= v4::greater_mask(opc, v4::splat(kFoldLimit4));
  if (!valid) return 0;
  const F4 ic = one / opc;
  *psi = v4::splat(2.0) * sn * ic;
  if constexpr (Gradient) {
    const F4 s = v4::splat(-2.0) * ic;
    const V4 w1 = N1 * (ir1 * ir1), w2 = N2 * (ir2 * ir2);
    const V4 u1 = w1 * le, u2 = w2 * le;
    const V4 u3 = w1 * (dot(d14, E) * ile) + w2 * (dot(d24, E) * ile);
    const V4 u4 = w1 * (-dot(d13, E) * ile) - w2 * (dot(d23, E) * ile);
    const V4 g2 = u1 * (half * s), g4 = u2 * (half * s);
    // In gradient order (each wide store's spill is overwritten by the next gradient).
    __m256d r[4];
    rows(u3 * s, r);
    put<true>(g, 0, r);
    rows(u4 * s, r);
    put<true>(g, 1, r);
    rows(g2, r);
    put<true>(g, 2, r);
    put<true>(g, 3, r);
    rows(g4, r);
    put<true>(g, 4, r);
    put<false>(g, 5, r);
  }
  return valid;
}

inline bool stiff4(const Hinge& h) { return h.stiffness > 0 || h.damping > 0; }

inline void fill4(Stencil& st, const Hinge& h, double phi) {
  st.p = h.p;
  st.n = 6;
  st.phi = phi;
  st.k = h.stiffness;
  st.c = h.damping;
}

// bending_pair.hpp's emit_range (same stencils, same energy bits), four hinges per hinge_psi4; the
// last 1-3 taken hinges of the range go through the scalar hinge_psi (the same bits per hinge).
template <bool Energy>
STAPLESIM_AVX2 size_t emit_range4(const State& s, size_t lo, size_t hi, Stencil* o, double* energy) {
  const Hinge* hs = s.hinges.data();
  const Vec3* x = s.x.data();
  double sum = 0;
  auto take = [](const Hinge& h) { return h.alive && (Energy || stiff4(h)); };
  size_t m = 0;  // written; m + 4 <= hi - lo before every quad (four hinges not yet consumed)
  size_t i = lo;
  for (;;) {
    const Hinge* h[4];
    int got = 0;
    while (got < 4) {
      while (i < hi && !take(hs[i])) ++i;
      if (i >= hi) break;
      h[got++] = &hs[i++];
    }
    if (got < 4) {
      for (int k = 0; k < got; ++k) {
        const Hinge& a = *h[k];
        double psi = 0;
        if (!hinge_psi(s.x, a, &psi, &o[m].g)) continue;
        const double phi = psi - a.rest;
        if (Energy) sum += 0.5 * a.stiffness * phi * phi;
        if (!Energy || stiff4(a)) fill4(o[m++], a, phi);
      }
      break;
    }
    std::array<Vec3, 6>* g[4] = {&o[m].g, &o[m + 1].g, &o[m + 2].g, &o[m + 3].g};
    F4 psi = v4::zero();
    const int valid = hinge_psi4<true>(x, h, &psi, g);
    alignas(32) double phi[4];
    _mm256_store_pd(phi, (psi - v4::set(h[0]->rest, h[1]->rest, h[2]->rest, h[3]->rest)).v);
    const size_t m0 = m;
    for (int k = 0; k < 4; ++k) {
      if (!(valid >> k & 1)) continue;
      const Hinge& a = *h[k];
      if (Energy) sum += 0.5 * a.stiffness * phi[k] * phi[k];
      if (Energy && !stiff4(a)) continue;
      if (m != m0 + k) o[m].g = o[m0 + k].g;  // m < m0 + k: an earlier lane was skipped
      fill4(o[m++], a, phi[k]);
    }
  }
  if (Energy) *energy = sum;
  return m;
}

// bending_pair.hpp's energy_range (same bits), four hinges per hinge_psi4.
STAPLESIM_AVX2 inline double energy_range4(const State& s, size_t lo, size_t hi) {
  const Hinge* hs = s.hinges.data();
  const Vec3* x = s.x.data();
  double sum = 0;
  size_t i = lo;
  for (;;) {
    const Hinge* h[4];
    int got = 0;
    while (got < 4) {
      while (i < hi && !hs[i].alive) ++i;
      if (i >= hi) break;
      h[got++] = &hs[i++];
    }
    if (got < 4) {
      for (int k = 0; k < got; ++k) {
        const Hinge& a = *h[k];
        double psi = 0;
        if (hinge_psi(s.x, a, &psi, nullptr)) sum += 0.5 * a.stiffness * (psi - a.rest) * (psi - a.rest);
      }
      break;
    }
    F4 psi = v4::zero();
    const int valid = hinge_psi4<false>(x, h, &psi, nullptr);
    alignas(32) double phi[4];
    _mm256_store_pd(phi, (psi - v4::set(h[0]->rest, h[1]->rest, h[2]->rest, h[3]->rest)).v);
    for (int k = 0; k < 4; ++k)
      if (valid >> k & 1) sum += 0.5 * h[k]->stiffness * phi[k] * phi[k];
  }
  return sum;
}

}  // namespace sim::bending_avx2
#endif
