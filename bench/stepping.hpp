// Benchmarks step their worlds through the one step loop too (sim::run_steps), with empty frames or
// frames from a source, and see each step's result through a callback observer.
#pragma once
#include <cstdint>
#include <functional>

#include "sim/step_loop.hpp"

namespace bench {

using StepFn = std::function<void(const sim::World&, const sim::InputFrame&, const sim::StepResult&)>;

// Calls `fn` after every step; `stop_after` (optional) ends the run after the step it returns true for.
class CallbackObserver : public sim::StepObserver {
 public:
  explicit CallbackObserver(StepFn fn, std::function<bool()> stop_after = {})
      : fn_(std::move(fn)), stop_after_(std::move(stop_after)) {}
  void after_step(const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) override {
    if (fn_) fn_(w, f, r);
  }
  bool done() const override { return stop_after_ && stop_after_(); }

 private:
  StepFn fn_;
  std::function<bool()> stop_after_;
};

// `n` steps with empty frames (fewer if the world becomes unstable); `fn` after each.
inline sim::RunOutcome step_n(sim::World& w, int64_t n, const StepFn& fn = {}) {
  sim::RunLimits lim;
  lim.end_step = w.step_count() + n;
  if (!fn) return sim::run_steps(w, nullptr, {}, lim);
  CallbackObserver obs(fn);
  return sim::run_steps(w, nullptr, {&obs}, lim);
}

}  // namespace bench
