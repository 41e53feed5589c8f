#include "sim/parallel.hpp"

#include <cstdlib>
#include <cstring>

namespace sim {

int resolve_threads(int requested, bool two_parts, size_t particles) {
  if (const char* e = std::getenv("STAPLESIM_THREADS")) {
    if (std::strcmp(e, "1") == 0) return 1;
    if (std::strcmp(e, "2") == 0) return 2;
  }
  if (requested == 1 || requested == 2) return requested;
  return std::thread::hardware_concurrency() >= 2 && two_parts && particles >= kParallelMinParticles ? 2 : 1;
}

}  // namespace sim
