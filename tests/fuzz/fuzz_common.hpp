// Shared by the libFuzzer targets: the shipped scene (loaded once) and the catch-what-is-expected
// rule: sim::InputError (a clear message for bad input) is the expected outcome of a bad input;
// anything else escaping, a crash or a sanitizer report is a finding.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "sim/error.hpp"
#include "sim/scene.hpp"

namespace fuzz {

inline const sim::Scene& shipped_scene() {
  static const sim::Scene sc = sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json");
  return sc;
}

inline std::string bytes(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

}  // namespace fuzz
