// The linear system of one implicit Euler step (sim/integrator_implicit.cpp): its storage, the
// assembly from the state (implicit_assembly.cpp), the block-Jacobi preconditioner
// (implicit_preconditioner.cpp) and the conjugate-gradient solve with the matrix-free product
// (implicit_cg.cpp). Internal to the implicit integrator.
//
// A = blockdiag(D_i) + sum over links between two free particles of the link's block B at (a,a),
// (b,b) and -B at (a,b), (b,a), + sum over force-term stencils of w g g^T. Everything is rewritten
// every step (scratch, not state).
//
// The namespace is sim::implicit, or sim::implicit_scalar when compiled with STAPLESIM_SCALAR (the
// same sources built a second time with sim/simd_pair.hpp's scalar F2, tests/sim/implicit_scalar_test.cpp).
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sim/force_terms.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"

#if defined(STAPLESIM_SCALAR)
#define STAPLESIM_IMPLICIT_NS implicit_scalar
#else
#define STAPLESIM_IMPLICIT_NS implicit
#endif

namespace sim::STAPLESIM_IMPLICIT_NS {

// Symmetric 3 x 3 block: xx, yy, zz, xy, xz, yz.
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
};

// The block B of a link between two free particles, laid out for the pair product as the columns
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

// One force-term stencil in the product's form: y_i += w g_i (g . p).
struct StencilRow {
  uint32_t p[6];
  double g[18];
  double w;
  int n;
};

// A hinge: particles p[0..5], gradients g0, g1 of p0, p1, g2 of p2 and p3, g3 of p4 and p5.
struct alignas(64) HingeRow {
  uint32_t p[6];
  double g[12];
  double w;
};

struct System {
  std::vector<Sym3> diag;             // D_i: mass (or 1 when pinned), anchors, links to pinned, table
  std::vector<DiagBlock> dblock;      // diag in the product's layout
  std::vector<CoupledLink> coupled;   // links between two free particles (first nc)
  size_t nc = 0;
  std::vector<HingeRow> hinge;        // hinge stencils that act this step
  std::vector<StencilRow> general;    // other force-term stencils that act this step
  std::vector<uint32_t> pinned;       // pinned particles (identity rows)
  std::vector<Sym3> pre;              // block-Jacobi preconditioner: inverse diagonal blocks
  std::vector<double> b;              // right-hand side (3 per particle)
  // Assembly scratch.
  std::vector<uint32_t> sel;          // links that act this step
  std::vector<double> len, inv_len;   // their |d| (first |d|^2) and 1 / |d|
};

struct AssemblyParams {
  double dt = 0;
  bool compensate = false;  // DampingModel::CompensateNumerical
  // Dashpot coefficient the solver uses: the scene's, or with compensation the scene's less
  // backward Euler's own numerical damping (Rayleigh beta = dt, i.e. k dt) where the scene's is at
  // least that, else none (the numerical damping alone is already more).
  double damping_of(double k, double c) const {
    if (!compensate) return c;
    const double num = k * dt;
    return c >= num ? c - num : 0.0;
  }
};

// Builds A and b of the step from (x0, v0) (implicit_assembly.cpp); zeroes the velocity of pinned
// particles.
void assemble(const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys);

// The inverse 3 x 3 diagonal blocks of A into sys.pre; returns max |b| (implicit_preconditioner.cpp).
double build_preconditioner(const State& s, System& sys);

struct CgResult {
  int iterations = 0;
  double residual = 0;  // relative to max(|b|, floor)
  bool capped = false;
};

// Preconditioned CG on A x = b from the guess in x (implicit_cg.cpp). floor2: the squared accuracy
// floor of the stop rule.
class Cg {
 public:
  CgResult solve(const System& sys, size_t n, double tol, int max_it, double floor2, std::vector<double>& x);

 private:
  template <bool Quad, bool Update>
  double product(const System& sys, size_t n, double* p, double* y, const double* z = nullptr, double beta = 0) const;
  std::vector<double> r_, z_, p_, q_;
};

}  // namespace sim::STAPLESIM_IMPLICIT_NS
