// Linearised backward Euler (Baraff & Witkin 1998): one Newton step of
//   M dv = dt f(x0 + dt (v0 + dv), v0 + dv)
// linearised about (x0, v0):
//   (M - dt D - dt^2 K) dv = dt (f0 + dt K v0),   K = df/dx, D = df/dv,
// then v1 = v0 + dv, x1 = x0 + dt v1.
//
// Per link (a, b), d = x_b - x_a, l = |d|, n = d / l, force on a f_a = (k (l - L0) + c (v_b - v_a).n) n:
//   df_a/dx_b = S = k [ n n^T + g (I - n n^T) ],  g = 1 - L0 / l  (K_aa = K_bb = -S, K_ab = K_ba = S)
//   df_a/dv_b = c n n^T                            (D_aa = D_bb = -c n n^T, D_ab = D_ba = c n n^T)
// The x-dependence of the damping force (through n) is left out, as in Baraff & Witkin. For a
// compressed link (l < L0) g is negative and -dt^2 K can make the system indefinite; g is clamped to
// >= 0 (Choi & Ko 2002), which keeps every link block B = dt^2 S + dt c n n^T positive semi-definite,
// so the system matrix is M + (PSD terms) and stays symmetric positive definite. Anchors
// (zero-rest-length springs to a tool point) add (dt^2 k + dt c) I to their particle's diagonal
// block; the tool point is held at its current (end-of-step) pose during the step.
//
// Pinned particles (inv_mass 0): their rows and columns are replaced by the identity with a zero
// right-hand side (a link to a pinned particle only adds B to its free end's diagonal block), so
// their dv is exactly 0; their velocity is set to 0 as in symplectic Euler.
//
// Assembly. The links that act and their |d|^2, then |d| and 1 / |d| of all of them (two at a time),
// then one pass that writes each link's block and its whole right-hand-side share (the force is not
// computed separately): with beta = dt^2 k g and ab = dt^2 k + dt c - beta
// (B = beta I + ab n n^T), dt f_a + dt^2 S (v_b - v_a) = beta dv + n (dt k (l - L0) + ab n.dv),
// dv = v_b - v_a. (sim/forces.cpp's accumulate_forces is the same force model; the symplectic
// integrator uses it.) Gravity and the anchors are added per particle.
//
// Storage and solve. The system matrix is A = blockdiag(D_i) + sum over links between two free
// particles of the link's block B placed at (a,a), (b,b) and -B at (a,b), (b,a). D_i holds M,
// anchors and links to pinned particles. A is applied matrix-free from these blocks:
//   y_i = D_i p_i,  then per coupled link: y_a += B (p_a - p_b), y_b -= B (p_a - p_b),
// (6 values per link instead of the 36 of a sparse matrix, half the multiplications, and no sparsity
// pattern to keep in step with the topology: split, join, dead links), and the same pass gives
// p.Ap = sum_i p_i.D_i p_i + sum_links d.B d, d = p_a - p_b.
//
// Conjugate gradient with the Jacobi preconditioner (exact diagonal of A; 1 where it is 0), warm
// started from State::warm_dv, written here rather than Eigen::ConjugateGradient: the algorithm and
// its stopping rule are Eigen's (stop when |r|^2 < max(tol^2 max(|b|^2, |dt M g|^2), DBL_MIN): Eigen's with a floor at the step's gravity impulse; at most max iterations;
// IntegratorStats::iterations counts as Eigen does), but the passes are fused (the product with the
// direction update and p.Ap; the x and r update with |r|^2, the preconditioner and r.z) and every
// reduction has four independent accumulators combined in a fixed order written out in code (Eigen
// with EIGEN_DONT_VECTORIZE has one serial add chain per dot product), so the bits do not depend on
// the compiler. The default scene settles at ~3.5 iterations per step, so the per-iteration and
// per-step passes, not the iteration count, dominate. Links come in runs of equal first particle
// (sim/grid.cpp), so the assembly and the product keep that particle's sums in registers over a run
// (same order of additions as one link at a time), and (x, y) of a block row go through one SSE2
// register (x86-64 baseline; lane by lane the same IEEE operations as the scalar code kept under
// STAPLESIM_SCALAR, which gives the same bits).
// Measured on the 60 s expert session (sessions/expert.trajectory.json, thread CPU time per whole
// World::step, 2 shared cores under load, alternating runs, minimum of the runs): Eigen's CG on the
// matrix-free operator with a separate force pass 332-374 us per step; this CG and assembly (with the
// tool-contact broadphase and the stability fast path in their files) ~140-150 us. Eigen's CG alone
// took 17 % of the old step and its product 20 %; that measured difference is why the library is not
// used here.
// Determinism: fixed summation order everywhere. The solution is stored back in State::warm_dv (part
// of the state and the hash). The integrator keeps no other state: a fresh one (checkpoint restore)
// gives the same bits as one that has been running.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <vector>
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
#include <emmintrin.h>
#endif

#include "sim/forces.hpp"
#include "sim/integrator.hpp"

namespace sim {

namespace {

// Symmetric 3 x 3 block: xx, yy, zz, xy, xz, yz.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
};

// The block B of a link between two free particles, laid out for the SSE2 product as the columns
// (xx, xy), (xy, yy), (xz, yz) and zz (one cache line).
struct alignas(64) CoupledLink {
  double xx, xy;
  double xy1, yy;  // xy1 == xy
  double xz, yz;
  double zz;
  uint32_t a, b;
};

// A particle's diagonal block D_i in the same layout.
struct alignas(64) DiagBlock {
  double xx, xy;
  double xy1, yy;  // xy1 == xy
  double xz, yz;
  double zz;
};

// Four accumulators, combined in a fixed order.
struct Sum4 {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  double total() const { return (s0 + s1) + (s2 + s3); }
};

class ImplicitEuler final : public Integrator {
 public:
  explicit ImplicitEuler(const IntegratorParams& p) : tol_(p.cg_tolerance), max_it_(p.cg_max_iterations) {}

  void advance(const Scene& sc, State& s, IntegratorStats* stats, const ForceTerms* terms) override {
    const size_t n = s.x.size();
    const size_t dim = 3 * n;
    const double dt = sc.dt;
    const double dt2 = dt * dt;
    compensate_ = sc.damping_model == DampingModel::CompensateNumerical;
    dt_ = dt;
    if (s.warm_dv.size() != n) s.warm_dv.assign(n, Vec3{});
    diag_.resize(n);
    b_.resize(dim);
    main_diag_.resize(dim);
    inv_diag_.resize(dim);
    x_.resize(dim);
    r_.resize(dim);
    p_.resize(dim);
    q_.resize(dim);
    coupled_.resize(s.links.size());

    // Particles: D_i = M (free) or I (pinned); rhs dt m g (free) or 0 (pinned); main_diag_ collects
    // the coupled links' share of the diagonal.
    const Vec3 g = sc.gravity;
    for (size_t i = 0; i < n; ++i) {
      const bool freep = s.inv_mass[i] > 0;
      if (!freep) s.v[i] = {};
      const double m = freep ? s.mass[i] : 1.0;
      diag_[i] = Sym3{m, m, m, 0, 0, 0};
      const Vec3 bi = freep ? (g * m) * dt : Vec3{};
      b_[3 * i] = bi.x;
      b_[3 * i + 1] = bi.y;
      b_[3 * i + 2] = bi.z;
      main_diag_[3 * i] = 0;
      main_diag_[3 * i + 1] = 0;
      main_diag_[3 * i + 2] = 0;
    }

    // Links: force and Jacobian together (file comment). First the links that act, with |d|^2;
    // then |d| and 1 / |d| of all of them (two at a time: sqrt and division are the long-latency
    // part); then the blocks and the right-hand side, in runs of equal a (as in product()).
    const Vec3* X = s.x.data();
    const Vec3* V = s.v.data();
    const double* im = s.inv_mass.data();
    const Link* links = s.links.data();
    sel_.resize(s.links.size());
    len_.resize(s.links.size() + 1);
    inv_len_.resize(s.links.size() + 1);
    size_t ns = 0;
    for (uint32_t li = 0; li < s.links.size(); ++li) {
      const Link& l = links[li];
      if (!l.alive || l.a == l.b) continue;  // a self-link has no direction and no force
      if (!(im[l.a] > 0) && !(im[l.b] > 0)) continue;
      sel_[ns] = li;
      len_[ns] = norm2(X[l.b] - X[l.a]);
      ++ns;
    }
    {
      size_t m = 0;
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
      const __m128d one = _mm_set1_pd(1.0);
      for (; m + 2 <= ns; m += 2) {
        const __m128d l2 = _mm_sqrt_pd(_mm_loadu_pd(&len_[m]));
        _mm_storeu_pd(&len_[m], l2);
        _mm_storeu_pd(&inv_len_[m], _mm_div_pd(one, l2));
      }
#endif
      for (; m < ns; ++m) {
        len_[m] = std::sqrt(len_[m]);
        inv_len_[m] = 1.0 / len_[m];
      }
    }
    size_t nc = 0;
    size_t m = 0;
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
    while (m < ns) {
      // (x, y) in one register: lane by lane the same operations, so the same bits, as the scalar
      // code below.
      const uint32_t a = links[sel_[m]].a;
      const bool fa = im[a] > 0;
      __m128d baxy = _mm_loadu_pd(&b_[3 * a]);
      double baz = b_[3 * a + 2];
      __m128d daxy = _mm_loadu_pd(&main_diag_[3 * a]);
      double daz = main_diag_[3 * a + 2];
      const __m128d xaxy = _mm_loadu_pd(&X[a].x), vaxy = _mm_loadu_pd(&V[a].x);
      const double xaz = X[a].z, vaz = V[a].z;
      auto hi = [](__m128d v) { return _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)); };
      do {
        const Link& l = links[sel_[m]];
        const double len = len_[m], inv_len = inv_len_[m];
        ++m;
        if (!(len > 0)) continue;  // coincident particles: no direction, no force, no Jacobian
        const bool fb = im[l.b] > 0;
        const __m128d uxy = _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(&X[l.b].x), xaxy), _mm_set1_pd(inv_len));
        const double uz = (X[l.b].z - xaz) * inv_len;
        const double uy = hi(uxy);
        const double gc = std::max(0.0, 1.0 - l.rest * inv_len);
        const double ks = dt2 * l.stiffness;
        const double beta = ks * gc;
        const double ab = (ks + dt * damping_of(l.stiffness, l.damping)) - beta;
        const __m128d wxy = _mm_mul_pd(_mm_set1_pd(ab), uxy);                // (ab ux, ab uy)
        const __m128d t0 = _mm_mul_pd(_mm_unpacklo_pd(wxy, wxy), uxy);       // (ab ux ux, ab ux uy)
        const __m128d c0 = _mm_add_sd(t0, _mm_set_sd(beta));                  // (xx, xy)
        const double bxy = hi(t0);
        const double byy = beta + hi(wxy) * uy;
        const __m128d c1 = _mm_set_pd(byy, bxy);                              // (xy, yy)
        const __m128d c2 = _mm_mul_pd(wxy, _mm_set1_pd(uz));                  // (xz, yz)
        const double bzz = beta + (ab * uz) * uz;
        const __m128d dvxy = _mm_sub_pd(_mm_loadu_pd(&V[l.b].x), vaxy);
        const double dvz = V[l.b].z - vaz;
        const __m128d tt = _mm_mul_pd(uxy, dvxy);
        const double udv = (_mm_cvtsd_f64(tt) + hi(tt)) + uz * dvz;
        const double sl = dt * l.stiffness * (len - l.rest) + ab * udv;
        const __m128d rxy = _mm_add_pd(_mm_mul_pd(dvxy, _mm_set1_pd(beta)), _mm_mul_pd(uxy, _mm_set1_pd(sl)));
        const double rz = dvz * beta + uz * sl;
        if (fa) {
          baxy = _mm_add_pd(baxy, rxy);
          baz += rz;
        }
        if (fb) {
          double* bb = &b_[3 * l.b];
          _mm_storeu_pd(bb, _mm_sub_pd(_mm_loadu_pd(bb), rxy));
          bb[2] -= rz;
        }
        if (fa && fb) {
          CoupledLink& c = coupled_[nc++];
          _mm_store_pd(&c.xx, c0);
          _mm_store_pd(&c.xy1, c1);
          _mm_store_pd(&c.xz, c2);
          c.zz = bzz;
          c.a = a;
          c.b = l.b;
          const __m128d dxy = _mm_shuffle_pd(c0, c1, 2);  // (xx, yy)
          daxy = _mm_add_pd(daxy, dxy);
          daz += bzz;
          double* db = &main_diag_[3 * l.b];
          _mm_storeu_pd(db, _mm_add_pd(_mm_loadu_pd(db), dxy));
          db[2] += bzz;
        } else {  // one end pinned: B on the free end's diagonal block
          Sym3& D = diag_[fa ? a : l.b];
          D.xx += _mm_cvtsd_f64(c0); D.yy += byy; D.zz += bzz;
          D.xy += bxy; D.xz += _mm_cvtsd_f64(c2); D.yz += hi(c2);
        }
      } while (m < ns && links[sel_[m]].a == a);
      _mm_storeu_pd(&b_[3 * a], baxy);
      b_[3 * a + 2] = baz;
      _mm_storeu_pd(&main_diag_[3 * a], daxy);
      main_diag_[3 * a + 2] = daz;
    }
#else
    while (m < ns) {
      const uint32_t a = links[sel_[m]].a;
      const bool fa = im[a] > 0;
      double bax = b_[3 * a], bay = b_[3 * a + 1], baz = b_[3 * a + 2];
      double dax = main_diag_[3 * a], day = main_diag_[3 * a + 1], daz = main_diag_[3 * a + 2];
      do {
        const Link& l = links[sel_[m]];
        const double len = len_[m], inv_len = inv_len_[m];
        ++m;
        if (!(len > 0)) continue;  // coincident particles: no direction, no force, no Jacobian
        const bool fb = im[l.b] > 0;
        const Vec3 d = X[l.b] - X[a];
        const Vec3 u = d * inv_len;
        const double gc = std::max(0.0, 1.0 - l.rest * inv_len);
        const double ks = dt2 * l.stiffness;
        const double beta = ks * gc;
        const double ab = (ks + dt * damping_of(l.stiffness, l.damping)) - beta;
        const double bxx = beta + ab * u.x * u.x, byy = beta + ab * u.y * u.y, bzz = beta + ab * u.z * u.z;
        const double bxy = ab * u.x * u.y, bxz = ab * u.x * u.z, byz = ab * u.y * u.z;
        const Vec3 dv = V[l.b] - V[a];
        const Vec3 rhs = dv * beta + u * (dt * l.stiffness * (len - l.rest) + ab * dot(u, dv));
        if (fa) {
          bax += rhs.x; bay += rhs.y; baz += rhs.z;
        }
        if (fb) {
          double* bb = &b_[3 * l.b];
          bb[0] -= rhs.x; bb[1] -= rhs.y; bb[2] -= rhs.z;
        }
        if (fa && fb) {
          coupled_[nc++] = CoupledLink{bxx, bxy, bxy, byy, bxz, byz, bzz, a, l.b};
          dax += bxx; day += byy; daz += bzz;
          double* db = &main_diag_[3 * l.b];
          db[0] += bxx; db[1] += byy; db[2] += bzz;
        } else {  // one end pinned: B on the free end's diagonal block
          Sym3& D = diag_[fa ? a : l.b];
          D.xx += bxx; D.yy += byy; D.zz += bzz;
          D.xy += bxy; D.xz += bxz; D.yz += byz;
        }
      } while (m < ns && links[sel_[m]].a == a);
      b_[3 * a] = bax; b_[3 * a + 1] = bay; b_[3 * a + 2] = baz;
      main_diag_[3 * a] = dax; main_diag_[3 * a + 1] = day; main_diag_[3 * a + 2] = daz;
    }
#endif
    nc_ = nc;

    // Anchors: force dt (k (target - x) + c (target_v - v)), Jacobian (dt^2 k + dt c) I, rhs
    // += dt^2 (-k v0).
    for (const AnchorSpring& a : s.anchors) {
      const uint32_t p = a.particle;
      if (!(im[p] > 0)) continue;
      const Vec3 f = (anchor_target(s, a) - X[p]) * a.stiffness + (anchor_target_velocity(s, a) - V[p]) * a.damping;
      const double dd = dt2 * a.stiffness + dt * a.damping;
      diag_[p].xx += dd;
      diag_[p].yy += dd;
      diag_[p].zz += dd;
      const Vec3 add = f * dt - V[p] * (dt2 * a.stiffness);
      b_[3 * p] += add.x;
      b_[3 * p + 1] += add.y;
      b_[3 * p + 2] += add.z;
    }

    // Force terms (sim/force_terms.hpp): table penalties on the diagonal blocks; stencils as rank-1
    // blocks w g g^T, w = dt^2 k + dt c, with rhs -g (dt k phi + w g.v0) (K = -k g g^T, D = -c g g^T).
    // Entries of pinned particles are left out (their rows stay the identity).
    ns_ = 0;
    if (terms) {
      for (const TableTerm& t : terms->table) {
        const uint32_t p = t.p;
        if (!(im[p] > 0)) continue;
        diag_[p].zz += dt2 * t.k + dt * t.c;
        diag_[p].xx += dt * t.ct;
        diag_[p].yy += dt * t.ct;
        b_[3 * p] += dt * (-t.ct * V[p].x);
        b_[3 * p + 1] += dt * (-t.ct * V[p].y);
        b_[3 * p + 2] += dt * (t.k * t.depth - t.c * V[p].z) - dt2 * t.k * V[p].z;
      }
      stencil_.resize(terms->stencils.size());
      for (size_t k = 0; k < terms->stencils.size(); ++k) {
        const Stencil& st = terms->stencils[k];
        const bool tissue = k < terms->bending;  // hinges are tissue dashpots; contacts are not
        const double c = tissue ? damping_of(st.k, st.c) : st.c;
        StencilRow& row = stencil_[ns_];
        row.n = st.n;
        row.w = dt2 * st.k + dt * c;
        double rate = 0;
        bool any = false;
        for (int i = 0; i < st.n; ++i) {
          const uint32_t p = st.p[i];
          row.p[i] = p;
          const bool fr = im[p] > 0;
          any = any || fr;
          rate += dot(st.g[i], V[p]);
          row.g[3 * i] = fr ? st.g[i].x : 0.0;
          row.g[3 * i + 1] = fr ? st.g[i].y : 0.0;
          row.g[3 * i + 2] = fr ? st.g[i].z : 0.0;
        }
        if (!any) continue;
        const double coef = -(dt * st.k * st.phi + row.w * rate);
        for (int i = 0; i < st.n; ++i) {
          const uint32_t p = row.p[i];
          for (int c3 = 0; c3 < 3; ++c3) {
            b_[3 * p + c3] += row.g[3 * i + c3] * coef;
            main_diag_[3 * p + c3] += row.w * (row.g[3 * i + c3] * row.g[3 * i + c3]);
          }
        }
        ++ns_;
      }
    }

    // Jacobi preconditioner (as Eigen's DiagonalPreconditioner: 1 where the diagonal is 0), and
    // max |b| for the scaling below.
    double bmax = 0;
    dblock_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const Sym3& di = diag_[i];
      dblock_[i] = DiagBlock{di.xx, di.xy, di.xy, di.yy, di.xz, di.yz, di.zz};
      const double dg[3] = {di.xx, di.yy, di.zz};
      for (int c = 0; c < 3; ++c) {
        const double a = dg[c] + main_diag_[3 * i + c];
        inv_diag_[3 * i + c] = a != 0 ? 1.0 / a : 1.0;
        bmax = std::max(bmax, std::fabs(b_[3 * i + c]));
      }
    }

    // Solve for dv / 2^e with b / 2^e, 2^e ~ max |b|: scaling by a power of two is exact, so in the
    // normal range CG takes bit-identical steps, but a system at rest (|b| ~ 1e-150 and below) cannot
    // underflow CG's squared norms and stall it at the iteration limit.
    int e = 0;
    if (bmax > 0 && std::isfinite(bmax)) std::frexp(bmax, &e);
    e = std::clamp(e, -1000, 1000);  // 2^-e must stay finite (subnormal bmax has e down to -1073)
    const double down = std::ldexp(1.0, -e), up = std::ldexp(1.0, e);
    for (size_t i = 0; i < n; ++i) {
      const bool freep = im[i] > 0;
      x_[3 * i] = freep ? s.warm_dv[i].x * down : 0.0;
      x_[3 * i + 1] = freep ? s.warm_dv[i].y * down : 0.0;
      x_[3 * i + 2] = freep ? s.warm_dv[i].z * down : 0.0;
    }
    for (size_t k = 0; k < dim; ++k) b_[k] *= down;

    // Accuracy floor: the residual need not be smaller than tol times the gravity impulse of the
    // step, |dt m g| over the free particles (near equilibrium |b| is tiny and a purely relative
    // test would resolve numerical noise at many iterations).
    {
      double g2 = 0;
      const double gdt2 = norm2(g) * dt2;
      for (size_t i = 0; i < n; ++i)
        if (im[i] > 0) g2 += (s.mass[i] * s.mass[i]) * gdt2;
      floor2_ = g2 * (down * down);
    }
    int iterations = 0;
    double residual = 0;
    solve(n, &iterations, &residual);

    for (size_t i = 0; i < n; ++i) {
      const Vec3 dv{x_[3 * i] * up, x_[3 * i + 1] * up, x_[3 * i + 2] * up};
      s.warm_dv[i] = dv;
      if (im[i] == 0) { s.v[i] = {}; continue; }
      s.v[i] += dv;
      s.x[i] += s.v[i] * dt;
    }
    if (stats) {
      stats->iterations = iterations;
      stats->residual = residual;
      stats->capped = capped_;
    }
  }

 private:
  // Dashpot coefficient the solver uses: the scene's, or with DampingModel::CompensateNumerical
  // the scene's less backward Euler's own numerical damping (Rayleigh beta = dt, i.e. k dt) where
  // the scene's is at least that, else none (the numerical damping alone is already more).
  double damping_of(double k, double c) const {
    if (!compensate_) return c;
    const double num = k * dt_;
    return c >= num ? c - num : 0.0;
  }

  // One force-term stencil in the product's form: y_i += w g_i (g . p).
  struct StencilRow {
    uint32_t p[6];
    double g[18];
    double w;
    int n;
  };

  // y = A p; returns p.Ap when Quad (sum of the block quadratic forms, file comment). With Update,
  // first p = M^-1 r + beta p (CG's direction update, fused into the particle pass).
  // Links come in runs of equal a (sim/grid.cpp: each particle's links are consecutive): y_a is kept
  // in registers over a run, in the same order of additions as one link at a time.
  template <bool Quad, bool Update>
  double product(size_t n, double* p, double* y, const double* r = nullptr, double beta = 0) const {
    const double* md = inv_diag_.data();
    const DiagBlock* D = dblock_.data();
    double qd[4] = {0, 0, 0, 0};  // lane k mod 4 of the particles' quadratic forms
    for (size_t k = 0; k < n; ++k) {
      const DiagBlock& d = D[k];
      double* pk = p + 3 * k;
      double* yk = y + 3 * k;
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
      __m128d pxy = _mm_loadu_pd(pk);
      double pz = pk[2];
      if (Update) {
        pxy = _mm_add_pd(_mm_mul_pd(_mm_loadu_pd(md + 3 * k), _mm_loadu_pd(r + 3 * k)), _mm_mul_pd(_mm_set1_pd(beta), pxy));
        pz = md[3 * k + 2] * r[3 * k + 2] + beta * pz;
        _mm_storeu_pd(pk, pxy);
        pk[2] = pz;
      }
      const __m128d yxy = _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_load_pd(&d.xx), _mm_unpacklo_pd(pxy, pxy)),
                                                _mm_mul_pd(_mm_load_pd(&d.xy1), _mm_unpackhi_pd(pxy, pxy))),
                                     _mm_mul_pd(_mm_load_pd(&d.xz), _mm_set1_pd(pz)));
      const __m128d t = _mm_mul_pd(_mm_load_pd(&d.xz), pxy);
      const double yz = (_mm_cvtsd_f64(t) + _mm_cvtsd_f64(_mm_unpackhi_pd(t, t))) + d.zz * pz;
      _mm_storeu_pd(yk, yxy);
      yk[2] = yz;
      if (Quad) {
        const __m128d w = _mm_mul_pd(pxy, yxy);
        qd[k & 3] += (_mm_cvtsd_f64(w) + _mm_cvtsd_f64(_mm_unpackhi_pd(w, w))) + pz * yz;
      }
#else
      if (Update) {
        pk[0] = md[3 * k] * r[3 * k] + beta * pk[0];
        pk[1] = md[3 * k + 1] * r[3 * k + 1] + beta * pk[1];
        pk[2] = md[3 * k + 2] * r[3 * k + 2] + beta * pk[2];
      }
      const double px = pk[0], py = pk[1], pz = pk[2];
      const double yx = (d.xx * px + d.xy * py) + d.xz * pz;
      const double yy = (d.xy * px + d.yy * py) + d.yz * pz;
      const double yz = (d.xz * px + d.yz * py) + d.zz * pz;
      yk[0] = yx;
      yk[1] = yy;
      yk[2] = yz;
      if (Quad) qd[k & 3] += (px * yx + py * yy) + pz * yz;
#endif
    }
    double ql[4] = {0, 0, 0, 0};  // lane r mod 4: the runs' quadratic forms
    size_t run = 0;
    const CoupledLink* L = coupled_.data();
    size_t k = 0;
    while (k < nc_) {
      const uint32_t a = L[k].a;
      const double paz = p[3 * a + 2];
      double yaz = y[3 * a + 2];
      double qrun = 0;  // this run's quadratic forms, in link order
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
      // (x, y) in one register: lane by lane the same operations, so the same bits, as below.
      const __m128d paxy = _mm_loadu_pd(p + 3 * a);
      __m128d yaxy = _mm_loadu_pd(y + 3 * a);
      do {
        const CoupledLink& l = L[k];
        const double* pb = p + 3 * l.b;
        const __m128d dxy = _mm_sub_pd(paxy, _mm_loadu_pd(pb));
        const double dz = paz - pb[2];
        const __m128d dzz = _mm_set1_pd(dz);
        const __m128d bxy = _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_load_pd(&l.xx), _mm_unpacklo_pd(dxy, dxy)),
                                                  _mm_mul_pd(_mm_load_pd(&l.xy1), _mm_unpackhi_pd(dxy, dxy))),
                                       _mm_mul_pd(_mm_load_pd(&l.xz), dzz));
        const __m128d t = _mm_mul_pd(_mm_load_pd(&l.xz), dxy);
        const double bz = (_mm_cvtsd_f64(t) + _mm_cvtsd_f64(_mm_unpackhi_pd(t, t))) + l.zz * dz;
        yaxy = _mm_add_pd(yaxy, bxy);
        yaz += bz;
        double* yb = y + 3 * l.b;
        _mm_storeu_pd(yb, _mm_sub_pd(_mm_loadu_pd(yb), bxy));
        yb[2] -= bz;
        if (Quad) {
          const __m128d w = _mm_mul_pd(dxy, bxy);
          qrun += (_mm_cvtsd_f64(w) + _mm_cvtsd_f64(_mm_unpackhi_pd(w, w))) + dz * bz;
        }
        ++k;
      } while (k < nc_ && L[k].a == a);
      _mm_storeu_pd(y + 3 * a, yaxy);
      y[3 * a + 2] = yaz;
#else
      const double pax = p[3 * a], pay = p[3 * a + 1];
      double yax = y[3 * a], yay = y[3 * a + 1];
      do {
        const CoupledLink& l = L[k];
        const double* pb = p + 3 * l.b;
        const double dx = pax - pb[0], dy = pay - pb[1], dz = paz - pb[2];
        const double bx = (l.xx * dx + l.xy * dy) + l.xz * dz;
        const double by = (l.xy * dx + l.yy * dy) + l.yz * dz;
        const double bz = (l.xz * dx + l.yz * dy) + l.zz * dz;
        yax += bx; yay += by; yaz += bz;
        double* yb = y + 3 * l.b;
        yb[0] -= bx; yb[1] -= by; yb[2] -= bz;
        if (Quad) qrun += (dx * bx + dy * by) + dz * bz;
        ++k;
      } while (k < nc_ && L[k].a == a);
      y[3 * a] = yax;
      y[3 * a + 1] = yay;
      y[3 * a + 2] = yaz;
#endif
      if (Quad) ql[run++ & 3] += qrun;
    }
    // Force-term stencils, in their order: sp = sum_i ((gx px + gy py) + gz pz), y_i += g_i (w sp).
    double qs = 0;
    for (size_t t = 0; t < ns_; ++t) {
      const StencilRow& st = stencil_[t];
      double sp = 0;
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
      // (x, y) in one register: lane by lane the operations of the scalar code below.
      for (int i = 0; i < st.n; ++i) {
        const double* pi = p + 3 * st.p[i];
        const __m128d w = _mm_mul_pd(_mm_loadu_pd(st.g + 3 * i), _mm_loadu_pd(pi));
        sp += (_mm_cvtsd_f64(w) + _mm_cvtsd_f64(_mm_unpackhi_pd(w, w))) + st.g[3 * i + 2] * pi[2];
      }
      const double ws = st.w * sp;
      const __m128d wsv = _mm_set1_pd(ws);
      for (int i = 0; i < st.n; ++i) {
        double* yi = y + 3 * st.p[i];
        _mm_storeu_pd(yi, _mm_add_pd(_mm_loadu_pd(yi), _mm_mul_pd(_mm_loadu_pd(st.g + 3 * i), wsv)));
        yi[2] += st.g[3 * i + 2] * ws;
      }
#else
      for (int i = 0; i < st.n; ++i) {
        const double* pi = p + 3 * st.p[i];
        sp += (st.g[3 * i] * pi[0] + st.g[3 * i + 1] * pi[1]) + st.g[3 * i + 2] * pi[2];
      }
      const double ws = st.w * sp;
      for (int i = 0; i < st.n; ++i) {
        double* yi = y + 3 * st.p[i];
        yi[0] += st.g[3 * i] * ws;
        yi[1] += st.g[3 * i + 1] * ws;
        yi[2] += st.g[3 * i + 2] * ws;
      }
#endif
      if (Quad) qs += ws * sp;
    }
    return (((qd[0] + qd[1]) + (qd[2] + qd[3])) + ((ql[0] + ql[1]) + (ql[2] + ql[3]))) + qs;
  }

  // Preconditioned CG on A x = b from the guess in x_ (Eigen's conjugate_gradient, fused).
  void solve(size_t n, int* iterations, double* residual) {
    const size_t dim = 3 * n;
    double* x = x_.data();
    double* r = r_.data();
    double* p = p_.data();
    double* q = q_.data();
    const double* b = b_.data();
    const double* md = inv_diag_.data();

    // r = b - A x, |b|^2, |r|^2, p = M^-1 r, r.p.
    product<false, false>(n, x, q);
    Sum4 bb, rr, rz;
    auto init = [&](size_t k, double& b2, double& r2a, double& rza) {
      const double rk = b[k] - q[k];
      const double zk = md[k] * rk;
      r[k] = rk;
      p[k] = zk;
      b2 += b[k] * b[k];
      r2a += rk * rk;
      rza += rk * zk;
    };
    size_t k0 = 0;
    for (; k0 + 4 <= dim; k0 += 4) {
      init(k0, bb.s0, rr.s0, rz.s0);
      init(k0 + 1, bb.s1, rr.s1, rz.s1);
      init(k0 + 2, bb.s2, rr.s2, rz.s2);
      init(k0 + 3, bb.s3, rr.s3, rz.s3);
    }
    if (k0 < dim) init(k0, bb.s0, rr.s0, rz.s0);
    if (k0 + 1 < dim) init(k0 + 1, bb.s1, rr.s1, rz.s1);
    if (k0 + 2 < dim) init(k0 + 2, bb.s2, rr.s2, rz.s2);
    const double rhs2 = bb.total();
    if (rhs2 == 0) {
      std::fill(x_.begin(), x_.end(), 0.0);
      *iterations = 0;
      *residual = 0;
      capped_ = false;
      return;
    }
    const double threshold = std::max(tol_ * tol_ * std::max(rhs2, floor2_), DBL_MIN);
    double r2 = rr.total();
    double abs_new = rz.total();
    int i = 0;
    if (!(r2 < threshold)) {
      double beta = 0;
      while (i < max_it_) {
        const double alpha = abs_new / (i == 0 ? product<true, false>(n, p, q) : product<true, true>(n, p, q, r, beta));
        Sum4 r2s, rzs;
        size_t k = 0;
        auto upd = [&](size_t j, double& a2, double& az) {
          x[j] += alpha * p[j];
          const double rj = r[j] - alpha * q[j];
          r[j] = rj;
          a2 += rj * rj;
          az += rj * (md[j] * rj);
        };
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
        {  // lanes (0, 1) and (2, 3) in two registers: the same operations per lane as upd()
          const __m128d al = _mm_set1_pd(alpha);
          __m128d a01 = _mm_setzero_pd(), a23 = _mm_setzero_pd(), z01 = _mm_setzero_pd(), z23 = _mm_setzero_pd();
          for (; k + 4 <= dim; k += 4) {
            _mm_storeu_pd(x + k, _mm_add_pd(_mm_loadu_pd(x + k), _mm_mul_pd(al, _mm_loadu_pd(p + k))));
            _mm_storeu_pd(x + k + 2, _mm_add_pd(_mm_loadu_pd(x + k + 2), _mm_mul_pd(al, _mm_loadu_pd(p + k + 2))));
            const __m128d r01 = _mm_sub_pd(_mm_loadu_pd(r + k), _mm_mul_pd(al, _mm_loadu_pd(q + k)));
            const __m128d r23 = _mm_sub_pd(_mm_loadu_pd(r + k + 2), _mm_mul_pd(al, _mm_loadu_pd(q + k + 2)));
            _mm_storeu_pd(r + k, r01);
            _mm_storeu_pd(r + k + 2, r23);
            a01 = _mm_add_pd(a01, _mm_mul_pd(r01, r01));
            a23 = _mm_add_pd(a23, _mm_mul_pd(r23, r23));
            z01 = _mm_add_pd(z01, _mm_mul_pd(r01, _mm_mul_pd(_mm_loadu_pd(md + k), r01)));
            z23 = _mm_add_pd(z23, _mm_mul_pd(r23, _mm_mul_pd(_mm_loadu_pd(md + k + 2), r23)));
          }
          r2s.s0 = _mm_cvtsd_f64(a01);
          r2s.s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(a01, a01));
          r2s.s2 = _mm_cvtsd_f64(a23);
          r2s.s3 = _mm_cvtsd_f64(_mm_unpackhi_pd(a23, a23));
          rzs.s0 = _mm_cvtsd_f64(z01);
          rzs.s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(z01, z01));
          rzs.s2 = _mm_cvtsd_f64(z23);
          rzs.s3 = _mm_cvtsd_f64(_mm_unpackhi_pd(z23, z23));
        }
#else
        for (; k + 4 <= dim; k += 4) {
          upd(k, r2s.s0, rzs.s0);
          upd(k + 1, r2s.s1, rzs.s1);
          upd(k + 2, r2s.s2, rzs.s2);
          upd(k + 3, r2s.s3, rzs.s3);
        }
#endif
        if (k < dim) upd(k, r2s.s0, rzs.s0);
        if (k + 1 < dim) upd(k + 1, r2s.s1, rzs.s1);
        if (k + 2 < dim) upd(k + 2, r2s.s2, rzs.s2);
        r2 = r2s.total();
        if (r2 < threshold) break;
        const double abs_old = abs_new;
        abs_new = rzs.total();
        beta = abs_new / abs_old;
        ++i;
      }
    }
    *iterations = i;
    *residual = std::sqrt(r2 / rhs2);
    capped_ = i >= max_it_ && !(r2 < threshold);
  }

  double tol_;
  int max_it_;
  // Scratch, rewritten every step (not state).
  std::vector<Sym3> diag_;
  std::vector<CoupledLink> coupled_;
  std::vector<DiagBlock> dblock_;     // diag_ in the product's layout
  std::vector<uint32_t> sel_;         // links that act this step
  std::vector<double> len_, inv_len_;  // their |d| (first |d|^2) and 1 / |d|
  size_t nc_ = 0;
  std::vector<StencilRow> stencil_;  // force-term stencils that act this step
  size_t ns_ = 0;
  bool compensate_ = false;
  double dt_ = 0;
  bool capped_ = false;
  double floor2_ = 0;  // (gravity impulse)^2 in the solve's scaling
  std::vector<double> b_, main_diag_, inv_diag_, x_, r_, p_, q_;
};

}  // namespace

std::unique_ptr<Integrator> make_implicit_euler(const IntegratorParams& p) { return std::make_unique<ImplicitEuler>(p); }

}  // namespace sim
