// The build fingerprint recorded in every session (DESIGN.md section 3, rule 7).
#pragma once
#include <string>

#include "record/session_types.hpp"

namespace record {

// This build: version, compiler, flags, build type, system (from sim/build_info_gen.hpp), the mesh
// importer's version (sim::importer_version(): assimp's aiGetVersionMajor/Minor/Patch/Revision), the
// digest of its state-path sources (sim/source_digest_gen.hpp, scripts/source_digest.cmake) and the
// CPU features of the machine it runs on (cpu_features()) and the SIMD path this process runs
// (sim/simd_path.hpp, STAPLESIM_SIMD; it does not change the bits).
BuildFingerprint current_build();

// CPU features of this machine, read at run time (__builtin_cpu_supports) for a fixed list, in that
// list's order, space separated, e.g. "sse2 sse3 ssse3 sse4.1 sse4.2 popcnt avx avx2 fma bmi bmi2".
// On aarch64 Linux: "aarch64" and the named AT_HWCAP bits of a fixed list ("aarch64 fp asimd ...").
std::string cpu_features();

// Why this process looks emulated (qemu-user running another architecture's build), or "" when it
// does not: STAPLESIM_EMULATED set (an explicit override), a /proc/cpuinfo of another architecture
// than the build's (qemu-user passes the host's through), or QEMU_LD_PREFIX / QEMU_CPU set. The
// verifier then defaults to one worker (replay/session_replay.hpp, VerifyOptions::jobs).
std::string emulation();

// CPUs this process may run on: the size of its affinity mask (sched_getaffinity; a container or
// `taskset` may allow fewer than the machine has), else std::thread::hardware_concurrency; >= 1.
// The default worker count of verify (--jobs) and of the study scoring.
int usable_cpus();

}  // namespace record
