// What a metric that needs the simulated state implements: an observer of the one step loop
// (sim::run_steps), live during `staplesim record --score` or over a replay (scoring::replay_observe).
#pragma once
#include "sim/step_loop.hpp"

namespace scoring {

using StepObserver = sim::StepObserver;

}  // namespace scoring
