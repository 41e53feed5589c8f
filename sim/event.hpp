// Things that happen during a step: grasp, release, insert, lock, fire, split, join,
// rejected-sample, instability ... The payload is a JSON object (as text) so that a new kind or
// field never changes the session format.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace sim {

struct Event {
  int64_t step = 0;
  std::string kind;
  std::string payload;  // JSON object text, canonical (keys sorted, as nlohmann::json::dump())
};
using Events = std::vector<Event>;

}  // namespace sim
