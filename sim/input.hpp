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

// Samples live on a fixed grid (DESIGN.md section 4: compact, exact storage): position in whole
// micrometres, quaternion components in units of 1e-7, jaw in units of 1e-4. Every sample is put on
// the grid before validation and use, so the simulator only ever sees values that the session file
// stores exactly as integers. (A Geomagic Touch resolves about 55 um; the grid loses nothing real.)
inline constexpr double kPositionQuantumPerMm = 1000.0;   // 1 um
inline constexpr double kQuatQuantum = 1e7;
inline constexpr double kJawQuantum = 1e4;
struct QuantizedSample {
  int64_t device_time_us = 0;
  int64_t pos_um[3] = {0, 0, 0};
  int32_t quat[4] = {10000000, 0, 0, 0};  // w x y z, units of 1e-7
  int32_t jaw = 10000;                    // units of 1e-4
  uint32_t buttons = 0;
};
// Round to the grid (requires finite inputs of sane magnitude: the checks of reject_reason in
// sim/tool_input.cpp come first).
QuantizedSample quantize(const HapticSample& s);
// Back to doubles: the exact values the simulator uses. tool name is not part of the grid.
HapticSample dequantize(const QuantizedSample& q, const std::string& tool);

// Every sample whose device time falls in (t_{step-1}, t_step], in arrival order. The last valid
// sample per tool is applied; every one is kept for the recorder.
struct InputFrame {
  std::vector<HapticSample> samples;
};

// The applied-sample rule, written once: of the accepted samples of a frame, in arrival order, the
// last one of each tool is the one applied (pose, jaw, buttons); the earlier ones are kept but not
// applied. tools[i] is the tool of sample i (any id), or -1 for a sample that was not accepted;
// the result says per sample whether it is applied. Used by the simulator (sim/tool_input.cpp) and
// by the session reader (record/session_reader.cpp, whose samples rows are the accepted samples);
// the SQL view samples_full (schemas/session.sql) states the same rule: max(seq) per step and tool.
std::vector<bool> applied_samples(const std::vector<int64_t>& tools);

}  // namespace sim
