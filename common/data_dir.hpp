// Where the shipped defaults live (scene, trajectory, scoring configuration): $STAPLESIM_DATA, else
// the source tree's sessions/ folder. Shared by the CLI verbs (cli/) and the benchmarks (bench/),
// which do not include each other's headers. STAPLESIM_DATA_DIR is defined for the executable.
#pragma once
#include <cstdlib>
#include <string>

namespace common {
inline std::string data_dir() {
  const char* e = std::getenv("STAPLESIM_DATA");
  return e && *e ? std::string(e) : std::string(STAPLESIM_DATA_DIR);
}
}  // namespace common
