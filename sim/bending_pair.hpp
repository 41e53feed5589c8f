// Two hinges at a time (sim/bending.cpp's bending_terms and bending_energy): hinge_psi of two hinges
// in the two lanes of sim::simd::F2 (sim/simd_pair.hpp). Each lane performs exactly the IEEE
// operations of the scalar sim::hinge_psi in the same order (vec3.hpp's expression trees: dot =
// (x x' + y y') + z z', cross = (y z' - z y', z x' - x z', x y' - y x'), v * s per component), so
// a lane's psi and gradient are the bits of hinge_psi for that hinge; the scalar early returns are
// decided per lane (a lane that fails is skipped, as the scalar code skips the hinge).
// tests/sim/bending_test.cpp checks it against hinge_psi; bending_scalar_test.cpp compiles this
// header a second time with STAPLESIM_SCALAR (namespace sim::bending_scalar) and checks the same.
#pragma once
#include <array>
#include <vector>

#include "sim/bending.hpp"
#include "sim/force_terms.hpp"
#include "sim/simd_pair.hpp"
#include "sim/state.hpp"

#if defined(STAPLESIM_F2_SSE2)
#define STAPLESIM_BENDING_PAIR_NS bending_sse2
#else
#define STAPLESIM_BENDING_PAIR_NS bending_scalar
#endif

namespace sim {
namespace STAPLESIM_BENDING_PAIR_NS {

using simd::F2;

inline constexpr double kFoldLimit = 1e-2;  // 1 + cos(theta) below this: theta beyond ~172 degrees

// A Vec3 per lane: x, y, z of two hinges' points.
struct V2 {
  F2 x, y, z;
};
inline V2 operator+(const V2& a, const V2& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V2 operator-(const V2& a, const V2& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V2 operator*(const V2& a, F2 s) { return {a.x * s, a.y * s, a.z * s}; }
inline F2 dot(const V2& a, const V2& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V2 cross(const V2& a, const V2& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V2 gather(const Vec3& a, const Vec3& b) {
  return {simd::gather(&a.x, &b.x), simd::gather(&a.y, &b.y), simd::gather(&a.z, &b.z)};
}
inline void scatter(Vec3& a, Vec3& b, const V2& v) {
  simd::scatter(&a.x, &b.x, v.x);
  simd::scatter(&a.y, &b.y, v.y);
  simd::scatter(&a.z, &b.z, v.z);
}

// hinge_psi of hinges a (lane lo) and b (lane hi) at positions x: bit 0 of the result when a's psi
// is valid, bit 1 for b. psi gets both lanes; with Gradient, ga and gb the gradients (written when
// the result is not 0, lanes that are not valid included: their values are meaningless).
template <bool Gradient>
inline int hinge_psi2(const Vec3* x, const Hinge& a, const Hinge& b, F2* psi, std::array<Vec3, 6>* ga,
                      std::array<Vec3, 6>* gb) {
  const V2 x3 = gather(x[a.p[0]], x[b.p[0]]), x4 = gather(x[a.p[1]], x[b.p[1]]);
  const F2 half = simd::splat(0.5);
  const V2 x1 = (gather(x[a.p[2]], x[b.p[2]]) + gather(x[a.p[3]], x[b.p[3]])) * half;
  const V2 x2 = (gather(x[a.p[4]], x[b.p[4]]) + gather(x[a.p[5]], x[b.p[5]])) * half;
  const V2 E = x4 - x3;
  const F2 le2 = dot(E, E);
  const V2 d13 = x1 - x3, d14 = x1 - x4, d24 = x2 - x4, d23 = x2 - x3;
  const V2 N1 = cross(d13, d14), N2 = cross(d24, d23);
  const F2 a1 = dot(N1, N1), a2 = dot(N2, N2);
  const F2 zero = simd::zero(), one = simd::splat(1.0);
  int valid = simd::greater_mask(le2, zero) & simd::greater_mask(a1, zero) & simd::greater_mask(a2, zero);
  if (!valid) return 0;
  const F2 le = simd::sqrt(le2);
  const F2 r1 = simd::sqrt(a1), r2 = simd::sqrt(a2);
  const F2 ile = one / le, ir1 = one / r1, ir2 = one / r2;
  const V2 n1 = N1 * ir1, n2 = N2 * ir2;
  const F2 c = dot(n1, n2);
  const F2 sn = dot(cross(n1, n2), E) * ile;
  const F2 opc = one + c;
  valid &= simd::greater_mask(opc, simd::splat(kFoldLimit));
  if (!valid) return 0;
  const F2 ic = one / opc;
  *psi = simd::splat(2.0) * sn * ic;
  if constexpr (Gradient) {
    const F2 s = simd::splat(-2.0) * ic;
    const V2 w1 = N1 * (ir1 * ir1), w2 = N2 * (ir2 * ir2);
    const V2 u1 = w1 * le, u2 = w2 * le;
    const V2 u3 = w1 * (dot(d14, E) * ile) + w2 * (dot(d24, E) * ile);
    const V2 u4 = w1 * (-dot(d13, E) * ile) - w2 * (dot(d23, E) * ile);
    const V2 g2 = u1 * (half * s), g4 = u2 * (half * s);
    scatter((*ga)[0], (*gb)[0], u3 * s);
    scatter((*ga)[1], (*gb)[1], u4 * s);
    scatter((*ga)[2], (*gb)[2], g2);
    scatter((*ga)[3], (*gb)[3], g2);
    scatter((*ga)[4], (*gb)[4], g4);
    scatter((*ga)[5], (*gb)[5], g4);
  }
  return valid;
}

inline bool stiff(const Hinge& h) { return h.stiffness > 0 || h.damping > 0; }

inline void fill(Stencil& st, const Hinge& h, double phi) {
  st.p = h.p;
  st.n = 6;
  st.phi = phi;
  st.k = h.stiffness;
  st.c = h.damping;
}

// The stencils of hinges [lo, hi) written to o[0 ..) in hinge order (o has room for hi - lo; every
// field of a written stencil is set, so o's old contents do not matter), as bending_terms' scalar
// loop: a stencil for every alive hinge with stiffness or damping and a valid psi. Returns their
// number. With Energy, *energy = the sum in hinge order over the alive hinges with a valid psi
// (stiff or not, as bending_energy) of 0.5 k (psi - rest)^2, from +0.
template <bool Energy>
inline size_t emit_range(const State& s, size_t lo, size_t hi, Stencil* o, double* energy) {
  const Hinge* hs = s.hinges.data();
  const Vec3* x = s.x.data();
  double sum = 0;
  auto take = [](const Hinge& h) { return h.alive && (Energy || stiff(h)); };
  size_t m = 0;  // written; m + 2 <= hi - lo before every pair (two hinges not yet consumed)
  size_t i = lo;
  for (;;) {
    while (i < hi && !take(hs[i])) ++i;
    if (i >= hi) break;
    size_t j = i + 1;
    while (j < hi && !take(hs[j])) ++j;
    const Hinge& a = hs[i];
    if (j >= hi) {  // the last one alone: the scalar code itself
      double psi = 0;
      if (!hinge_psi(s.x, a, &psi, &o[m].g)) break;
      const double phi = psi - a.rest;
      if (Energy) sum += 0.5 * a.stiffness * phi * phi;
      if (!Energy || stiff(a)) fill(o[m++], a, phi);
      break;
    }
    const Hinge& b = hs[j];
    F2 psi = simd::zero();
    const int valid = hinge_psi2<true>(x, a, b, &psi, &o[m].g, &o[m + 1].g);
    const F2 phi = psi - simd::make(a.rest, b.rest);
    const double phi_a = simd::lo(phi), phi_b = simd::hi(phi);
    if (Energy) {
      if (valid & 1) sum += 0.5 * a.stiffness * phi_a * phi_a;
      if (valid & 2) sum += 0.5 * b.stiffness * phi_b * phi_b;
    }
    const bool ea = (valid & 1) && (!Energy || stiff(a)), eb = (valid & 2) && (!Energy || stiff(b));
    if (ea) fill(o[m++], a, phi_a);
    if (eb) {
      if (!ea) o[m].g = o[m + 1].g;
      fill(o[m++], b, phi_b);
    }
    i = j + 1;
  }
  if (Energy) *energy = sum;
  return m;
}

// The same appended to a vector.
template <bool Energy>
inline void emit_range(const State& s, size_t lo, size_t hi, std::vector<Stencil>& o, double* energy) {
  const size_t n = o.size();
  o.resize(n + (hi - lo));
  o.resize(n + emit_range<Energy>(s, lo, hi, o.data() + n, energy));
}

// bending_energy's sum over hinges [lo, hi): alive hinges with a valid psi, in hinge order, from +0.
inline double energy_range(const State& s, size_t lo, size_t hi) {
  const Hinge* hs = s.hinges.data();
  const Vec3* x = s.x.data();
  double sum = 0;
  size_t i = lo;
  for (;;) {
    while (i < hi && !hs[i].alive) ++i;
    if (i >= hi) break;
    size_t j = i + 1;
    while (j < hi && !hs[j].alive) ++j;
    const Hinge& a = hs[i];
    if (j >= hi) {
      double psi = 0;
      if (hinge_psi(s.x, a, &psi, nullptr)) sum += 0.5 * a.stiffness * (psi - a.rest) * (psi - a.rest);
      break;
    }
    const Hinge& b = hs[j];
    F2 psi = simd::zero();
    const int valid = hinge_psi2<false>(x, a, b, &psi, nullptr, nullptr);
    const F2 phi = psi - simd::make(a.rest, b.rest);
    if (valid & 1) sum += 0.5 * a.stiffness * simd::lo(phi) * simd::lo(phi);
    if (valid & 2) sum += 0.5 * b.stiffness * simd::hi(phi) * simd::hi(phi);
    i = j + 1;
  }
  return sum;
}

}  // namespace bending_sse2 / bending_scalar
}  // namespace sim
