#include "sim/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "sim/state.hpp"

namespace sim {

uint32_t limb_split(const State& s) {
  uint32_t split = static_cast<uint32_t>(s.x.size());
  constexpr uint8_t seam = kQuadSeamTop | kQuadSeamBottom;
  for (const Quad& q : s.quads) {
    if (q.limb == 0 || (q.flags & seam)) continue;
    for (uint32_t p : q.p) split = std::min(split, p);
  }
  return split;
}

int resolve_threads(int requested, bool two_parts, size_t particles) {
  if (const char* e = std::getenv("STAPLESIM_THREADS")) {
    if (std::strcmp(e, "1") == 0) return 1;
    if (std::strcmp(e, "2") == 0) return 2;
    // Not a setting this build knows: said once per process (the thread count never changes the
    // result, so the run goes on with the scene's choice).
    static std::atomic<bool> said{false};
    if (*e && !said.exchange(true))
      std::fprintf(stderr, "staplesim: environment variable STAPLESIM_THREADS=%s is not 1 or 2: ignored\n", e);
  }
  if (requested == 1 || requested == 2) return requested;
  return std::thread::hardware_concurrency() >= 2 && two_parts && particles >= kParallelMinParticles ? 2 : 1;
}

}  // namespace sim
