// Reads one session database (DESIGN.md section 4; format: schemas/session.sql).
//
// The file is untrusted: it is opened read-only (a file: URI with mode=ro; immutable=1 for a WAL
// file without -wal, so no side files are created) and validated before use: an SQLite header,
// application_id 'STPL', a format version this build supports, not truncated, PRAGMA quick_check,
// every table and column of the schema, meta.format. Anything wrong throws sim::InputError naming
// the file and the table or field. Reading never modifies the file.
//
// Then every integer the readers compute with is range-checked against the others (meta.steps and
// status, hash_runs, checkpoints, the step ranges of the tables, the recorded row counts; see
// record/session_checks.hpp): a file whose tables disagree is refused naming the table and row.
// A file whose writer was killed (meta.status 'recording') is valid: it holds every committed batch.
// One reader per thread.
#pragma once
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "record/session_types.hpp"
#include "sim/event.hpp"
#include "sim/scene.hpp"

namespace record {

inline constexpr int64_t kAllSteps = std::numeric_limits<int64_t>::max();

class SessionReader {
 public:
  explicit SessionReader(const std::string& path);
  ~SessionReader();
  SessionReader(SessionReader&&) noexcept;
  SessionReader& operator=(SessionReader&&) noexcept;

  const std::string& path() const;
  int format_version() const;  // PRAGMA user_version

  // The meta table as text (INTEGER values in decimal).
  std::map<std::string, std::string> meta() const;
  // One meta value; throws InputError(file, "meta.<key>") when absent.
  std::string meta_value(const std::string& key) const;
  // Typed view of meta plus the meshes (InputError naming meta.<key> on an unparsable value).
  SessionMeta session_meta() const;
  BuildFingerprint fingerprint() const;
  std::string status() const;  // 'recording' | 'completed' | 'failed:<reason>'
  bool completed() const { return status() == "completed"; }
  int64_t steps_recorded() const;  // meta.steps (checked against the hashes at open)
  // The steps the file holds, checked against each other at open (record/session_checks.hpp):
  // [first_step, end_step) have a hash each; first_step is the earliest checkpoint (0 for a full
  // recording, S for an excerpt); end_step == steps_recorded() (one more in a killed recording).
  int64_t first_step() const;
  int64_t end_step() const;
  std::string scene_json() const;
  // Embedded mesh files, ordered by path; size and digest are verified.
  std::vector<sim::MeshBlob> mesh_blobs() const;
  // The welded limb meshes the simulator used (format 3), ordered by limb; digest and size verified.
  std::vector<sim::LimbMesh> limb_meshes() const;
  std::vector<std::string> tools() const;  // by id

  // Rows with from <= step < to, ordered by (step, seq).
  std::vector<SampleRow> samples(int64_t from = 0, int64_t to = kAllSteps) const;
  void for_each_sample(int64_t from, int64_t to, const std::function<void(const SampleRow&)>& fn) const;
  std::vector<RejectedRow> rejected_samples(int64_t from = 0, int64_t to = kAllSteps) const;
  sim::Events events(int64_t from = 0, int64_t to = kAllSteps) const;
  std::vector<HashRow> hashes(int64_t from = 0, int64_t to = kAllSteps) const;
  std::optional<uint64_t> hash_at(int64_t step) const;

  std::vector<CheckpointInfo> checkpoints() const;  // ordered by step, without the state bytes
  // The latest checkpoint at or before `step`, if any (for seeking).
  std::optional<int64_t> checkpoint_at_or_before(int64_t step) const;
  // The decoded serialised state stored at `step`; throws InputError(file, "checkpoints", ...) when
  // there is none or it does not decode to its recorded size and digest.
  std::string load_checkpoint(int64_t step) const;

  std::vector<QuestionnaireAnswer> questionnaire() const;  // ordered by (participant, item)
  TableCounts counts() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace record
