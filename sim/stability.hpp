// Instability detection: a non-finite value, a particle faster than the scene's limit, a link
// stretched beyond it, or a stretch link strained beyond the tissue's failure strain
// (stability.max_strain) stops the run (exit code 4) with the particles, the step and a remedy
// named. World::step adds the energy check (stability.energy_check) and reports CG at its cap.
#pragma once
#include <string>
#include <vector>

#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

class Parallel;

struct StabilityReport {
  bool stable = true;
  std::string reason;              // "non-finite position", "speed", "stretch"
  std::vector<uint32_t> particles; // the first few offenders, in index order
  double value = 0;                // the offending speed (m/s) or stretch ratio
  std::string remedy;              // what to change in the scene (shown with the reason)
  bool cg_capped = false;          // the implicit solver stopped at its iteration cap this step
};

// `par`: the implicit integrator's worker (sim/parallel.hpp); the fast path's two halves run on it.
StabilityReport check_stability(const Scene& sc, const State& s, Parallel* par = nullptr);

}  // namespace sim
