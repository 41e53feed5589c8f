// record::Recorder: the observer that writes a running World into a session database. It sees
// exactly what the world consumed (every sample with its outcome, every malformed line), every
// event, the hash of every step and a checkpoint every `checkpoint_interval` steps.
//
// Step numbering (schemas/session.sql): step k is the k-th call of World::step (0-based); it
// consumes frame k and yields the state with State::step == k + 1. samples.step, events.step and
// hashes.step are k (the hash is of the state after step k); checkpoints.step is State::step of the
// stored state, so checkpoint s is the state after step s - 1 and replay resumes with step s.
//
// Threading: the SessionWriter runs on a writer thread (record/writer_thread.hpp). on_step, on the
// simulation thread, only copies the step's samples (on the grid), rejected samples, events and
// the state hash (and, once per checkpoint interval, the serialised state) into a batch; every
// writer batch (batch_steps) or checkpoint the batch is queued for the writer thread, which does
// the inserts, commits and checkpoint encoding. The queue holds at most max_queued_steps; beyond
// that on_step waits (counted in stats().stalls). A write error on the writer thread is rethrown
// (same type and message) by the next on_step or finish; what was committed stays. finish() drains
// the queue, then finishes the file on the calling thread. Without finish() (an exception, a
// destructor) what was handed over is committed and meta.status stays 'recording'.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "record/session_writer.hpp"
#include "record/writer_thread.hpp"
#include "sim/input_source.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"

namespace record {

struct RecorderOptions {
  std::string participant, cohort;
  int64_t attempt = 1;
  std::string study, experience, handedness, device;  // study design meta (SessionMeta)
  bool synthetic = false;
  int64_t checkpoint_interval = 0;  // steps; 0 = one simulated second
  int64_t max_queued_steps = 0;     // writer queue bound in steps; 0 = three checkpoint intervals
  WriterOptions writer;
};

class Recorder {
 public:
  // Creates the file with the scene (text and mesh bytes), the build fingerprint and the initial
  // checkpoint (state before step 0).
  Recorder(const std::string& path, const sim::World& world, const RecorderOptions& options);

  // After every World::step.
  void on_step(const sim::World& world, const sim::InputFrame& frame, const sim::StepResult& result,
               const std::vector<sim::MalformedLine>& malformed);
  // Final checkpoint and status ('completed', or 'failed:<reason>'): drains the writer queue, then
  // marks the file finished (VACUUM, WAL folded in) on the calling thread.
  // `trailing`: malformed lines read after the last step (a live stream's last lines), kept in
  // rejected_samples at step = steps recorded (they arrived after every step).
  void finish(const sim::World& world, const std::string& status,
              const std::vector<sim::MalformedLine>& trailing = {});
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  int64_t samples() const { return samples_; }
  int64_t rejected() const { return rejected_; }
  // Queue and writer-thread figures (writer_cpu_seconds once finish() has joined the thread).
  WriterThreadStats stats() const;

 private:
  void push_batch();

  std::unique_ptr<WriterThread> thread_;
  std::unique_ptr<StepBatch> batch_;
  int64_t batch_steps_;
  int64_t interval_;
  int64_t samples_ = 0, rejected_ = 0;
  int64_t last_checkpoint_ = -1;
  bool finished_ = false;
  WriterThreadStats final_stats_;
};

// The recorder as an observer of sim::run_steps: every step to Recorder::on_step, with the
// malformed lines `src` (may be null) saw since the last step.
class RecordingObserver : public sim::StepObserver {
 public:
  RecordingObserver(Recorder& rec, sim::InputSource* src) : rec_(rec), src_(src) {}
  void after_step(const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) override {
    rec_.on_step(w, f, r, src_ ? src_->take_malformed() : std::vector<sim::MalformedLine>{});
  }

 private:
  Recorder& rec_;
  sim::InputSource* src_;
};

// A rejected sample as text for the rejected_samples table (what the world was given).
std::string sample_to_json(const sim::HapticSample& s);

// A malformed line's bytes as rejected_samples.raw: valid UTF-8 text is kept, a backslash becomes
// "\\", control bytes and bytes that are not UTF-8 become "\xNN"; at most
// sim::budget::kMaxRejectedRawBytes of the line are kept, then "... (N bytes)" says how long it was.
std::string escape_raw_line(const std::string& raw);

}  // namespace record
