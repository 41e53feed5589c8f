// Whether this build can be expected to reproduce a session (DESIGN.md section 3, rule 7): the
// recorded build fingerprint against this build's (replay/session_replay.hpp, Compatibility).
#include <cinttypes>
#include <cstdio>

#include "record/fingerprint.hpp"
#include "replay/session_replay.hpp"
#include "sim/serialize.hpp"

namespace replay {

namespace {
std::string hex(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

// Flags that change floating-point results; a recording made with any of them differs.
bool has_unsafe_flags(const std::string& flags) {
  for (const char* f : {"-ffast-math", "-Ofast", "-march=native", "-mfma", "-ffp-contract=fast"})
    if (flags.find(f) != std::string::npos) return true;
  return false;
}

}  // namespace

Compatibility check_compatibility(const record::SessionReader& r) {
  Compatibility c;
  const uint64_t recorded = r.session_meta().layout_hash;
  if (recorded != sim::layout_hash())
    c.problems.push_back("state layout hash differs: recorded " + hex(recorded) + ", this build " +
                         hex(sim::layout_hash()) + " (a different state format or floating-point model)");
  const record::BuildFingerprint rec = r.fingerprint(), now = record::current_build();
  if (has_unsafe_flags(rec.flags))
    c.problems.push_back("the recording build used determinism-breaking flags: " + rec.flags);
  // The platform is a note, not a refusal: the state path is IEEE-754 double arithmetic with + - * /
  // and sqrt only, no FMA contraction, so x86-64 and aarch64 reproduce each other bit for bit
  // (tested: tests/determinism_peer/cross_arch.sh).
  if (rec.system != now.system)
    c.notes.push_back("architecture: recorded on " + rec.system + ", verified on " + now.system);
  if (const std::string emu = record::emulation(); !emu.empty())
    c.notes.push_back("this verifier runs emulated (" + emu + ")");
  if (rec.compiler != now.compiler) c.notes.push_back("compiler: recorded " + rec.compiler + ", this build " + now.compiler);
  if (rec.flags != now.flags) c.notes.push_back("flags: recorded '" + rec.flags + "', this build '" + now.flags + "'");
  if (!rec.source_digest.empty() && rec.source_digest != now.source_digest)
    c.notes.push_back("state-path sources (sim/) differ: recorded " + rec.source_digest + ", this build " +
                      now.source_digest + " (physics code changed since the recording: a divergence is expected)");
  // The mesh importer only matters at scene load: the session holds the welded arrays it produced.
  if (!rec.importer.empty() && rec.importer != now.importer)
    c.notes.push_back("mesh importer: recorded with " + rec.importer + ", this build has " + now.importer +
                      " (not used by the replay: the session holds the welded meshes)");
  if (!rec.simd_path.empty() && rec.simd_path != now.simd_path)
    c.notes.push_back("SIMD path: recorded on " + rec.simd_path + ", here " + now.simd_path +
                      " (every path gives the same bits: sim/simd_path.hpp)");
  if (rec.cpu_features != now.cpu_features)
    c.notes.push_back("CPU features: recorded '" + rec.cpu_features + "', here '" + now.cpu_features + "'");
  c.ok = c.problems.empty();
  return c;
}

}  // namespace replay
