// Runs step observers over a replay of a recorded session: from step 0 (the scene's start state)
// with the recorded samples, through every recorded step.
#pragma once
#include <string>
#include <vector>

#include "scoring/step_observer.hpp"

namespace scoring {

// Returns the number of steps replayed. Throws sim::InputError for an unreadable session.
int64_t replay_observe(const std::string& path, const std::vector<StepObserver*>& observers);

}  // namespace scoring
