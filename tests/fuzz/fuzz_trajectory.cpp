// libFuzzer target: trajectory files (keyframes and dense sample lists) for the shipped scene,
// parsed and read out frame by frame (at most 3000 steps).
#include "fuzz_common.hpp"
#include "sim/input_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const sim::Scene& sc = fuzz::shipped_scene();
  try {
    auto src = sim::open_trajectory_text(fuzz::bytes(data, size), "fuzz-trajectory.json", sc);
    sim::InputFrame f;
    for (int64_t k = 0; k < 3000 && src->next(k, f); ++k) {
    }
  } catch (const sim::InputError&) {
  }
  return 0;
}
