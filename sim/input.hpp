// Haptic samples and the input frame that one step consumes (issue 3; schemas/sample.schema.json).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "sim/vec3.hpp"

namespace sim {

struct HapticSample {
  int64_t device_time_us = 0;  // device clock, integer microseconds
  std::string tool;            // tool name as declared in the scene
  Vec3 position_mm;            // as the device reports it: millimetres, world frame
  Quat orientation;            // unit quaternion (w, x, y, z)
  double jaw = 1.0;            // 0 = closed, 1 = open
  uint32_t buttons = 0;        // bit 0 = fire (stapler), others free
};

// Every sample whose device time falls in (t_{step-1}, t_step], in arrival order. The last valid
// sample per tool is applied; every one is kept for the recorder.
struct InputFrame {
  std::vector<HapticSample> samples;
};

}  // namespace sim
