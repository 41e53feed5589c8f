// Re-simulation of a recorded session: the scene rebuilt from the file alone, frames rebuilt from
// the samples table, seeking through checkpoints, and bit-for-bit verification (DESIGN.md 3-4).
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "record/session_reader.hpp"
#include "sim/world.hpp"

namespace replay {

// Whether this build can be expected to reproduce a session (DESIGN.md section 3, rule 7).
struct Compatibility {
  bool ok = true;
  std::vector<std::string> problems;  // e.g. "layout hash differs: recorded ..., this build ..."
  std::vector<std::string> notes;     // differences that do not matter (compiler, -O level)
};
Compatibility check_compatibility(const record::SessionReader& r);

// The session's scene, parsed from its embedded JSON with its embedded meshes.
std::shared_ptr<const sim::Scene> scene_of(const record::SessionReader& r);

class Replayer {
 public:
  explicit Replayer(const std::string& path);
  const record::SessionReader& reader() const { return reader_; }
  std::shared_ptr<const sim::Scene> scene() const { return scene_; }

  // A world at State::step == step: restored from the latest checkpoint at or before `step` and
  // stepped forward with the recorded samples. step 0 without checkpoints builds from the scene.
  std::unique_ptr<sim::World> world_at(int64_t step);
  // Steps `w` once with the recorded frame of its current step; returns the result.
  sim::StepResult step(sim::World& w);
  // The recorded frame of step k (accepted samples in arrival order).
  sim::InputFrame frame(int64_t k);
  int64_t recorded_steps() const { return steps_; }

 private:
  void load_samples(int64_t from);
  record::SessionReader reader_;
  std::shared_ptr<const sim::Scene> scene_;
  int64_t steps_ = 0;
  // A window of samples, refilled as replay advances (sessions can hold millions).
  std::vector<record::SampleRow> window_;
  int64_t window_from_ = 0, window_to_ = 0;
};

struct VerifyOptions {
  bool force = false;          // replay even if the build looks incompatible
  int64_t from_step = -1;      // start from the checkpoint at or before this step (-1: from the start)
  int64_t to_step = -1;        // stop before this step (-1: all recorded steps)
  // Worker threads verifying checkpoint segments in parallel (0: one per hardware thread).
  int jobs = 0;
  std::function<void(int64_t done, int64_t total)> progress;
};

struct VerifyReport {
  bool ok = false;
  bool refused = false;                // incompatible build and not forced
  Compatibility compatibility;
  int64_t start_step = 0;              // first step replayed
  int64_t steps_checked = 0;
  int64_t events_checked = 0;
  int64_t first_divergent_step = -1;
  std::string divergence;              // what differed first: "hash", "event ..."
  // Parts of the state that differ at the first checkpoint at or after the divergence.
  int64_t compared_checkpoint = -1;
  std::vector<std::string> differing_parts;  // positions, velocities, topology, bindings, tools, ...
};

VerifyReport verify(const std::string& path, const VerifyOptions& options);

// Compares two states part by part; returns the names of the parts that differ.
std::vector<std::string> differing_parts(const sim::State& a, const sim::State& b);

}  // namespace replay
