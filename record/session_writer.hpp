// Writes one session database (DESIGN.md section 4; format: schemas/session.sql).
//
// Durability: WAL journal, synchronous = NORMAL, rows accumulate in one open transaction that is
// committed when it covers `batch_steps` ended steps, right after every checkpoint, and at finish.
// meta.status = 'recording' is committed at creation. A killed process therefore leaves a valid
// database holding every committed batch, marked 'recording' (not completed); a power loss may
// also lose the last batches since the last WAL checkpoint, but never corrupts the file.
//
// Storage (format 2): a sample's device time is stored relative to the end of its step's input
// window (meta.dt_us) and its applied flag is not stored (derived: the last sample of its tool in its
// step); the hashes of consecutive steps are packed into one hash_runs row per committed batch.
//
// One writer per file, used by one thread at a time; not thread-safe by itself (record::Recorder
// drives it from its writer thread, see record/writer_thread.hpp). SQLite errors while writing
// (disk full, I/O) and misuse (a duplicate (step, seq), a step after it ended, a hash step not
// after the previous one) throw std::runtime_error / std::logic_error.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "record/session_types.hpp"
#include "sim/event.hpp"
#include "sim/input.hpp"

namespace record {

struct WriterOptions {
  bool overwrite = false;       // replace an existing file (and its -wal/-shm) instead of refusing
  int64_t batch_steps = 100;    // ended steps per committed transaction (100 = 0.1 s at dt = 1 ms)
  CheckpointEncoding checkpoint_encoding = CheckpointEncoding::Compact;
  // Compact: a self-contained checkpoint (keyframe) at least every this many checkpoints; the ones
  // between are deltas against it (decoding any checkpoint costs at most two inflates). A new
  // keyframe also starts when the state's length changes (split, join) or a delta would not be
  // clearly smaller than a keyframe. Measured on the default scene: a delta grows slowly with the
  // age of its base (32.8 KB against a keyframe 1 s old, 40.5 KB against one 29 s old; a keyframe
  // is ~217 KB), so a keyframe a minute is cheaper than one every 30 s. (In the shipped 60 s
  // session all 4 keyframes come from length changes: the initial state, split, join, split.)
  int keyframe_every = 60;
  // finish(): VACUUM the file, repacking b-tree pages that in-order appends leave ~88 % full
  // (format 2, synthetic minute of three tools: samples 6.89 -> 6.07 MB, the file 10.74 -> 9.92 MB
  // per simulated minute, for 0.23 s more at finish).
  bool vacuum_on_finish = true;
};

class SessionWriter {
 public:
  // Creates `path` (refusing an existing file unless options.overwrite, or a path that cannot be
  // created: sim::InputError) with the
  // schema, meta (including the build fingerprint of this build, status 'recording') and the
  // meshes, all committed before returning.
  static SessionWriter create(const std::string& path, const SessionMeta& meta, const WriterOptions& options = {});

  // Without finish(): commits what was added and closes; meta.status stays 'recording'.
  ~SessionWriter();
  SessionWriter(SessionWriter&&) noexcept;
  SessionWriter& operator=(SessionWriter&&) noexcept;

  // Rows of step `step`; a step must not have ended yet (end_step). (step, seq) is unique per
  // table; seq is the arrival order within the step, shared by samples and rejected samples.
  // (Whether a sample was applied is not an argument: the format derives it, see above.)
  void add_sample(int64_t step, int32_t seq, const std::string& tool, const sim::QuantizedSample& q);
  void add_rejected(int64_t step, int32_t seq, const std::string& tool, const std::string& raw,
                    const std::string& reason);
  void add_event(const sim::Event& e, int32_t seq);
  // Steps strictly increase from one call to the next (consecutive ones share a hash_runs row).
  void add_hash(int64_t step, uint64_t hash);
  // Stores the serialised state after `step` (opaque bytes, e.g. sim::serialize_state) and commits.
  void add_checkpoint(int64_t step, const std::string& state);
  void add_checkpoint(int64_t step, const std::string& state, CheckpointEncoding encoding);
  // Answers may also be attached to a finished file: attach_questionnaire below.
  void add_questionnaire(const QuestionnaireAnswer& a);

  // Marks `step` as fully recorded (steps end in increasing order); commits when the batch is due.
  void end_step(int64_t step);
  // Commits now.
  void commit();
  // Sets meta.status ('completed', or 'failed:<reason>'), finished_utc, steps and the row counts,
  // commits, then (best effort) VACUUMs, folds the WAL into the file, leaves it in rollback-journal
  // mode and closes.
  void finish(const std::string& status = "completed");
  // After a write error: rolls back the open batch and closes without writing anything more (what
  // was committed stays; meta.status stays 'recording'). Never throws.
  void abandon() noexcept;

  const std::string& path() const;
  int64_t commits() const;        // transactions committed so far, creation included
  int64_t steps_recorded() const;  // end_step calls so far
  bool finished() const;

 private:
  struct Impl;
  explicit SessionWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Adds questionnaire answers to an existing session file (validated like SessionReader does), in
// one transaction: all or nothing. Bad answers (scale not 5 or 7, answer outside 1..scale, empty
// participant or item, an answer already recorded) throw sim::InputError naming `answers_file`
// (or `path` when empty) and nothing is written. `meta` key/value pairs (e.g. the instrument's id and
// version) are written in the same transaction.
void attach_questionnaire(const std::string& path, const std::vector<QuestionnaireAnswer>& answers,
                          const std::string& answers_file = "",
                          const std::vector<std::pair<std::string, std::string>>& meta = {});

// Throws sim::InputError(file, "questionnaire", ...) if `a` is not a valid answer.
void validate_answer(const QuestionnaireAnswer& a, const std::string& file);

}  // namespace record
