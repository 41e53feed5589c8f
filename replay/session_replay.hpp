// Re-simulation of a recorded session: the scene rebuilt from the file alone, frames rebuilt from
// the samples table, seeking through checkpoints, and bit-for-bit verification (DESIGN.md 3-4).
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "record/session_reader.hpp"
#include "replay/sample_feed.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"

namespace replay {

// Whether this build can be expected to reproduce a session (DESIGN.md section 3, rule 7).
struct Compatibility {
  bool ok = true;
  std::vector<std::string> problems;  // e.g. "layout hash differs: recorded ..., this build ..."
  std::vector<std::string> notes;     // differences that do not matter (compiler, -O level)
};
Compatibility check_compatibility(const record::SessionReader& r);

// The session's scene, parsed from its embedded JSON with its embedded welded meshes (limb_meshes:
// the arrays the recording simulator used; the mesh importer is not called).
std::shared_ptr<const sim::Scene> scene_of(const record::SessionReader& r);

class Replayer {
 public:
  explicit Replayer(const std::string& path);
  Replayer(const Replayer&) = delete;  // feed_ points at reader_
  Replayer& operator=(const Replayer&) = delete;
  const record::SessionReader& reader() const { return reader_; }
  std::shared_ptr<const sim::Scene> scene() const { return model_->scene_ptr(); }
  // The scene compiled once (sim/model.hpp): every World this replayer makes shares it.
  const std::shared_ptr<const sim::Model>& model() const { return model_; }

  // A world at State::step == step: restored from the latest checkpoint at or before `step` and
  // stepped forward with the recorded samples. step 0 without checkpoints builds from the scene.
  std::unique_ptr<sim::World> world_at(int64_t step);
  // Steps `w` with the recorded frames through sim::run_steps until State::step == to_step (or the
  // end of the recording, or an instability), notifying `observers`.
  sim::RunOutcome advance(sim::World& w, int64_t to_step, const std::vector<sim::StepObserver*>& observers = {});
  // The recorded frame of step k (accepted samples in arrival order).
  sim::InputFrame frame(int64_t k);
  int64_t recorded_steps() const { return steps_; }

 private:
  record::SessionReader reader_;
  std::shared_ptr<const sim::Model> model_;
  int64_t steps_ = 0;
  SampleFeed feed_;  // reads reader_
};

// Bit-for-bit verification (verify below) re-simulates the session from its stored scene (or from
// a checkpoint) with the recorded samples and compares, at every step, the state hash and the
// events with the recorded ones, and at every checkpoint the whole serialised state byte for byte.
//
// Checkpoint segments. The steps [start, end) are cut at the checkpoints into segments
// [c_i, c_{i+1}) (the last one may end at `end` without a checkpoint). A segment is verified on its
// own: the first one starts from the checked start state (the scene's initial state compared byte
// for byte with checkpoint 0, or the restored --from / excerpt checkpoint compared with the recorded
// hash of the step before it), a later one from the state restored from c_i. Every step's hash and
// events are compared; at the end (the chain link) the replayed state must equal checkpoint c_{i+1}
// byte for byte. The chain link is what makes segment i + 1's start trustworthy: a restored World
// steps exactly like one that ran from the start, so the segments together prove what one serial
// replay proves, without resting on the 64-bit hash alone. A chain link that fails after every hash
// matched is reported as a divergence at step c_{i+1} - 1 (the step whose result checkpoint
// c_{i+1} stores), with the differing parts.
//
// Parallel (jobs > 1). Workers (the calling thread and jobs - 1 threads, each with its own
// SessionReader and World, sharing the replayer's immutable sim::Model) take segments from a shared counter in step
// order. The outcome is that of the earliest segment that ends the verification (a divergence, an
// unstable step, an error): segments after it are cancelled (their results could not be reported),
// segments before it always finish. So the report is identical to the serial one (jobs = 1, which
// verifies the segments in order in the calling thread and carries its World over a passed chain
// link instead of restoring): the same first divergent step, steps_checked and events_checked
// (sums over the segments up to and including the failing one), compared checkpoint and differing
// parts. An error (sim::InputError: an unreadable checkpoint) is rethrown when no segment before
// it failed.
//
// Cost per segment besides its steps (60 s expert session, 525 kB states): decoding c_i and
// restoring it (~3.5 ms; the decoded bytes are handed to the chain link of segment i - 1 instead of
// decoding them again), reading the segment's samples (~3 ms for 3000 rows), hashes and events
// (~0.4 ms), serialising the replayed state for the chain link (~0.4 ms): ~7 ms against 1000 steps
// of 0.2-0.4 ms. jobs = 1 carries the World over and only decodes for the chain link.
struct VerifyOptions {
  bool force = false;          // replay even if the build looks incompatible
  int64_t from_step = -1;      // start from the checkpoint at or before this step (-1: from the start)
  double from_time_s = -1;     // the same as a time (s, rounded to a step of the session's dt), if >= 0
  int64_t to_step = -1;        // stop before this step (-1: all recorded steps)
  // Worker threads verifying checkpoint segments in parallel (0: one per hardware thread, or one
  // when running emulated, record::emulation(); never more than there are segments).
  int jobs = 0;
  // Steps verified so far out of the total, after every 1000 steps (summed over the workers) and at
  // the end; called from one thread at a time with `done` increasing.
  std::function<void(int64_t done, int64_t total)> progress;
  // A divergence as soon as a worker finds it (the step and what differed), before the replay goes
  // on to the next checkpoint to name the differing parts. With jobs == 1 it is the first one; with
  // more workers a later segment's may be found first (the report names the earliest). Called from
  // one thread at a time.
  std::function<void(int64_t step, const std::string& what)> on_divergence;
};

struct VerifyReport {
  bool ok = false;
  bool refused = false;                // incompatible build and not forced
  Compatibility compatibility;
  double dt = 0;                       // the session's step (s)
  std::string status;                  // meta.status ('recording': the writer did not finish)
  int64_t recorded_steps = 0;          // meta.steps (checked against the hashes when the file opened)
  int64_t start_step = 0;              // first step replayed
  int64_t steps_checked = 0;
  int64_t events_checked = 0;
  int64_t first_divergent_step = -1;
  std::string divergence;              // what differed first: "hash", "event ..."
  // Parts of the state that differ at the first checkpoint at or after the divergence.
  int64_t compared_checkpoint = -1;
  std::vector<std::string> differing_parts;  // positions, velocities, topology, bindings, tools, ...
  int jobs = 1;                        // workers that verified it
  int64_t segments = 0;                // checkpoint segments in [start_step, end)
};

VerifyReport verify(const std::string& path, const VerifyOptions& options);

// Compares two states part by part; returns the names of the parts that differ (none: the same
// serialised bytes).
std::vector<std::string> differing_parts(const sim::State& a, const sim::State& b);

}  // namespace replay
