// record::Recorder: the observer that writes a running World into a session database. It sees
// exactly what the world consumed (every sample with its outcome, every malformed line), every
// event, the hash of every step and a checkpoint every `checkpoint_interval` steps.
//
// Step numbering (schemas/session.sql): step k is the k-th call of World::step (0-based); it
// consumes frame k and yields the state with State::step == k + 1. samples.step, events.step and
// hashes.step are k (the hash is of the state after step k); checkpoints.step is State::step of the
// stored state, so checkpoint s is the state after step s - 1 and replay resumes with step s.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "record/session_writer.hpp"
#include "sim/input_source.hpp"
#include "sim/world.hpp"

namespace record {

struct RecorderOptions {
  std::string participant, cohort;
  int64_t attempt = 1;
  int64_t checkpoint_interval = 0;  // steps; 0 = one simulated second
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
  // Final checkpoint and status ('completed', or 'failed:<reason>').
  void finish(const sim::World& world, const std::string& status);

  SessionWriter& writer() { return writer_; }
  int64_t samples() const { return samples_; }
  int64_t rejected() const { return rejected_; }

 private:
  SessionWriter writer_;
  int64_t interval_;
  int64_t samples_ = 0, rejected_ = 0;
  int64_t last_checkpoint_ = -1;
};

// A rejected sample as text for the rejected_samples table (what the world was given).
std::string sample_to_json(const sim::HapticSample& s);

}  // namespace record
