// XPBD (Macklin, Mueller & Chentanez 2016) with small steps (Macklin et al. 2019): each dt is split
// into `substeps` substeps of h = dt / substeps; per substep
//   1. x_prev = x; predict v += h g, x = x + h v (free particles only; gravity is the only external
//      force, everything else is a constraint);
//   2. `iterations` Gauss-Seidel sweeps, the links in array order and then the anchors in array
//      order, with the Lagrange multipliers reset to 0 at the start of each substep:
//        link (a, b): C = |x_b - x_a| - L0, grad_b C = n = -grad_a C, compliance alpha = 1 / k,
//          tilde alpha = alpha / h^2,  dlambda = (-C - tilde alpha lambda) / (w_a + w_b + tilde alpha);
//        anchor: the zero-rest-length spring is the vector constraint C = x - p_tool (three
//          components, grad C = I, no direction singularity at zero length), compliance 1 / k;
//   3. v = (x - x_prev) / h;
//   4. damping, one velocity pass in the same order: every link and anchor with damping c applies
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
#include <cmath>
#include <vector>

#include "sim/forces.hpp"
#include "sim/integrator.hpp"

namespace sim {

namespace {

class Xpbd final : public Integrator {
 public:
  explicit Xpbd(const IntegratorParams& p)
      : substeps_(p.substeps < 1 ? 1 : p.substeps), iterations_(p.iterations < 1 ? 1 : p.iterations) {}

  void advance(const Scene& sc, State& s, IntegratorStats* stats) override {
    const size_t n = s.x.size();
    const double h = sc.dt / substeps_;
    const double h2 = h * h;
    const std::vector<double>& w = s.inv_mass;

    // Per-step constants of every active constraint and dashpot, in array order (masses, stiffness
    // and damping do not change within a step).
    cons_.clear();
    damp_.clear();
    for (const Link& l : s.links) {
      if (!l.alive || l.a == l.b) continue;
      const double wa = w[l.a], wb = w[l.b];
      const double wsum = wa + wb;
      if (wsum == 0) continue;
      if (l.stiffness > 0) {
        const double at = 1.0 / (l.stiffness * h2);  // tilde alpha = compliance / h^2
        cons_.push_back({l.a, l.b, wa, wb, l.rest, at, 1.0 / (wsum + at)});
      }
      if (l.damping > 0) {
        const double ch = l.damping * h;
        damp_.push_back({l.a, l.b, wa, wb, ch / (1.0 + ch * wsum)});
      }
    }
    anchors_.clear();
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
      anchors_.push_back(c);
    }
    x_prev_.resize(n);
    lambda_.resize(cons_.size());
    lambda_anchor_.resize(anchors_.size());

    for (int sub = 0; sub < substeps_; ++sub) {
      for (size_t i = 0; i < n; ++i) {
        x_prev_[i] = s.x[i];
        if (w[i] == 0) { s.v[i] = {}; continue; }
        s.v[i] += sc.gravity * h;
        s.x[i] += s.v[i] * h;
      }
      std::fill(lambda_.begin(), lambda_.end(), 0.0);
      std::fill(lambda_anchor_.begin(), lambda_anchor_.end(), Vec3{});

      for (int it = 0; it < iterations_; ++it) {
        for (size_t k = 0; k < cons_.size(); ++k) {
          const Cons& c = cons_[k];
          const Vec3 d = s.x[c.b] - s.x[c.a];
          const double len2 = dot(d, d);
          if (!(len2 > 0)) continue;  // coincident: no direction (as in forces.cpp)
          const double len = std::sqrt(len2);
          const double inv_len = 1.0 / len;  // in parallel with dl: shortens the Gauss-Seidel chain
          const double dl = (-(len - c.rest) - c.at * lambda_[k]) * c.inv_den;
          lambda_[k] += dl;
          const double q = dl * inv_len;  // the correction is along n = d / len
          s.x[c.a] -= d * (c.wa * q);
          s.x[c.b] += d * (c.wb * q);
        }
        for (size_t k = 0; k < anchors_.size(); ++k) {
          const Anchor& a = anchors_[k];
          if (!(a.at > 0)) continue;
          const Vec3 dl = (a.target - s.x[a.p] - lambda_anchor_[k] * a.at) * a.inv_den;
          lambda_anchor_[k] += dl;
          s.x[a.p] += dl * a.w;
        }
      }

      const double inv_h = 1.0 / h;
      for (size_t i = 0; i < n; ++i) s.v[i] = w[i] == 0 ? Vec3{} : (s.x[i] - x_prev_[i]) * inv_h;

      // Dashpots: j n with j = -c h (v_rel . n) / (1 + c h w_sum), written with d = l n to avoid
      // the square root: j n = d * (-fac (v_rel . d) / l^2).
      for (const Damp& c : damp_) {
        const Vec3 d = s.x[c.b] - s.x[c.a];
        const double len2 = dot(d, d);
        if (!(len2 > 0)) continue;
        const double q = -c.fac * dot(s.v[c.b] - s.v[c.a], d) / len2;
        s.v[c.a] -= d * (c.wa * q);
        s.v[c.b] += d * (c.wb * q);
      }
      for (const Anchor& a : anchors_) {
        if (!(a.fac > 0)) continue;
        s.v[a.p] += (s.v[a.p] - a.target_v) * (-a.fac * a.w);
      }
    }
    if (stats) {
      stats->iterations = substeps_ * iterations_;
      stats->residual = 0;
    }
  }

 private:
  struct Cons {
    uint32_t a, b;
    double wa, wb, rest, at, inv_den;  // at = 1 / (k h^2), inv_den = 1 / (wa + wb + at)
  };
  struct Damp {
    uint32_t a, b;
    double wa, wb, fac;  // fac = c h / (1 + c h (wa + wb))
  };
  struct Anchor {
    uint32_t p = 0;
    double w = 0;
    Vec3 target, target_v;
    double at = 0, inv_den = 0;  // at = 0: no stiffness
    double fac = 0;              // fac = c h / (1 + c h w); 0: no damping
  };
  int substeps_, iterations_;
  // Scratch (not state: rebuilt every step; the multipliers are reset every substep).
  std::vector<Cons> cons_;
  std::vector<Damp> damp_;
  std::vector<Anchor> anchors_;
  std::vector<Vec3> x_prev_;
  std::vector<double> lambda_;
  std::vector<Vec3> lambda_anchor_;
};

}  // namespace

std::unique_ptr<Integrator> make_xpbd(const IntegratorParams& p) { return std::make_unique<Xpbd>(p); }

}  // namespace sim
