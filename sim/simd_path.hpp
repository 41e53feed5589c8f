// The SIMD path of this process, chosen at run time (like the thread count, sim/parallel.hpp): the
// portable path (SSE2 on x86-64, sim/simd_pair.hpp's F2; the scalar F2 elsewhere) or, on x86-64
// CPUs that have it, AVX2 (four lanes, sim/simd_quad.hpp). Every path does the same IEEE operations
// in the same order on each lane (no FMA, no reassociation), so the path never changes a bit of the
// state: it is not state, not hashed, only recorded in the build fingerprint
// (record/fingerprint.hpp) and printed by `bench step`. tests/sim/simd_path_test.cpp runs the same
// session on every path the machine has and compares the hashes.
//
// Selection: STAPLESIM_SIMD=auto (or unset: the widest path the CPU has), sse2 or avx2 (x86-64). A
// value this build does not know, or a path the CPU lacks, is said once on stderr and the run goes on
// with auto's choice.
#pragma once
#include <string_view>

namespace sim::simd {

enum class Path : int {
  portable = 0,  // x86-64: SSE2 (named "sse2"); elsewhere the scalar F2 (named "scalar")
  avx2 = 1,      // x86-64 with AVX2 (and AVX): 256-bit lanes
};

// The path in effect: the test override if set, else the one resolved once from STAPLESIM_SIMD and
// the CPU. Cheap (one relaxed atomic load after the first call).
Path active_path();

// "sse2", "avx2" (x86-64) or "scalar" (other targets).
const char* path_name(Path p);
inline const char* active_path_name() { return path_name(active_path()); }

// Whether this build has the path and this CPU can run it.
bool path_available(Path p);

// The widest available path.
Path best_path();

// STAPLESIM_SIMD's value -> path, as active_path() resolves it; *warning gets the message when the
// value is unknown or not available here ("" otherwise). Exposed for tests.
Path resolve_path(const char* env_value, std::string_view* warning_out = nullptr);

// Test only: force `p` for this process (until clear_path_override()); p must be available.
void set_path_override(Path p);
void clear_path_override();

}  // namespace sim::simd
