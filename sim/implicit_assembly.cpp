// Assembly of the implicit Euler system (sim/implicit_system.hpp; the model and the derivation are in
// sim/integrator_implicit.cpp's file comment).
//
// Links: force and Jacobian together. First the links that act, with |d|^2; then |d| and 1 / |d| of
// all of them (two at a time: sqrt and division are the long-latency part); then the blocks and the
// right-hand side, in runs of equal a (sim/grid.cpp: each particle's links are consecutive), with
// a's sums kept over a run. (x, y) of a block row go through one sim::simd::F2, lane by lane the
// same IEEE operations in the SSE2 and the scalar build.
#include <algorithm>
#include <cmath>

#include "sim/forces.hpp"
#include "sim/implicit_system.hpp"
#include "sim/simd_pair.hpp"
#include "sim/simd_path.hpp"
#include "sim/simd_quad.hpp"

namespace sim::STAPLESIM_IMPLICIT_NS {

namespace asm_sse2 {
#define STAPLESIM_ASM_WIDE 0
#include "sim/simd_body_assembly.hpp"
#undef STAPLESIM_ASM_WIDE
}  // namespace asm_sse2

#if defined(STAPLESIM_HAVE_AVX2_PATH)
// The AVX2 path (sim/simd_path.hpp): the same body compiled for target avx2 (only the functions
// defined here: every header was parsed above, so no inline function or template of another
// header becomes AVX code).
#pragma GCC push_options
#pragma GCC target("avx2")
namespace asm_avx2 {
#define STAPLESIM_ASM_WIDE 1
#include "sim/simd_body_assembly.hpp"
#undef STAPLESIM_ASM_WIDE
}  // namespace asm_avx2
#pragma GCC pop_options
#define STAPLESIM_ASM_CALL(f, ...) \
  (simd::active_path() == simd::Path::avx2 ? asm_avx2::f(__VA_ARGS__) : asm_sse2::f(__VA_ARGS__))
#else
#define STAPLESIM_ASM_CALL(f, ...) asm_sse2::f(__VA_ARGS__)
#endif

void assemble_prepare(const State& s, uint32_t split, System& sys) { asm_sse2::assemble_prepare(s, split, sys); }
void assemble_scan(int scanner, const State& s, const ForceTerms* terms, System& sys) {
  STAPLESIM_ASM_CALL(assemble_scan, scanner, s, terms, sys);
}
void assemble_part(int p, const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys) {
  STAPLESIM_ASM_CALL(assemble_part, p, sc, s, terms, ap, sys);
}
void assemble_cross(const Scene& sc, State& s, const ForceTerms* terms, const AssemblyParams& ap, System& sys) {
  STAPLESIM_ASM_CALL(assemble_cross, sc, s, terms, ap, sys);
}
#undef STAPLESIM_ASM_CALL

}  // namespace sim::STAPLESIM_IMPLICIT_NS
