// Instability detection: a non-finite value, a particle faster than the scene's limit or a link
// stretched beyond it stops the run (exit code 4) with the particles and the step named.
#pragma once
#include <string>
#include <vector>

#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

struct StabilityReport {
  bool stable = true;
  std::string reason;              // "non-finite position", "speed", "stretch"
  std::vector<uint32_t> particles; // the first few offenders, in index order
  double value = 0;                // the offending speed (m/s) or stretch ratio
};

StabilityReport check_stability(const Scene& sc, const State& s);

}  // namespace sim
