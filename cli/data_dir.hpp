// Where the shipped defaults live: $STAPLESIM_DATA, else the source tree's sessions/ folder.
#pragma once
#include <cstdlib>
#include <string>

namespace cli {
inline std::string data_dir() {
  const char* e = std::getenv("STAPLESIM_DATA");
  return e && *e ? std::string(e) : std::string(STAPLESIM_DATA_DIR);
}
}  // namespace cli
