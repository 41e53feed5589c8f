// The one step loop (DESIGN.md section 1): every consumer (run, record, demo, render, export at a
// time, excerpt, verify, scoring) drives World::step through sim::run_steps and watches it with
// StepObservers; nothing else loops over World::step. The observers see the world read-only.
#pragma once
#include <cstdint>
#include <functional>
#include <utility>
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

// Calls `fn` after every step; `stop_after` (optional) ends the run after the step it returns true
// for. For benches and tests that watch a run with a lambda.
using StepFn = std::function<void(const World&, const InputFrame&, const StepResult&)>;
class CallbackObserver : public StepObserver {
 public:
  explicit CallbackObserver(StepFn fn, std::function<bool()> stop_after = {})
      : fn_(std::move(fn)), stop_after_(std::move(stop_after)) {}
  void after_step(const World& w, const InputFrame& f, const StepResult& r) override {
    if (fn_) fn_(w, f, r);
  }
  bool done() const override { return stop_after_ && stop_after_(); }

 private:
  StepFn fn_;
  std::function<bool()> stop_after_;
};

// Given frames as a source: frames[i] for the i-th step taken from it, then the source has ended.
class FrameList : public InputSource {
 public:
  explicit FrameList(std::vector<InputFrame> frames) : frames_(std::move(frames)) {}
  bool next(int64_t, InputFrame& out) override {
    if (i_ >= frames_.size()) return false;
    out = frames_[i_++];
    return true;
  }
  int64_t end_time_us() const override { return -1; }

 private:
  std::vector<InputFrame> frames_;
  size_t i_ = 0;
};

// Steps `world` with frames from `src` (may be null: empty frames), notifying `observers` in order.
// A world that has stopped (instability) is not stepped.
RunOutcome run_steps(World& world, InputSource* src, const std::vector<StepObserver*>& observers,
                     const RunLimits& limits);

}  // namespace sim
