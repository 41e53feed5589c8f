// XPBD (Macklin, Mueller & Chentanez 2016) with small steps (Macklin et al. 2019): each dt is split
// into `substeps` substeps of h = dt / substeps; per substep
//   1. x_prev = x; predict v += h g, x = x + h v (free particles only; gravity is the only external
//      force, everything else is a constraint);
//   2. `iterations` Gauss-Seidel sweeps, the links in colour order (below) and then the anchors in
//      array order, with the Lagrange multipliers reset to 0 at the start of each substep:
//        link (a, b): C = |x_b - x_a| - L0, grad_b C = n = -grad_a C, compliance alpha = 1 / k,
//          tilde alpha = alpha / h^2,  dlambda = (-C - tilde alpha lambda) / (w_a + w_b + tilde alpha);
//        anchor: the zero-rest-length spring is the vector constraint C = x - p_tool (three
//          components, grad C = I, no direction singularity at zero length), compliance 1 / k;
//   3. v = (x - x_prev) / h;
//   4. damping, one velocity pass (links in colour order, then anchors): every link and anchor with damping c applies
//      the implicit (unconditionally stable) impulse of its dashpot over h,
//        link:   j = -c h v_rel.n / (1 + c h (w_a + w_b)),  v_a -= w_a j n, v_b += w_b j n,
//        anchor: j = -c h (v - v_tool) / (1 + c h w),      v += w j.
// Why a velocity pass rather than Macklin 2016 eq. 26 (gamma = alpha beta / h inside the position
// solve): with one Gauss-Seidel sweep, eq. 26 multiplies the sweep's lag error by (1 + gamma), so a
// hanging chain settles with its spring extensions off by ~(h^2 k / m + c h / m) relative; for
// tissue-like damping that is percent level. The velocity pass vanishes at rest, leaving only the
// undamped sweep's O(h^2 k / m) bias, and it is the same dashpot force c (v_b - v_a).n as
// sim/forces.hpp, integrated implicitly per link. Both converge at first order in h to the damped
// spring's closed form (tests/sim/integrator_test.cpp).
// Links or anchors with stiffness <= 0 have no position constraint (infinite compliance) but keep
// their damping. Pinned particles (w = 0) never move and have v = 0. The tool point is held at its
// current (end-of-step) pose through the substeps, as in the force-based integrators.
//
// Speed (same arithmetic, other order). Gauss-Seidel in link-array order is one long dependency
// chain: consecutive links share a particle, so every projection waits for the previous one's
// square root, division and stores. That took ~580 us per step on the default scene (3080 links,
// 10 substeps, a projection and a dashpot pass each). Now:
//  - Colour order. A greedy colouring in link-array order gives every active link the smallest
//    colour (0..63, one 64-bit mask per particle) not yet used by a link at either of its particles;
//    a link finding all 64 taken goes to a last, uncoloured group. Both passes visit colour 0's links
//    in array order, then colour 1's, and so on, the uncoloured group last. Links of one colour
//    touch disjoint particles, so their projections are independent. It is still a plain
//    Gauss-Seidel sweep (every projection sees all earlier updates), in another fixed order. The
//    order is a pure function of the active links' (a, b) in array order; it is kept between steps
//    only while that sequence is unchanged (compared every step, so a topology change that forgets
//    to bump State::topology_version is still caught), and a fresh integrator (checkpoint restore)
//    computes the same order: the bits do not depend on the integrator's history.
//  - Two links at a time. Within a colour, links are processed in pairs (sim/simd_pair.hpp's F2:
//    SSE2 on x86-64, a pair of doubles elsewhere or with STAPLESIM_SCALAR), one link per lane,
//    structure-of-arrays per-link data. Every lane does exactly the one-link code's operations in
//    its order (IEEE + - * / and sqrt are correctly rounded lane by lane; no fused or reassociated
//    operations), so a link gets the same bits whether it runs in a pair or alone (the odd link of a
//    colour, the uncoloured group, a pair where a link has zero length) and in either build
//    (tests/sim/xpbd_scalar_test.cpp).
//  - Per-link constants (1 / (k h^2), 1 / (w_a + w_b + tilde alpha), the dashpot factor) are kept
//    with the bits of their inputs (k, c, w_a, w_b, and h) and recomputed only when one differs.
//  - With one iteration per substep the multipliers are always 0 when read, so they are not stored
//    (the scalar formula's "- tilde alpha * 0" is dropped; it changes no bits for finite tilde alpha).
//  - Two parts (sim/parallel.hpp), as implicit Euler's: particles [0, split) and [split, n), split
//    the second limb's first particle (limb_split, a function of the state). Every constraint
//    belongs to a segment: 0 or 1 when all its particles are in that part, 2 (cross) otherwise
//    (contacts between the limbs, the join's seam links and hinges). One Gauss-Seidel sweep visits
//    segment 0 (its links in colour order, its anchors, its hinges and contacts in array order),
//    then segment 1, then segment 2; the velocity pass likewise (links, stencils, anchors). Segments
//    0 and 1 touch disjoint particles, so they run side by side (part 0 on the caller, part 1 on
//    the worker) or one after the other with the same bits; segment 2 runs on the caller after
//    both. Per substep: one fork for predict + segment 0/1 projections, one for velocities + 0/1
//    dashpots; with no cross constraint at all, one fork for the whole step. The per-link slots
//    (constants from the cache, SoA copies) of segments 0 and 1 are filled in their parts too. This is the previous
//    order (all links in colour order, anchors, stencils) with the two limbs' constraints moved
//    apart, which commute (disjoint particles); it gives other bits only where a cross constraint
//    now comes later than before: an anchor or a within-limb contact that used to follow it, a
//    seam link after a join (the default scene with XPBD at rest, whose cross constraints are
//    contacts between the limbs, keeps its hash).
//    A colour order for the hinges (so consecutive projections do not wait on each other) was
//    measured and dropped: more instructions (7.66 M vs 7.30 M per World::step) and slower wall
//    time, the hinges' 200-byte records then being read in scattered order.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <utility>
#include <vector>

#include "sim/forces.hpp"
#include "sim/integrator.hpp"
#include "sim/parallel.hpp"
#include "sim/simd_pair.hpp"

namespace sim {

namespace {

using simd::F2;

// The (x, y, z) of two particles, one per lane, and the pair update both sweeps make:
// a -= d * sa, b += d * sb, component by component.
struct F2x3 {
  F2 x, y, z;
};
inline F2x3 gather3(const double* p0, const double* p1) {
  return {simd::gather(p0, p1), simd::gather(p0 + 1, p1 + 1), simd::gather(p0 + 2, p1 + 2)};
}
inline void scatter3(double* p0, double* p1, const F2x3& v) {
  simd::scatter(p0, p1, v.x);
  simd::scatter(p0 + 1, p1 + 1, v.y);
  simd::scatter(p0 + 2, p1 + 2, v.z);
}
inline void move_apart(double* pa0, double* pa1, double* pb0, double* pb1, F2x3 a, F2x3 b, const F2x3& d, F2 sa,
                       F2 sb) {
  a = {a.x - d.x * sa, a.y - d.y * sa, a.z - d.z * sa};
  b = {b.x + d.x * sb, b.y + d.y * sb, b.z + d.z * sb};
  scatter3(pa0, pa1, a);
  scatter3(pb0, pb1, b);
}

// Links of one kind (position constraints or dashpots) in colour order, structure of arrays.
struct LinkSoA {
  std::vector<uint32_t> a, b;
  std::vector<double> wa, wb;
  std::vector<double> rest, at, inv_den;  // constraints: at = 1 / (k h^2), inv_den = 1 / (wa + wb + at)
  std::vector<double> fac;                // dashpots: fac = c h / (1 + c h (wa + wb))
  std::vector<uint32_t> end;              // end of each colour (the last group: uncoloured)
  void resize(size_t m) {  // the per-link arrays
    a.resize(m); b.resize(m); wa.resize(m); wb.resize(m); rest.resize(m); at.resize(m); inv_den.resize(m);
    fac.resize(m);
  }
  size_t size() const { return a.size(); }
};

#if defined(__GNUC__)
#define XPBD_INLINE inline __attribute__((always_inline))
#else
#define XPBD_INLINE inline
#endif

// Raw pointers into a LinkSoA for the inner loops.
struct LinkView {
  const uint32_t *a, *b;
  const double *wa, *wb, *rest, *inv_den, *fac;
  explicit LinkView(const LinkSoA& s)
      : a(s.a.data()), b(s.b.data()), wa(s.wa.data()), wb(s.wb.data()), rest(s.rest.data()),
        inv_den(s.inv_den.data()), fac(s.fac.data()) {}
};

constexpr int kColours = 64;
constexpr int kGroups = kColours + 1;  // groups per segment: the colours, then the uncoloured rest

class Xpbd final : public Integrator {
 public:
  explicit Xpbd(const IntegratorParams& p)
      : substeps_(p.substeps < 1 ? 1 : p.substeps), iterations_(p.iterations < 1 ? 1 : p.iterations),
        requested_threads_(p.threads) {}

  int threads() const override { return par_ ? par_->threads() : 0; }
  Parallel* parallel() override { return par_.get(); }

  void advance(const Scene& sc, State& s, IntegratorStats* stats, const ForceTerms* terms) override {
    const size_t n = s.x.size();
    const double h = sc.dt / substeps_;
    const uint32_t split = limb_split(s);
    // The thread count never changes the bits (sim/parallel.hpp), so it is chosen once.
    if (!par_) par_ = std::make_unique<Parallel>(resolve_threads(requested_threads_, split < n, n));
    Parallel& par = *par_;
    const uint32_t range[3] = {0, split, static_cast<uint32_t>(n)};
    // Segment of a set of particles: 0 or 1 when all are in that part, 2 (the cross segment) otherwise.
    auto part = [split](uint32_t p) { return p < split ? 0 : 1; };
    // Bending and contact terms: compliant constraints, linearised at the step's start (the
    // stencil's phi and gradient g, sim/force_terms.hpp), C(x) = phi + sum_i g_i . (x_i - x0_i),
    // compliance 1 / k, projected after the links and anchors in every substep in stencil order;
    // a hinge is an equality, a contact acts only while C < 0. Their dashpots (c along g) join the
    // velocity pass. The table, as in XPBD generally, is a position constraint in every substep
    // (z >= its contact height, sticking friction), not a penalty.
    for (auto& v : stencils_) v.clear();
    if (terms) {
      x0_.assign(s.x.begin(), s.x.end());
      for (size_t k = 0; k < terms->stencils.size(); ++k) {
        const Stencil& st = terms->stencils[k];
        StencilC c;
        c.st = &st;
        c.contact = k >= terms->bending;
        double gw2 = 0;
        for (int i = 0; i < st.n; ++i) gw2 += s.inv_mass[st.p[i]] * dot(st.g[i], st.g[i]);
        if (!(gw2 > 0)) continue;
        c.gw2 = gw2;
        c.at = st.k > 0 ? 1.0 / (st.k * (h * h)) : 0.0;
        if (st.c > 0) {
          const double ch = st.c * h;
          c.fac = ch / (1.0 + ch * gw2);
        }
        int seg = part(st.p[0]);
        for (int i = 1; i < st.n; ++i)
          if (part(st.p[i]) != seg) seg = 2;
        stencils_[seg].push_back(c);
      }
    }
    const double* table_z = terms && terms->table_z.size() == n ? terms->table_z.data() : nullptr;
    const double h2 = h * h;
    const double* w = s.inv_mass.data();

    // Active links (a position constraint, a dashpot or both) in array order, and their colour order.
    pairs_.clear();
    active_.clear();
    for (uint32_t i = 0; i < s.links.size(); ++i) {
      const Link& l = s.links[i];
      if (!l.alive || l.a == l.b) continue;
      if (w[l.a] + w[l.b] == 0) continue;
      if (!(l.stiffness > 0) && !(l.damping > 0)) continue;
      pairs_.push_back(l.a);
      pairs_.push_back(l.b);
      active_.push_back(i);
    }
    if (pairs_.size() != order_pairs_.size() || order_n_ != n || order_split_ != split ||
        (!pairs_.empty() && std::memcmp(pairs_.data(), order_pairs_.data(), pairs_.size() * sizeof(uint32_t)) != 0))
      colour(n, split);

    // Per-step constants of every constraint and dashpot, in colour order (masses, stiffness and
    // damping do not change within a step), from the cache when their inputs are bit-equal.
    if (std::bit_cast<uint64_t>(h) != cache_h_) {
      consts_.clear();
      cache_h_ = std::bit_cast<uint64_t>(h);
    }
    consts_.resize(order_.size());
    // Where every group starts in cons_ / damp_ (a count pass), so that each segment's slots can
    // be filled on its own: segment 2's here, segments 0 and 1 in their parts (fill_links).
    const Link* links = s.links.data();
    cons_.end.resize(colour_end_.size() - 1);
    damp_.end.resize(colour_end_.size() - 1);
    {
      size_t nc = 0, nd = 0;
      for (size_t g = 0; g + 1 < colour_end_.size(); ++g) {
        for (uint32_t r = colour_end_[g]; r < colour_end_[g + 1]; ++r) {
          const Link& l = links[active_[order_[r]]];
          nc += l.stiffness > 0 ? 1 : 0;
          nd += l.damping > 0 ? 1 : 0;
        }
        cons_.end[g] = static_cast<uint32_t>(nc);
        damp_.end[g] = static_cast<uint32_t>(nd);
      }
      cons_.resize(nc);
      damp_.resize(nd);
    }
    auto fill_links = [this, links, w, h, h2](int seg) {
      const size_t g0 = size_t(seg) * kGroups;
      size_t nc = group_begin(cons_, g0), nd = group_begin(damp_, g0);
      for (uint32_t r = colour_end_[g0]; r < colour_end_[g0 + kGroups]; ++r) {
        const Link& l = links[active_[order_[r]]];
        const double wa = w[l.a], wb = w[l.b];
        LinkConsts& lc = consts_[r];
        const uint64_t key[4] = {std::bit_cast<uint64_t>(l.stiffness), std::bit_cast<uint64_t>(l.damping),
                                 std::bit_cast<uint64_t>(wa), std::bit_cast<uint64_t>(wb)};
        if (!lc.valid || std::memcmp(key, lc.key, sizeof key) != 0) {
          std::memcpy(lc.key, key, sizeof key);
          lc.valid = true;
          const double wsum = wa + wb;
          if (l.stiffness > 0) {
            lc.at = 1.0 / (l.stiffness * h2);  // tilde alpha = compliance / h^2
            lc.inv_den = 1.0 / (wsum + lc.at);
          }
          if (l.damping > 0) {
            const double ch = l.damping * h;
            lc.fac = ch / (1.0 + ch * wsum);
          }
        }
        if (l.stiffness > 0) {
          cons_.a[nc] = l.a;
          cons_.b[nc] = l.b;
          cons_.wa[nc] = wa;
          cons_.wb[nc] = wb;
          cons_.rest[nc] = l.rest;
          cons_.at[nc] = lc.at;
          cons_.inv_den[nc] = lc.inv_den;
          ++nc;
        }
        if (l.damping > 0) {
          damp_.a[nd] = l.a;
          damp_.b[nd] = l.b;
          damp_.wa[nd] = wa;
          damp_.wb[nd] = wb;
          damp_.fac[nd] = lc.fac;
          ++nd;
        }
      }
    };
    fill_links(2);
    for (auto& v : anchors_) v.clear();
    for (const AnchorSpring& a : s.anchors) {
      const double wp = w[a.particle];
      if (wp == 0) continue;
      Anchor c;
      c.p = a.particle;
      c.w = wp;
      c.target = anchor_target(s, a);
      c.target_v = anchor_target_velocity(s, a);
      if (a.stiffness > 0) {
        c.at = 1.0 / (a.stiffness * h2);
        c.inv_den = 1.0 / (wp + c.at);
      }
      if (a.damping > 0) {
        const double ch = a.damping * h;
        c.fac = ch / (1.0 + ch * wp);
      }
      anchors_[part(c.p)].push_back(c);
    }
    x_prev_.resize(n);
    const bool multipliers = iterations_ > 1;
    if (multipliers) lambda_.resize(cons_.size());
    for (int p = 0; p < 2; ++p) lambda_anchor_[p].resize(anchors_[p].size());

    Vec3* x = s.x.data();
    Vec3* v = s.v.data();
    Vec3* xp = x_prev_.data();
    const Vec3 gh = sc.gravity * h;
    const double inv_h = 1.0 / h;

    // Segment g's position pass: its links (colour order), its anchors (part g; array order), its
    // stencils (array order). One Gauss-Seidel sweep in the order segment 0, 1, 2: segments 0 and 1
    // touch disjoint particles (parts 0 and 1), so they may run side by side.
    auto project_segment = [&](int g) {
      if (multipliers)
        for (size_t k = group_begin(cons_, g * kGroups); k < cons_.end[g * kGroups + kColours]; ++k)
          project_lambda(k, x);
      else
        project_sweep(&x->x, g);
      if (g < 2) {
        std::vector<Anchor>& an = anchors_[g];
        std::vector<Vec3>& la = lambda_anchor_[g];
        for (size_t k = 0; k < an.size(); ++k) {
          const Anchor& a = an[k];
          if (!(a.at > 0)) continue;
          const Vec3 dl = (a.target - x[a.p] - la[k] * a.at) * a.inv_den;
          la[k] += dl;
          x[a.p] += dl * a.w;
        }
      }
      project_stencils(stencils_[g].data(), stencils_[g].data() + stencils_[g].size(), x, x0_.data(), w);
    };
    // Segment g's velocity pass: link dashpots (colour order), stencil dashpots, anchor dashpots.
    auto damp_segment = [&](int g) {
      damp_sweep(&x->x, &v->x, g);
      damp_stencils(stencils_[g].data(), stencils_[g].data() + stencils_[g].size(), x, x0_.data(), v, w);
      if (g < 2)
        for (const Anchor& a : anchors_[g]) {
          if (!(a.fac > 0)) continue;
          v[a.p] += (v[a.p] - a.target_v) * (-a.fac * a.w);
        }
    };

    // One substep of part p (segments 0 and 1) up to the cross segment's position pass (pass 0) or
    // from the velocities on (pass 1); the cross segment runs on the caller between them.
    auto predict_project = [&](int p, int it) {
      if (it == 0) {
        predict(range[p], range[p + 1], x, v, xp, w, gh, h);
        if (multipliers) std::fill(lambda_.begin() + group_begin(cons_, p * kGroups),
                                   lambda_.begin() + cons_.end[p * kGroups + kColours], 0.0);
        std::fill(lambda_anchor_[p].begin(), lambda_anchor_[p].end(), Vec3{});
      }
      project_segment(p);
    };
    auto velocities_damp = [&](int p) {
      velocities(range[p], range[p + 1], x, v, xp, w, table_z, inv_h);
      damp_segment(p);
    };
    const size_t cross_links = cons_.end.back() - group_begin(cons_, 2 * kGroups) + damp_.end.back() -
                               group_begin(damp_, 2 * kGroups);
    if (cross_links == 0 && stencils_[2].empty()) {
      // Nothing couples the parts: each runs all its substeps in one fork (the same operations in
      // the same order as the loop below, whose cross passes would be empty).
      par.run([&](int p) {
        fill_links(p);
        for (int sub = 0; sub < substeps_; ++sub) {
          for (int it = 0; it < iterations_; ++it) predict_project(p, it);
          velocities_damp(p);
        }
      });
    } else {
      for (int sub = 0; sub < substeps_; ++sub) {
        if (multipliers) std::fill(lambda_.begin() + group_begin(cons_, 2 * kGroups), lambda_.end(), 0.0);
        for (int it = 0; it < iterations_; ++it) {
          par.run([&](int p) {
            if (sub == 0 && it == 0) fill_links(p);
            predict_project(p, it);
          });
          project_segment(2);
        }
        par.run(velocities_damp);
        damp_segment(2);
      }
    }
    if (stats) {
      stats->iterations = substeps_ * iterations_;
      stats->residual = 0;
      stats->threads = par.threads();
    }
  }

 private:
  // A force-term stencil as a compliant constraint (see advance).
  struct StencilC {
    const Stencil* st = nullptr;
    bool contact = false;  // inequality (C >= 0) rather than equality
    double gw2 = 0;        // sum_i w_i |g_i|^2
    double at = 0;         // tilde alpha = 1 / (k h^2); 0: no position constraint
    double fac = 0;        // dashpot: c h / (1 + c h gw2); 0: none
  };
  // Particles [b, e): x_prev = x, v += h g, x += h v (free particles; pinned: v = 0).
  static void predict(size_t b, size_t e, Vec3* x, Vec3* v, Vec3* xp, const double* w, Vec3 gh, double h) {
    for (size_t i = b; i < e; ++i) {
      xp[i] = x[i];
      if (w[i] == 0) { v[i] = {}; continue; }
      v[i] += gh;
      x[i] += v[i] * h;
    }
  }
  // Particles [b, e): the table (z >= table_z, sticking), then v = (x - x_prev) / h.
  static void velocities(size_t b, size_t e, Vec3* x, Vec3* v, const Vec3* xp, const double* w,
                         const double* table_z, double inv_h) {
    if (table_z)
      for (size_t i = b; i < e; ++i)
        if (w[i] > 0 && x[i].z < table_z[i]) {
          x[i].z = table_z[i];
          x[i].x = xp[i].x;
          x[i].y = xp[i].y;
        }
    for (size_t i = b; i < e; ++i) v[i] = w[i] == 0 ? Vec3{} : (x[i] - xp[i]) * inv_h;
  }

  // The linearised constraint value at x: phi + sum_i g_i . (x_i - x0_i), in the stencil's order.
  static XPBD_INLINE double stencil_value(const StencilC& c, const Vec3* x, const Vec3* x0) {
    const Stencil& st = *c.st;
    double C = st.phi;
    for (int i = 0; i < st.n; ++i) {
      const uint32_t p = st.p[i];
      C += dot(st.g[i], x[p] - x0[p]);
    }
    return C;
  }
  // The position pass over stencils [b, e) in their order.
  static void project_stencils(const StencilC* b, const StencilC* e, Vec3* x, const Vec3* x0, const double* w) {
    for (const StencilC* c = b; c != e; ++c) {
      if (!(c->at > 0)) continue;
      const double C = stencil_value(*c, x, x0);
      if (c->contact && !(C < 0)) continue;
      const double dl = -C / (c->gw2 + c->at);
      const Stencil& st = *c->st;
      for (int i = 0; i < st.n; ++i) {
        const uint32_t p = st.p[i];
        x[p] += st.g[i] * (dl * w[p]);
      }
    }
  }
  // The dashpot pass over stencils [b, e) in their order.
  static void damp_stencils(const StencilC* b, const StencilC* e, const Vec3* x, const Vec3* x0, Vec3* v,
                            const double* w) {
    for (const StencilC* c = b; c != e; ++c) {
      if (!(c->fac > 0)) continue;
      if (c->contact && !(stencil_value(*c, x, x0) < 0)) continue;
      const Stencil& st = *c->st;
      double rate = 0;
      for (int i = 0; i < st.n; ++i) rate += dot(st.g[i], v[st.p[i]]);
      const double j = -c->fac * rate;
      for (int i = 0; i < st.n; ++i) {
        const uint32_t p = st.p[i];
        v[p] += st.g[i] * (j * w[p]);
      }
    }
  }
  std::vector<StencilC> stencils_[3];  // scratch: this step's stencils by segment (pointers into the step's terms)
  std::vector<Vec3> x0_;            // scratch: positions at the step's start
  struct Anchor {
    uint32_t p = 0;
    double w = 0;
    Vec3 target, target_v;
    double at = 0, inv_den = 0;  // at = 0: no stiffness
    double fac = 0;              // fac = c h / (1 + c h w); 0: no damping
  };

  // Constraint k with its multiplier (several iterations per substep).
  void project_lambda(size_t k, Vec3* x) {
    Vec3& xa = x[cons_.a[k]];
    Vec3& xb = x[cons_.b[k]];
    const Vec3 d = xb - xa;
    const double len2 = dot(d, d);
    if (!(len2 > 0)) return;  // coincident: no direction (as in forces.cpp)
    const double len = std::sqrt(len2);
    const double inv_len = 1.0 / len;
    const double dl = (-(len - cons_.rest[k]) - cons_.at[k] * lambda_[k]) * cons_.inv_den[k];
    lambda_[k] += dl;
    const double q = dl * inv_len;  // the correction is along n = d / len
    xa -= d * (cons_.wa[k] * q);
    xb += d * (cons_.wb[k] * q);
  }

  // Constraint k, multiplier 0 (one iteration per substep): the reference arithmetic of the pairs.
  static XPBD_INLINE void project_one(const LinkView& L, size_t k, double* xd) {
    Vec3& xa = *reinterpret_cast<Vec3*>(xd + 3 * size_t{L.a[k]});
    Vec3& xb = *reinterpret_cast<Vec3*>(xd + 3 * size_t{L.b[k]});
    const Vec3 d = xb - xa;
    const double len2 = dot(d, d);
    if (!(len2 > 0)) return;
    const double len = std::sqrt(len2);
    const double inv_len = 1.0 / len;
    const double dl = -(len - L.rest[k]) * L.inv_den[k];
    const double q = dl * inv_len;
    xa -= d * (L.wa[k] * q);
    xb += d * (L.wb[k] * q);
  }

  // Constraints k and k + 1 of one colour (no shared particle), one per lane.
  static XPBD_INLINE void project_two(const LinkView& L, size_t k, double* xd) {
    double* pa0 = xd + 3 * size_t{L.a[k]};
    double* pa1 = xd + 3 * size_t{L.a[k + 1]};
    double* pb0 = xd + 3 * size_t{L.b[k]};
    double* pb1 = xd + 3 * size_t{L.b[k + 1]};
    const F2x3 a = gather3(pa0, pa1), b = gather3(pb0, pb1);
    const F2x3 d{b.x - a.x, b.y - a.y, b.z - a.z};
    const F2 len2 = (d.x * d.x + d.y * d.y) + d.z * d.z;
    if (!simd::both_positive(len2)) {  // a zero-length link: one by one
      project_one(L, k, xd);
      project_one(L, k + 1, xd);
      return;
    }
    const F2 len = simd::sqrt(len2);
    const F2 inv_len = simd::splat(1.0) / len;
    const F2 dl = -(len - simd::load(&L.rest[k])) * simd::load(&L.inv_den[k]);
    const F2 q = dl * inv_len;
    move_apart(pa0, pa1, pb0, pb1, a, b, d, simd::load(&L.wa[k]) * q, simd::load(&L.wb[k]) * q);
  }

  static size_t group_begin(const LinkSoA& s, size_t g) { return g == 0 ? 0 : s.end[g - 1]; }

  // Segment seg's links (groups seg * kGroups ...), colour by colour.
  void project_sweep(double* xd, int seg) const {
    const LinkView cv(cons_);
    const size_t g0 = size_t(seg) * kGroups;
    size_t k = group_begin(cons_, g0);
    for (size_t g = g0; g < g0 + kGroups; ++g) {
      const size_t e = cons_.end[g];
      if (g != g0 + kColours)  // a colour (the last group, uncoloured, runs one by one)
        for (; k + 1 < e; k += 2) project_two(cv, k, xd);
      for (; k < e; ++k) project_one(cv, k, xd);
    }
  }

  // Dashpot k: j n with j = -c h (v_rel . n) / (1 + c h w_sum), written with d = l n to avoid the
  // square root: j n = d * (-fac (v_rel . d) / l^2).
  static XPBD_INLINE void damp_one(const LinkView& L, size_t k, const double* xd, double* vd) {
    const Vec3& xa = *reinterpret_cast<const Vec3*>(xd + 3 * size_t{L.a[k]});
    const Vec3& xb = *reinterpret_cast<const Vec3*>(xd + 3 * size_t{L.b[k]});
    Vec3& va = *reinterpret_cast<Vec3*>(vd + 3 * size_t{L.a[k]});
    Vec3& vb = *reinterpret_cast<Vec3*>(vd + 3 * size_t{L.b[k]});
    const Vec3 d = xb - xa;
    const double len2 = dot(d, d);
    if (!(len2 > 0)) return;
    const double q = -L.fac[k] * dot(vb - va, d) / len2;
    va -= d * (L.wa[k] * q);
    vb += d * (L.wb[k] * q);
  }

  static XPBD_INLINE void damp_two(const LinkView& L, size_t k, const double* xd, double* vd) {
    const size_t ia0 = 3 * size_t{L.a[k]}, ia1 = 3 * size_t{L.a[k + 1]};
    const size_t ib0 = 3 * size_t{L.b[k]}, ib1 = 3 * size_t{L.b[k + 1]};
    const F2x3 xa = gather3(xd + ia0, xd + ia1), xb = gather3(xd + ib0, xd + ib1);
    const F2x3 d{xb.x - xa.x, xb.y - xa.y, xb.z - xa.z};
    const F2 len2 = (d.x * d.x + d.y * d.y) + d.z * d.z;
    if (!simd::both_positive(len2)) {
      damp_one(L, k, xd, vd);
      damp_one(L, k + 1, xd, vd);
      return;
    }
    double* pa0 = vd + ia0;
    double* pa1 = vd + ia1;
    double* pb0 = vd + ib0;
    double* pb1 = vd + ib1;
    const F2x3 a = gather3(pa0, pa1), b = gather3(pb0, pb1);
    const F2 rv = ((b.x - a.x) * d.x + (b.y - a.y) * d.y) + (b.z - a.z) * d.z;
    const F2 q = (-simd::load(&L.fac[k]) * rv) / len2;
    move_apart(pa0, pa1, pb0, pb1, a, b, d, simd::load(&L.wa[k]) * q, simd::load(&L.wb[k]) * q);
  }

  void damp_sweep(const double* xd, double* vd, int seg) const {
    const LinkView dv(damp_);
    const size_t g0 = size_t(seg) * kGroups;
    size_t k = group_begin(damp_, g0);
    for (size_t g = g0; g < g0 + kGroups; ++g) {
      const size_t e = damp_.end[g];
      if (g != g0 + kColours)
        for (; k + 1 < e; k += 2) damp_two(dv, k, xd, vd);
      for (; k < e; ++k) damp_one(dv, k, xd, vd);
    }
  }

  // The active links (pairs_) by segment (0: both ends in part 0, 1: both in part 1, 2: across),
  // greedily coloured in array order within each segment; order_ = indices into active_: segment
  // 0's colour 0 first, array order within a colour, its uncoloured rest last, then segment 1's,
  // then segment 2's (group seg * kGroups + colour).
  void colour(size_t n, uint32_t split) {
    const size_t m = active_.size();
    mask_.assign(3 * n, 0);
    colour_of_.resize(m);
    uint32_t count[3 * kGroups] = {};
    for (size_t k = 0; k < m; ++k) {
      const uint32_t a = pairs_[2 * k], b = pairs_[2 * k + 1];
      const int seg = (a < split) == (b < split) ? (a < split ? 0 : 1) : 2;
      uint64_t* mask = mask_.data() + seg * n;
      const uint64_t used = mask[a] | mask[b];
      int c = kColours;
      if (used != ~uint64_t{0}) {
        c = 0;
        while (used & (uint64_t{1} << c)) ++c;
        mask[a] |= uint64_t{1} << c;
        mask[b] |= uint64_t{1} << c;
      }
      colour_of_[k] = static_cast<uint8_t>(seg * kGroups + c);
      ++count[seg * kGroups + c];
    }
    uint32_t start[3 * kGroups];
    uint32_t acc = 0;
    colour_end_.assign(1, 0);
    for (int c = 0; c < 3 * kGroups; ++c) {
      start[c] = acc;
      acc += count[c];
      colour_end_.push_back(acc);
    }
    order_.resize(m);
    for (size_t k = 0; k < m; ++k) order_[start[colour_of_[k]]++] = static_cast<uint32_t>(k);
    order_pairs_ = pairs_;
    order_n_ = n;
    order_split_ = split;
    consts_.clear();
  }

  int substeps_, iterations_;
  // Scratch, not state. The colour order and the per-link constants are caches of pure functions of
  // the state (recomputed whenever their inputs differ); the multipliers are reset every substep.
  std::vector<uint32_t> pairs_, active_;  // this step's active links: (a, b) pairs and link indices
  std::vector<uint32_t> order_pairs_;     // the pairs the order was computed for
  size_t order_n_ = 0;
  uint32_t order_split_ = 0;
  std::vector<uint32_t> order_;           // colour order, indices into active_
  std::vector<uint32_t> colour_end_;      // colour c is order_[colour_end_[c] .. colour_end_[c + 1])
  std::vector<uint64_t> mask_;
  std::vector<uint8_t> colour_of_;
  struct LinkConsts {                     // per entry of order_
    bool valid = false;
    uint64_t key[4] = {};                 // bits of stiffness, damping, w_a, w_b
    double at = 0, inv_den = 0, fac = 0;
  };
  std::vector<LinkConsts> consts_;
  uint64_t cache_h_ = 0;                  // bits of the h the constants were computed for
  LinkSoA cons_, damp_;
  std::vector<Anchor> anchors_[2];  // by part
  std::vector<Vec3> x_prev_;
  std::vector<double> lambda_;
  std::vector<Vec3> lambda_anchor_[2];
  int requested_threads_;
  std::unique_ptr<Parallel> par_;  // worker thread (not state: the bits do not depend on it)
};

static_assert(sizeof(Vec3) == 3 * sizeof(double), "positions are read as a flat array of doubles");

}  // namespace

std::unique_ptr<Integrator> make_xpbd(const IntegratorParams& p) { return std::make_unique<Xpbd>(p); }

}  // namespace sim
