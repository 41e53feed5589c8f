#include "sim/bending.hpp"

#include <algorithm>
#include <tuple>

#include "sim/bending_pair.hpp"
#include "sim/bending_quad.hpp"
#include "sim/simd_path.hpp"
#include "sim/parallel.hpp"

namespace sim {

namespace {

using namespace STAPLESIM_BENDING_PAIR_NS;  // sim/bending_pair.hpp: hinge_psi2, emit_range, kFoldLimit

bool usable(const Quad& q) { return q.alive() && !(q.flags & kQuadPartiallySplit); }

// One edge of a quad: (lo, hi) particle pair, the quad, and the edge's position k in the quad.
struct EdgeRef {
  uint32_t lo, hi, quad;
  uint8_t k;
  bool operator<(const EdgeRef& o) const { return std::tie(lo, hi, quad, k) < std::tie(o.lo, o.hi, o.quad, o.k); }
};

// Hinges of the shared edges of usable quads, in edge order (lo, hi), without stiffness.
std::vector<Hinge> candidate_hinges(const State& s) {
  std::vector<EdgeRef> e;
  e.reserve(s.quads.size() * 4);
  for (uint32_t q = 0; q < s.quads.size(); ++q) {
    if (!usable(s.quads[q])) continue;
    const auto& p = s.quads[q].p;
    for (uint8_t k = 0; k < 4; ++k) {
      const uint32_t a = p[k], b = p[(k + 1) & 3];
      if (a == b) continue;
      e.push_back({std::min(a, b), std::max(a, b), q, k});
    }
  }
  std::sort(e.begin(), e.end());
  std::vector<Hinge> out;
  for (size_t i = 0; i < e.size();) {
    size_t j = i;
    while (j < e.size() && e[j].lo == e[i].lo && e[j].hi == e[i].hi) ++j;
    if (j - i == 2) {  // exactly two quads on the edge (more: a non-manifold edge, no hinge)
      const Quad& q0 = s.quads[e[i].quad];
      const Quad& q1 = s.quads[e[i + 1].quad];
      const uint8_t k0 = e[i].k, k1 = e[i + 1].k;
      // Consistent orientation: quad 1 runs the edge the other way.
      if (q0.p[k0] == q1.p[(k1 + 1) & 3] && q0.p[(k0 + 1) & 3] == q1.p[k1]) {
        Hinge h;
        h.p = {q0.p[k0], q0.p[(k0 + 1) & 3], q0.p[(k0 + 2) & 3], q0.p[(k0 + 3) & 3],
               q1.p[(k1 + 2) & 3], q1.p[(k1 + 3) & 3]};
        h.quad = {e[i].quad, e[i + 1].quad};
        out.push_back(h);
      }
    }
    i = j;
  }
  return out;
}

// |e| / h_e of a hinge at positions x (file comment of bending.hpp), 0 when degenerate.
double length_over_height(const std::vector<Vec3>& x, const Hinge& h) {
  const Vec3 e0 = x[h.p[0]], e1 = x[h.p[1]];
  const Vec3 A = (x[h.p[2]] + x[h.p[3]]) * 0.5, B = (x[h.p[4]] + x[h.p[5]]) * 0.5;
  const Vec3 E = e1 - e0;
  const double n1 = norm(cross(A - e0, A - e1)), n2 = norm(cross(B - e1, B - e0));
  const double e2 = norm2(E);
  if (!(n1 + n2 > 0)) return 0;
  return 2.0 * e2 / (n1 + n2);  // |e| / (0.5 (|N1| + |N2|) / |e|)
}

}  // namespace

bool hinge_psi(const std::vector<Vec3>& x, const Hinge& h, double* psi, std::array<Vec3, 6>* g) {
  const Vec3 x3 = x[h.p[0]], x4 = x[h.p[1]];
  const Vec3 x1 = (x[h.p[2]] + x[h.p[3]]) * 0.5, x2 = (x[h.p[4]] + x[h.p[5]]) * 0.5;
  const Vec3 E = x4 - x3;
  const double le2 = norm2(E);
  const Vec3 N1 = cross(x1 - x3, x1 - x4), N2 = cross(x2 - x4, x2 - x3);
  const double a1 = norm2(N1), a2 = norm2(N2);
  if (!(le2 > 0) || !(a1 > 0) || !(a2 > 0)) return false;
  // Reciprocals once, then products: 5 divisions instead of ~19 (the long-latency part).
  const double le = std::sqrt(le2);
  const double r1 = std::sqrt(a1), r2 = std::sqrt(a2);
  const double ile = 1.0 / le, ir1 = 1.0 / r1, ir2 = 1.0 / r2;
  const Vec3 n1 = N1 * ir1, n2 = N2 * ir2;
  const double c = dot(n1, n2);
  const double sn = dot(cross(n1, n2), E) * ile;
  if (!(1.0 + c > kFoldLimit)) return false;
  const double ic = 1.0 / (1.0 + c);
  *psi = 2.0 * sn * ic;
  if (g) {
    // dtheta/dx (Bridson et al. 2003), times dpsi/dtheta = 2 / (1 + cos theta); the sign makes it
    // the gradient of theta = atan2(sn, c) as defined here (tests/sim/bending_test.cpp checks it
    // against finite differences).
    const double s = -2.0 * ic;
    const Vec3 w1 = N1 * (ir1 * ir1), w2 = N2 * (ir2 * ir2);
    const Vec3 u1 = w1 * le, u2 = w2 * le;
    const Vec3 u3 = w1 * (dot(x1 - x4, E) * ile) + w2 * (dot(x2 - x4, E) * ile);
    const Vec3 u4 = w1 * (-dot(x1 - x3, E) * ile) - w2 * (dot(x2 - x3, E) * ile);
    (*g)[0] = u3 * s;
    (*g)[1] = u4 * s;
    (*g)[2] = u1 * (0.5 * s);
    (*g)[3] = (*g)[2];
    (*g)[4] = u2 * (0.5 * s);
    (*g)[5] = (*g)[4];
  }
  return true;
}

size_t build_hinges(State& s, const std::vector<double>& plate_stiffness_per_limb, const std::vector<double>& beta) {
  std::vector<std::pair<uint32_t, uint32_t>> have;
  for (const Hinge& h : s.hinges)
    if (h.alive) have.push_back({h.quad[0], h.quad[1]});
  std::sort(have.begin(), have.end());
  size_t added = 0;
  for (Hinge h : candidate_hinges(s)) {
    if (std::binary_search(have.begin(), have.end(), std::make_pair(h.quad[0], h.quad[1]))) continue;
    const uint16_t limb = s.quads[h.quad[0]].limb;
    const double D = limb < plate_stiffness_per_limb.size() ? plate_stiffness_per_limb[limb] : 0.0;
    if (!(D > 0)) continue;
    double psi = 0;
    if (!hinge_psi(s.x, h, &psi, nullptr)) continue;
    h.rest = psi;
    h.stiffness = D * length_over_height(s.x, h);
    h.damping = (limb < beta.size() ? beta[limb] : 0.0) * h.stiffness;
    s.hinges.push_back(h);
    ++added;
  }
  if (added) s.topology_version += 1;
  return added;
}

std::array<size_t, 2> sync_hinges(State& s) {
  size_t died = 0;
  double ks = 0, cs = 0;
  for (Hinge& h : s.hinges) {
    if (!h.alive) continue;
    if (usable(s.quads[h.quad[0]]) && usable(s.quads[h.quad[1]])) continue;
    h.alive = false;
    ++died;
    ks += h.stiffness;
    cs += h.damping;
  }
  size_t added = 0;
  if (died > 0) {
    std::vector<std::pair<uint32_t, uint32_t>> have;
    for (const Hinge& h : s.hinges)
      if (h.alive) have.push_back({h.quad[0], h.quad[1]});
    std::sort(have.begin(), have.end());
    for (Hinge h : candidate_hinges(s)) {
      if (std::binary_search(have.begin(), have.end(), std::make_pair(h.quad[0], h.quad[1]))) continue;
      double psi = 0;
      if (!hinge_psi(s.x, h, &psi, nullptr)) continue;
      h.rest = psi;  // stapled as it lies: no moment at firing
      h.stiffness = ks / static_cast<double>(died);
      h.damping = cs / static_cast<double>(died);
      s.hinges.push_back(h);
      ++added;
    }
    s.topology_version += 1;
  }
  return {died, added};
}

namespace {

// bending_terms' work, with or without the energy: two halves of the hinges, [0, nh/2) and
// [nh/2, nh), each in hinge order (sim/bending_pair.hpp, two hinges at a time), side by side with
// `par`. Replace: out.stencils' old elements are reused (bending_terms_replace), each half writes
// in place. Append: the first half into out.stencils, the second into the worker's scratch (kept
// at its size across steps: no clearing), appended after the first.
// emit_range on the active SIMD path (sim/simd_path.hpp): the same stencils and bits on each.
template <bool Energy>
size_t emit_on(bool wide, const State& s, size_t lo, size_t hi, Stencil* o, double* energy) {
#if defined(STAPLESIM_HAVE_AVX2_PATH)
  if (wide) return bending_avx2::emit_range4<Energy>(s, lo, hi, o, energy);
#endif
  (void)wide;
  return emit_range<Energy>(s, lo, hi, o, energy);
}

double energy_on(bool wide, const State& s, size_t lo, size_t hi) {
#if defined(STAPLESIM_HAVE_AVX2_PATH)
  if (wide) return bending_avx2::energy_range4(s, lo, hi);
#endif
  (void)wide;
  return energy_range(s, lo, hi);
}

template <bool Energy>
void terms(const State& s, ForceTerms& out, Parallel* par, double* energy, bool replace) {
  const size_t nh = s.hinges.size(), h0 = nh / 2;
  const bool wide = simd::active_path() == simd::Path::avx2;
  double e[2] = {0, 0};
  size_t n[2] = {0, 0};
  if (replace) {
    // Every field of a written stencil is set: the old elements need no clearing, and a resize
    // only value-initialises elements beyond the old size.
    out.stencils.resize(nh);
    Stencil* o = out.stencils.data();
    auto part = [&](int p) {
      n[p] = p == 0 ? emit_on<Energy>(wide, s, 0, h0, o, &e[0]) : emit_on<Energy>(wide, s, h0, nh, o + h0, &e[1]);
    };
    if (par) par->run(part);
    else {
      part(0);
      part(1);
    }
    // The second half starts at h0; closed up when the first skipped a hinge (dead, without
    // stiffness or damping, or degenerate).
    if (n[0] < h0) std::copy(o + h0, o + h0 + n[1], o + n[0]);
    out.stencils.resize(n[0] + n[1]);
  } else {
    const size_t base = out.stencils.size();
    out.stencils.reserve(base + nh);
    if (par && par->threads() == 2) {
      std::vector<Stencil>& tail = par->stencil_scratch();
      if (tail.size() < nh - h0) tail.resize(nh - h0);
      par->run([&](int p) {
        if (p == 0) {
          out.stencils.resize(base + h0);
          n[0] = emit_on<Energy>(wide, s, 0, h0, out.stencils.data() + base, &e[0]);
        } else {
          n[1] = emit_on<Energy>(wide, s, h0, nh, tail.data(), &e[1]);
        }
      });
      out.stencils.resize(base + n[0]);
      out.stencils.insert(out.stencils.end(), tail.begin(), tail.begin() + static_cast<std::ptrdiff_t>(n[1]));
    } else {
      out.stencils.resize(base + nh);
      Stencil* o = out.stencils.data() + base;
      n[0] = emit_on<Energy>(wide, s, 0, h0, o, &e[0]);
      n[1] = emit_on<Energy>(wide, s, h0, nh, o + n[0], &e[1]);
      out.stencils.resize(base + n[0] + n[1]);
    }
  }
  out.bending = out.stencils.size();
  if (Energy) *energy = e[0] + e[1];
}

}  // namespace

void bending_terms(const State& s, ForceTerms& out, Parallel* par) { terms<false>(s, out, par, nullptr, false); }

void bending_terms(const State& s, ForceTerms& out, Parallel* par, double* energy) {
  if (energy) terms<true>(s, out, par, energy, false);
  else terms<false>(s, out, par, nullptr, false);
}

void bending_terms_replace(const State& s, ForceTerms& out, Parallel* par, double* energy) {
  if (energy) terms<true>(s, out, par, energy, true);
  else terms<false>(s, out, par, nullptr, true);
}

double bending_energy(const State& s, Parallel* par) {
  // Two halves of the hinges, each summed in order, then half 0 + half 1: the same bits with and
  // without `par` and for any thread count.
  const size_t nh = s.hinges.size();
  const bool wide = simd::active_path() == simd::Path::avx2;
  double e[2] = {0, 0};
  auto half = [&](int p) { e[p] = p == 0 ? energy_on(wide, s, 0, nh / 2) : energy_on(wide, s, nh / 2, nh); };
  if (par) par->run(half);
  else {
    half(0);
    half(1);
  }
  return e[0] + e[1];
}

}  // namespace sim
