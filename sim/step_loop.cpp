#include "sim/step_loop.hpp"

namespace sim {

RunOutcome run_steps(World& world, InputSource* src, const std::vector<StepObserver*>& observers,
                     const RunLimits& limits) {
  RunOutcome out;
  for (StepObserver* o : observers) o->begin(world);
  InputFrame frame;
  while (!world.stopped()) {
    const int64_t k = world.step_count();
    if (limits.end_step >= 0 && k >= limits.end_step) break;
    if (limits.end_step < 0 && !src) break;
    if (limits.stop && limits.stop()) {
      out.stopped = true;
      break;
    }
    frame.samples.clear();
    if (src && !src->next(k, frame) && limits.end_step < 0) {
      out.source_ended = true;
      break;
    }
    const StepResult r = world.step(frame);
    ++out.steps;
    bool done = false;
    for (StepObserver* o : observers) {
      o->after_step(world, frame, r);
      done = done || o->done();
    }
    if (!r.stable) {
      out.stable = false;
      break;
    }
    if (done) {
      out.observer_done = true;
      break;
    }
  }
  for (StepObserver* o : observers) o->end(world);
  return out;
}

}  // namespace sim
