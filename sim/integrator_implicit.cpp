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
// Storage and solve (sim/implicit_system.hpp). A = blockdiag(D_i) + the coupled links' blocks + the
// force-term stencils' rank-1 blocks, with D_i holding M, anchors, links to pinned particles and the
// table; applied matrix-free in the conjugate gradient (sim/implicit_cg.cpp) with a block-Jacobi
// preconditioner (sim/implicit_preconditioner.cpp), warm started from the linear extrapolation
// 2 dv_(n-1) - dv_(n-2) of the last two steps' solutions (State::warm_dv, warm_dv_prev), written here
// rather than with Eigen::ConjugateGradient (same algorithm and stopping rule, fused passes and
// fixed-order reductions). Pair arithmetic goes through sim/simd_pair.hpp (SSE2 or scalar, the
// same bits).
// Pipeline of advance(): assemble (implicit_assembly.cpp) -> preconditioner -> scale b by a power
// of two -> CG -> v += dv, x += dt v.
// Two parts (sim/parallel.hpp): particles [0, split) and [split, n), split the second limb's first
// particle. Each stage runs its per-part work through Parallel::run (parts 0 and 1 side by side on
// two threads, or one after the other on one: the same phases in the same order), then the rows
// that cross the parts on the caller; every reduction is part 0's partial + part 1's. So the bits
// do not depend on the thread count (tests/sim/parallel_step_test.cpp). Fork/joins per step:
// scan, assemble, preconditioner, invert + scale, CG's first product and residual, two per CG
// iteration, the update (~15 at 3 iterations).
// Measured on the 60 s expert session (sessions/expert.trajectory.json, thread CPU time per whole
// World::step, 2 shared cores under load, alternating runs, minimum of the runs): Eigen's CG on the
// matrix-free operator with a separate force pass 332-374 us per step; this CG and assembly (with the
// tool-contact broadphase and the stability fast path in their files) ~140-150 us. Eigen's CG alone
// took 17 % of the old step and its product 20 %; that measured difference is why the library is not
// used here.
// Warm start measured (default scene at rest, steps 2000-2200): 2.83 CG iterations per step from the
// last dv, 1.92 from the extrapolation; the 62 s expert session ran 1.43x faster (same machine load).
// Determinism: fixed summation order everywhere. The solution is stored back in State::warm_dv (the
// one before it moves to warm_dv_prev; both are state and hashed). The integrator keeps no other
// state: a fresh one (checkpoint restore) gives the same bits as one that has been running.
#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/implicit_system.hpp"
#include "sim/integrator.hpp"
#include "sim/parallel.hpp"

namespace sim {

namespace STAPLESIM_IMPLICIT_NS {
namespace {

class ImplicitEuler final : public Integrator {
 public:
  explicit ImplicitEuler(const IntegratorParams& p)
      : tol_(p.cg_tolerance), max_it_(p.cg_max_iterations), requested_threads_(p.threads) {}

  int threads() const override { return par_ ? par_->threads() : 0; }

  void advance(const Scene& sc, State& s, IntegratorStats* stats, const ForceTerms* terms) override {
    const size_t n = s.x.size();
    const double dt = sc.dt;
    const double dt2 = dt * dt;
    if (s.warm_dv.size() != n) {  // particles added (split) or a state without one: start from 0
      s.warm_dv.assign(n, Vec3{});
      s.warm_dv_prev.assign(n, Vec3{});
    }
    if (s.warm_dv_prev.size() != n) s.warm_dv_prev = s.warm_dv;  // (format-3 checkpoint) 2 w - w = w exactly
    const uint32_t split = limb_split(s);
    // The thread count never changes the bits (sim/parallel.hpp), so it is chosen once.
    if (!par_) par_ = std::make_unique<Parallel>(resolve_threads(requested_threads_, split < n, n));
    Parallel& par = *par_;
    AssemblyParams ap;
    ap.dt = dt;
    ap.compensate = sc.damping_model == DampingModel::CompensateNumerical;
    assemble_prepare(s, split, sys_);
    par.run([&](int p) { assemble_scan(p, s, terms, sys_); });
    par.run([&](int p) { assemble_part(p, sc, s, terms, ap, sys_); });
    assemble_cross(sc, s, terms, ap, sys_);
    const double* im = s.inv_mass.data();
    // Accuracy floor: the residual need not be smaller than tol times the gravity impulse of the
    // step, |dt m g| over the free particles (near equilibrium |b| is tiny and a purely relative
    // test would resolve numerical noise at many iterations). Per part, part 0 + part 1.
    const double gdt2 = norm2(sc.gravity) * dt2;
    double bmax_p[2] = {0, 0}, g2_p[2] = {0, 0};
    par.run([&](int p) {
      bmax_p[p] = precondition_part(p, s, sys_);
      double g2 = 0;
      for (size_t i = sys_.begin(p), e = sys_.end(p); i < e; ++i)
        if (im[i] > 0) g2 += (s.mass[i] * s.mass[i]) * gdt2;
      g2_p[p] = g2;
    });
    precondition_cross(s, sys_);
    const double bmax = std::max(bmax_p[0], bmax_p[1]);

    // Solve for dv / 2^e with b / 2^e, 2^e ~ max |b|: scaling by a power of two is exact, so in the
    // normal range CG takes bit-identical steps, but a system at rest (|b| ~ 1e-150 and below) cannot
    // underflow CG's squared norms and stall it at the iteration limit.
    int e = 0;
    if (bmax > 0 && std::isfinite(bmax)) std::frexp(bmax, &e);
    e = std::clamp(e, -1000, 1000);  // 2^-e must stay finite (subnormal bmax has e down to -1073)
    const double down = std::ldexp(1.0, -e), up = std::ldexp(1.0, e);
    const double floor2 = (g2_p[0] + g2_p[1]) * (down * down);
    x_.resize(3 * n);
    par.run([&](int p) {
      invert_part(p, sys_);
      for (size_t i = sys_.begin(p), end = sys_.end(p); i < end; ++i) {
        const bool freep = im[i] > 0;
        // Warm start: the last two steps' dv extrapolated linearly.
        const Vec3 w = s.warm_dv[i] * 2.0 - s.warm_dv_prev[i];
        x_[3 * i] = freep ? w.x * down : 0.0;
        x_[3 * i + 1] = freep ? w.y * down : 0.0;
        x_[3 * i + 2] = freep ? w.z * down : 0.0;
        for (size_t c = 3 * i; c < 3 * i + 3; ++c) sys_.b[c] *= down;
      }
    });
    const CgResult res = cg_.solve(par, sys_, tol_, max_it_, floor2, x_);

    par.run([&](int p) {
      for (size_t i = sys_.begin(p), end = sys_.end(p); i < end; ++i) {
        const Vec3 dv{x_[3 * i] * up, x_[3 * i + 1] * up, x_[3 * i + 2] * up};
        s.warm_dv_prev[i] = s.warm_dv[i];
        s.warm_dv[i] = dv;
        if (im[i] == 0) { s.v[i] = {}; continue; }
        s.v[i] += dv;
        s.x[i] += s.v[i] * dt;
      }
    });
    if (stats) {
      stats->iterations = res.iterations;
      stats->residual = res.residual;
      stats->capped = res.capped;
      stats->threads = par.threads();
    }
  }

  Parallel* parallel() override { return par_.get(); }

 private:
  double tol_;
  int max_it_;
  int requested_threads_;
  std::unique_ptr<Parallel> par_;  // worker thread (not state: the bits do not depend on it)
  // Scratch, rewritten every step (not state).
  System sys_;
  Cg cg_;
  std::vector<double> x_;
};

}  // namespace
}  // namespace STAPLESIM_IMPLICIT_NS

#if defined(STAPLESIM_SCALAR)
std::unique_ptr<Integrator> make_implicit_euler_scalar(const IntegratorParams& p);
std::unique_ptr<Integrator> make_implicit_euler_scalar(const IntegratorParams& p) {
#else
std::unique_ptr<Integrator> make_implicit_euler(const IntegratorParams& p) {
#endif
  return std::make_unique<STAPLESIM_IMPLICIT_NS::ImplicitEuler>(p);
}

}  // namespace sim
