// The build fingerprint recorded in every session (DESIGN.md section 3, rule 7).
#pragma once
#include <string>

#include "record/session_types.hpp"

namespace record {

// This build: version, compiler, flags, build type, system (from sim/build_info_gen.hpp), the
// digest of its state-path sources (sim/source_digest_gen.hpp, scripts/source_digest.cmake) and the
// CPU features of the machine it runs on (cpu_features()).
BuildFingerprint current_build();

// CPU features of this machine, read at run time (__builtin_cpu_supports) for a fixed list, in that
// list's order, space separated, e.g. "sse2 sse3 ssse3 sse4.1 sse4.2 popcnt avx avx2 fma bmi bmi2".
// On a non-x86 machine: the architecture name only.
std::string cpu_features();

}  // namespace record
