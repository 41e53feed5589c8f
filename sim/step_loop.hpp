// The one step loop (DESIGN.md section 1): every consumer (run, record, demo, render, export at a
// time, excerpt, verify, scoring) drives World::step through sim::run_steps and watches it with
// StepObservers; nothing else loops over World::step. The observers see the world read-only.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "sim/input_source.hpp"
#include "sim/world.hpp"

namespace sim {

class StepObserver {
 public:
  virtual ~StepObserver() = default;
  // Before the first step of this run, with the world as it starts.
  virtual void begin(const World&) {}
  // After every step: the world after it, the frame it consumed and its result.
  virtual void after_step(const World&, const InputFrame&, const StepResult&) {}
  // After the last step of this run (also after an instability or a stop).
  virtual void end(const World&) {}
  // Asked after every step: true ends the run there (e.g. a verifier that found a divergence).
  virtual bool done() const { return false; }
};

struct RunLimits {
  // Run while world.step_count() < end_step; -1: until the source ends (without a source: no step).
  // With an end step, a source that has ended gives empty frames up to it.
  int64_t end_step = -1;
  std::function<bool()> stop;  // optional, asked before every step (SIGINT, cancellation)
};

struct RunOutcome {
  int64_t steps = 0;            // steps taken by this call
  bool stable = true;           // false: the last step was unstable (the world has stopped)
  bool source_ended = false;    // the source ran out (end_step = -1)
  bool stopped = false;         // limits.stop said so
  bool observer_done = false;   // an observer's done() said so
};

// Steps `world` with frames from `src` (may be null: empty frames), notifying `observers` in order.
// A world that has stopped (instability) is not stepped.
RunOutcome run_steps(World& world, InputSource* src, const std::vector<StepObserver*>& observers,
                     const RunLimits& limits);

}  // namespace sim
