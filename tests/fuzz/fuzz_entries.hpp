// The fuzz targets' bodies, one function per input reader, shared by the libFuzzer executables
// (fuzz_<name>.cpp) and by the corpus regression test (corpus_regression_test.cpp), which replays
// every checked-in corpus file and every crasher found so far through the same code.
//
// sim::InputError (a clear message for bad input) is the expected outcome of a bad input;
// anything else escaping, a crash or a sanitizer report is a finding.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "record/session_reader.hpp"
#include "sim/error.hpp"
#include "sim/input_source.hpp"
#include "sim/mesh_io.hpp"
#include "sim/scene.hpp"

namespace fuzz {

inline const sim::Scene& shipped_scene() {
  static const sim::Scene sc = sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json");
  return sc;
}

inline std::string bytes(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

// The scene loader (sim::parse_scene) on arbitrary JSON text. Mesh files are looked up in an empty
// set of embedded blobs (as for a session's scene), so no file is read.
inline void scene(const uint8_t* data, size_t size) {
  const std::vector<sim::MeshBlob> none;
  try {
    const sim::Scene sc = sim::parse_scene(bytes(data, size), "fuzz-scene.json", "/nonexistent", &none);
    (void)sc;
  } catch (const sim::InputError&) {
  }
}

// Trajectory files (keyframes and dense sample lists) for the shipped scene, parsed and read out
// frame by frame (at most 3000 steps).
inline void trajectory(const uint8_t* data, size_t size) {
  const sim::Scene& sc = shipped_scene();
  try {
    auto src = sim::open_trajectory_text(bytes(data, size), "fuzz-trajectory.json", sc);
    sim::InputFrame f;
    for (int64_t k = 0; k < 3000 && src->next(k, f); ++k) {
    }
  } catch (const sim::InputError&) {
  }
}

// A live NDJSON sample stream (record --stdin) for the shipped scene, read out frame by frame (at
// most 3000 steps); malformed lines are skipped and kept, never thrown.
inline void ndjson(const uint8_t* data, size_t size) {
  const sim::Scene& sc = shipped_scene();
  std::istringstream in(bytes(data, size));
  auto src = sim::open_sample_stream(in, sc, "<fuzz>");
  sim::InputFrame f;
  for (int64_t k = 0; k < 3000 && src->next(k, f); ++k) src->take_malformed();
}

// The mesh loader (size and header limits, then assimp's OBJ/STL/PLY readers, welding). The first
// byte picks the format.
inline void mesh(const uint8_t* data, size_t size) {
  if (size < 1) return;
  static const char* kExt[3] = {"obj", "stl", "ply"};
  const std::string name = std::string("fuzz-mesh.") + kExt[data[0] % 3];
  try {
    const sim::TriMesh m = sim::load_mesh_from_memory(bytes(data + 1, size - 1), name, 1e-3);
    (void)m;
  } catch (const sim::InputError&) {
  }
}

// The session reader on arbitrary file bytes (written to a temporary file, as a session arrives),
// then every table read the verbs do: meta, meshes, samples, events, hashes, checkpoints
// (decoded), questionnaire, counts, the embedded scene.
inline void session(const uint8_t* data, size_t size) {
  static const std::string path = "/tmp/staplesim_fuzz_session_" + std::to_string(::getpid()) + ".db";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const record::SessionReader r(path);
    r.session_meta();
    r.fingerprint();
    r.counts();
    r.samples();
    r.rejected_samples();
    r.events();
    r.hashes();
    r.hash_at(r.end_step() - 1);
    int decoded = 0;
    for (const record::CheckpointInfo& c : r.checkpoints()) {
      if (decoded++ >= 4) break;
      r.load_checkpoint(c.step);
    }
    r.questionnaire();
    const std::vector<sim::MeshBlob> blobs = r.mesh_blobs();
    const sim::Scene sc = sim::parse_scene(r.scene_json(), path + ":meta.scene_json", ".", &blobs);
    (void)sc;
  } catch (const sim::InputError&) {
  }
  std::remove(path.c_str());
}

}  // namespace fuzz
