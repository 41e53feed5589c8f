// Binary serialisation of the whole state (checkpoints, excerpts, the repro of a bug report) and
// the layout hash that tells whether two builds agree on that format.
#pragma once
#include <cstdint>
#include <string>

#include "sim/state.hpp"

namespace sim {

// Little-endian, fixed-width fields, a format tag and version up front.
std::string serialize_state(const State& s);
// Throws InputError (file = `what`) on a truncated, foreign or corrupt blob.
State deserialize_state(const std::string& bytes, const std::string& what = "checkpoint");

// Digest of the serialisation format alone (tag, version, byte order, struct sizes): recorded in
// sessions, compared on replay. The platform (architecture, compiler, CPU) is not in it: those are
// fingerprint notes (record/fingerprint.hpp).
uint64_t layout_hash();

// Digest of the canonical state (DESIGN.md section 3, rule 6): the dynamic part (step, particles,
// anchors, tools, warm start) every time, and the topology part (links, quads, cubes, meshes)
// cached per State::topology_version. Whoever changes topology bumps topology_version.
uint64_t state_hash(const State& s);
uint64_t topology_hash(const State& s);
// Recomputes the topology digest ignoring the cache (tests check the cache never goes stale).
uint64_t topology_hash_uncached(const State& s);

}  // namespace sim
