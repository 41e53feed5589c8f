// What a metric that needs the simulated state implements: it watches one run of the step loop,
// live during `staplesim record` (through cli::run_world's observer) or over a replay
// (scoring::replay_observe). The shape is that of the shared loop's sim::StepObserver-to-be, so the
// observers move over unchanged when the loop does.
#pragma once
#include "sim/world.hpp"

namespace scoring {

class StepObserver {
 public:
  virtual ~StepObserver() = default;
  // Before the first step, with the world at its start state.
  virtual void begin(const sim::World&) {}
  // After every step: the world after the step, the frame it consumed and its result.
  virtual void after_step(const sim::World&, const sim::InputFrame&, const sim::StepResult&) {}
  // After the last step.
  virtual void end(const sim::World&) {}
};

}  // namespace scoring
