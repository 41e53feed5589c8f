// Conjugate gradient on the implicit Euler system (sim/implicit_system.hpp) with the block-Jacobi
// preconditioner, applied matrix-free from the assembled blocks:
//   y_i = D_i p_i,  then per coupled link: y_a += B (p_a - p_b), y_b -= B (p_a - p_b),
//   then per stencil: y_i += w g_i (g . p),
// (6 values per link instead of the 36 of a sparse matrix, half the multiplications, and no sparsity
// pattern to keep in step with the topology: split, join, dead links), and the same pass gives
// p.Ap = sum_i p_i.D_i p_i + sum_links d.B d + sum_stencils w (g.p)^2, d = p_a - p_b.
//
// The algorithm and its stopping rule are Eigen's conjugate_gradient (stop when |r|^2 <
// max(tol^2 max(|b|^2, floor^2), DBL_MIN); at most max iterations; iterations counted as Eigen
// does), but the passes are fused (the product with the direction update and p.Ap; the x and r
// update with |r|^2, the preconditioner and r.z) and every reduction has four independent
// accumulators combined in a fixed order written out in code, so the bits do not depend on the
// compiler. Links come in runs of equal first particle (sim/grid.cpp), so the product keeps that
// particle's sums in registers over a run (same order of additions as one link at a time), and
// (x, y) of a block row go through one sim::simd::F2 (lane by lane the same IEEE operations in the
// SSE2 and the scalar build, so the same bits). The body is sim/simd_body_cg.hpp, compiled twice:
// as written, and on the AVX2 path (sim/simd_path.hpp) for target avx2 with the product's hinge rows
// and the x/r update four lanes wide (the same operations in the same order: the same bits).
#include <algorithm>
#include <cfloat>
#include <cmath>

#include "sim/implicit_system.hpp"
#include "sim/simd_pair.hpp"
#include "sim/simd_path.hpp"
#include "sim/simd_quad.hpp"

namespace sim::STAPLESIM_IMPLICIT_NS {

namespace cg_sse2 {
#define STAPLESIM_CG_WIDE 0
#include "sim/simd_body_cg.hpp"
#undef STAPLESIM_CG_WIDE
}  // namespace cg_sse2

#if defined(STAPLESIM_HAVE_AVX2_PATH)
// The AVX2 path (sim/simd_path.hpp): the same body compiled for target avx2 (functions defined
// here only: every header was parsed above, so no inline function or template of another header
// becomes AVX code).
#pragma GCC push_options
#pragma GCC target("avx2")
namespace cg_avx2 {
#define STAPLESIM_CG_WIDE 1
#include "sim/simd_body_cg.hpp"
#undef STAPLESIM_CG_WIDE
}  // namespace cg_avx2
#pragma GCC pop_options
#endif

CgResult Cg::solve(Parallel& par, const System& sys, double tol, int max_it, double floor2, std::vector<double>& xv) {
#if defined(STAPLESIM_HAVE_AVX2_PATH)
  if (simd::active_path() == simd::Path::avx2) return cg_avx2::solve(par, sys, tol, max_it, floor2, xv, r_, z_, p_, q_);
#endif
  return cg_sse2::solve(par, sys, tol, max_it, floor2, xv, r_, z_, p_, q_);
}

}  // namespace sim::STAPLESIM_IMPLICIT_NS
