// Benchmarks step their worlds through the one step loop too (sim::run_steps), with empty frames or
// frames from a source, and see each step's result through a callback observer.
#pragma once
#include <cstdint>
#include <functional>

#include "sim/step_loop.hpp"

namespace bench {

using StepFn = sim::StepFn;
using CallbackObserver = sim::CallbackObserver;

// `n` steps with empty frames (fewer if the world becomes unstable); `fn` after each.
inline sim::RunOutcome step_n(sim::World& w, int64_t n, const StepFn& fn = {}) {
  sim::RunLimits lim;
  lim.end_step = w.step_count() + n;
  if (!fn) return sim::run_steps(w, nullptr, {}, lim);
  CallbackObserver obs(fn);
  return sim::run_steps(w, nullptr, {&obs}, lim);
}

}  // namespace bench
