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
#include "sim/parallel.hpp"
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

// Rows of one part of the system: part 0 and part 1 (every particle of the row in that part's
// particle range, sim/parallel.hpp) or the cross part 2 (particles of both). Parts 0 and 1 are
// processed concurrently (or one after the other, the same bits), then part 2 on the caller.
struct Part {
  std::vector<CoupledLink> coupled;   // links between two free particles (first nc)
  size_t nc = 0;
  std::vector<HingeRow> hinge;        // hinge stencils that act this step (first nh)
  size_t nh = 0;
  std::vector<StencilRow> general;    // other force-term stencils that act this step (first ng)
  size_t ng = 0;
};

// What one scanner (the first or the second half of the links and of the stencils, in order)
// found for one part: the links that act with their |d|^2 (then |d|) and 1 / |d|, and the stencils
// (indices). A part's links are scanner 0's then scanner 1's: link order.
struct Scan {
  std::vector<uint32_t> sel;
  std::vector<double> len, inv_len;
  size_t n = 0;
  std::vector<uint32_t> stencils;
  size_t ns = 0;
};

struct System {
  std::vector<Sym3> diag;             // D_i: mass (or 1 when pinned), anchors, links to pinned, table
  std::vector<DiagBlock> dblock;      // diag in the product's layout
  std::vector<uint32_t> pinned;       // pinned particles (identity rows)
  std::vector<Sym3> pre;              // block-Jacobi preconditioner: inverse diagonal blocks
  std::vector<double> b;              // right-hand side (3 per particle)
  Part part[3];
  Scan scan[2][3];  // [scanner][part]
  // Particles [0, split) are part 0, [split, n) part 1: the first particle of the second limb
  // (sim/integrator_implicit.cpp), n when there is one limb.
  uint32_t split = 0;
  size_t n = 0;
  size_t begin(int p) const { return p == 0 ? 0 : split; }
  size_t end(int p) const { return p == 0 ? split : n; }
  int part_of(uint32_t i, uint32_t j) const { return (i < split) == (j < split) ? (i >= split) : 2; }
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
// particles. assemble_prepare (caller): sizes; assemble_scan (scanners 0 and 1, concurrently): the
// links and stencils of each part in its half; assemble_part (parts 0 and 1, concurrently):
// particles of the part, its links and stencils; assemble_cross (caller): the cross links,
// anchors, table and cross stencils, pinned list.
void assemble_prepare(const State& s, uint32_t split, System& sys);
void assemble_scan(int scanner, const State& s, const ForceTerms* terms, System& sys);
void assemble_part(int p, const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys);
void assemble_cross(const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys);

// The preconditioner (implicit_preconditioner.cpp): precondition_part (parts 0 and 1) sums the
// diagonal blocks of the part's particles and rows and returns the part's max |b|;
// precondition_cross (caller) adds the cross rows; invert_part (parts 0 and 1) inverts the blocks.
double precondition_part(int p, const State& s, System& sys);
void precondition_cross(const State& s, System& sys);
void invert_part(int p, System& sys);

struct CgResult {
  int iterations = 0;
  double residual = 0;  // relative to max(|b|, floor)
  bool capped = false;
};

// Preconditioned CG on A x = b from the guess in x (implicit_cg.cpp). floor2: the squared accuracy
// floor of the stop rule.
class Cg {
 public:
  CgResult solve(Parallel& par, const System& sys, double tol, int max_it, double floor2, std::vector<double>& x);

 private:
  // Scratch of the solve (implicit_cg.cpp; the product, y = A p over the rows of one part, is in
  // sim/simd_body_cg.hpp).
  std::vector<double> r_, z_, p_, q_;
};

}  // namespace sim::STAPLESIM_IMPLICIT_NS
