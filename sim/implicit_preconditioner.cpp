// Block-Jacobi preconditioner of the implicit Euler system (sim/implicit_system.hpp): the inverse of
// each particle's 3 x 3 diagonal block of A (D_i, the coupled links' B at both ends, the stencils'
// w g_i g_i^T of free particles), summed in a fixed order (particles, links, stencils) and inverted
// by the adjugate (+ - * / only).
#include <algorithm>
#include <cmath>

#include "sim/implicit_system.hpp"
#include "sim/simd_path.hpp"
#include "sim/simd_quad.hpp"

namespace sim::STAPLESIM_IMPLICIT_NS {

namespace pre_sse2 {
#include "sim/simd_body_preconditioner.hpp"
}  // namespace pre_sse2

#if defined(STAPLESIM_HAVE_AVX2_PATH)
// The AVX2 path (sim/simd_path.hpp): the same body for target avx2 (every header parsed above).
#pragma GCC push_options
#pragma GCC target("avx2")
namespace pre_avx2 {
#include "sim/simd_body_preconditioner.hpp"
}  // namespace pre_avx2
#pragma GCC pop_options
#define STAPLESIM_PRE_CALL(f, ...) \
  (simd::active_path() == simd::Path::avx2 ? pre_avx2::f(__VA_ARGS__) : pre_sse2::f(__VA_ARGS__))
#else
#define STAPLESIM_PRE_CALL(f, ...) pre_sse2::f(__VA_ARGS__)
#endif

double precondition_part(int p, const State& s, System& sys) { return STAPLESIM_PRE_CALL(precondition_part, p, s, sys); }
void precondition_cross(const State& s, System& sys) { STAPLESIM_PRE_CALL(precondition_cross, s, sys); }
void invert_part(int p, System& sys) { STAPLESIM_PRE_CALL(invert_part, p, sys); }
#undef STAPLESIM_PRE_CALL

}  // namespace sim::STAPLESIM_IMPLICIT_NS
