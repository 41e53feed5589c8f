// Plain data exchanged with the session database (record::SessionWriter / record::SessionReader).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/input.hpp"
#include "sim/scene.hpp"
#include "sim/scene_embedded.hpp"

namespace record {

// What a session is about: written once at creation into the meta, meshes and limb_meshes tables.
struct SessionMeta {
  std::string scene_name;
  std::string scene_json;             // the exact scene text (sim::Scene::json_text)
  std::vector<sim::MeshBlob> meshes;  // sim::Scene::mesh_blobs
  std::vector<sim::LimbMesh> limb_meshes;  // the welded meshes the simulator used (sim::file_limb_meshes)
  uint64_t seed = 1;
  double dt = 1e-3;                   // s
  std::string integrator;             // sim::integrator_name(...)
  uint64_t layout_hash = 0;           // sim::layout_hash() of the recording build
  std::string participant;
  std::string cohort;
  int64_t attempt = 1;
  // Study design (meta keys of the same names; empty = not given): the study id, the participant's
  // experience (e.g. "PGY3" or "40 anastomoses"), handedness, the input device.
  std::string study, experience, handedness, device;
  bool synthetic = false;              // made by staplesim synth / synth-study, not by a person
  int64_t checkpoint_interval = 1000;  // steps between checkpoints
};

// The build that recorded a session (DESIGN.md section 3, rule 7).
struct BuildFingerprint {
  std::string version, compiler, flags, build_type, system, cpu_features;
  std::string source_digest;  // of the state-path sources (sim/); empty when a file does not say
  std::string importer;       // the mesh importer, sim::importer_version(); empty when a file does not say
  std::string simd_path;      // sim::simd::active_path_name() ("sse2", "avx2", "scalar"); empty when a file does not say
  friend bool operator==(const BuildFingerprint&, const BuildFingerprint&) = default;
};

struct SampleRow {
  int64_t step = 0;
  int32_t seq = 0;
  std::string tool;
  sim::QuantizedSample q;
  bool applied = false;
};

struct RejectedRow {
  int64_t step = 0;
  int32_t seq = 0;
  std::string tool;
  std::string raw;     // as received
  std::string reason;
  friend bool operator==(const RejectedRow&, const RejectedRow&) = default;
};

struct HashRow {
  int64_t step = 0;
  uint64_t hash = 0;
  friend bool operator==(const HashRow&, const HashRow&) = default;
};

// How a checkpoint is stored (schemas/session.sql, table checkpoints).
enum class CheckpointEncoding {
  Raw,      // 'raw'
  Zlib,     // 'zlib'
  Compact,  // 'xor+shuffle8+zlib' against the last keyframe when smaller, else 'shuffle8+zlib'
};

struct CheckpointInfo {
  int64_t step = 0;
  std::string encoding;
  std::optional<int64_t> base_step;
  int64_t size = 0;          // decoded bytes
  int64_t stored_bytes = 0;  // encoded bytes in the file
  uint64_t digest = 0;
};

struct QuestionnaireAnswer {
  std::string participant;
  std::string item;
  int scale = 5;               // 5 or 7 Likert points
  std::optional<int> answer;   // 1..scale, or none (free text only)
  std::string free_text;
  friend bool operator==(const QuestionnaireAnswer&, const QuestionnaireAnswer&) = default;
};

struct TableCounts {
  int64_t meshes = 0, tools = 0, samples = 0, rejected_samples = 0, events = 0, hashes = 0,
          checkpoints = 0, questionnaire = 0;
  friend bool operator==(const TableCounts&, const TableCounts&) = default;
};

// Field-by-field equality of two grid samples (sim::QuantizedSample has no operator==).
inline bool same_sample(const sim::QuantizedSample& a, const sim::QuantizedSample& b) {
  return a.device_time_us == b.device_time_us && a.pos_um[0] == b.pos_um[0] && a.pos_um[1] == b.pos_um[1] &&
         a.pos_um[2] == b.pos_um[2] && a.quat[0] == b.quat[0] && a.quat[1] == b.quat[1] &&
         a.quat[2] == b.quat[2] && a.quat[3] == b.quat[3] && a.jaw == b.jaw && a.buttons == b.buttons;
}
inline bool operator==(const SampleRow& a, const SampleRow& b) {
  return a.step == b.step && a.seq == b.seq && a.tool == b.tool && same_sample(a.q, b.q) && a.applied == b.applied;
}

}  // namespace record
