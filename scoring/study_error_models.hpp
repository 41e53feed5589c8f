// The seeded error models of the synthetic cohorts: models 1 to 7 of scoring/study_synth.hpp (which
// documents each and the rule they follow), applied to a keyframe trajectory. Computed with + - * /
// sqrt and sim::det only, each model from its own sim::CounterRng stream.
#pragma once
#include <cstdint>

#include "scoring/study_synth_trajectory.hpp"
#include "sim/scene.hpp"

namespace scoring::synth {

// Applies every error model with skill deficit s and seed `seed`, in a fixed order: the plan's
// geometry and timing first (1, 2 and 3, then 4 on the plan's own moves), then what inserts time
// (5, 6), tremor (7) last on the final timeline. Adds to tj.applied, tj.errors and tj.pauses.
void apply_error_models(Trajectory& tj, const sim::Scene& scene, double s, uint64_t seed);

}  // namespace scoring::synth
