#include "sim/input.hpp"

#include <cmath>

namespace sim {

QuantizedSample quantize(const HapticSample& s) {
  QuantizedSample q;
  q.device_time_us = s.device_time_us;
  const double p[3] = {s.position_mm.x, s.position_mm.y, s.position_mm.z};
  for (int k = 0; k < 3; ++k) q.pos_um[k] = std::llround(p[k] * kPositionQuantumPerMm);
  const double o[4] = {s.orientation.w, s.orientation.x, s.orientation.y, s.orientation.z};
  for (int k = 0; k < 4; ++k) q.quat[k] = static_cast<int32_t>(std::lround(o[k] * kQuatQuantum));
  q.jaw = static_cast<int32_t>(std::lround(s.jaw * kJawQuantum));
  q.buttons = s.buttons;
  return q;
}

HapticSample dequantize(const QuantizedSample& q, const std::string& tool) {
  HapticSample s;
  s.device_time_us = q.device_time_us;
  s.tool = tool;
  s.position_mm = {q.pos_um[0] / kPositionQuantumPerMm, q.pos_um[1] / kPositionQuantumPerMm,
                   q.pos_um[2] / kPositionQuantumPerMm};
  s.orientation = {q.quat[0] / kQuatQuantum, q.quat[1] / kQuatQuantum, q.quat[2] / kQuatQuantum,
                   q.quat[3] / kQuatQuantum};
  s.jaw = q.jaw / kJawQuantum;
  s.buttons = q.buttons;
  return s;
}

std::vector<bool> applied_samples(const std::vector<int64_t>& tools) {
  std::vector<bool> applied(tools.size(), false);
  for (size_t i = 0; i < tools.size(); ++i) {
    if (tools[i] < 0) continue;
    bool last = true;
    for (size_t j = i + 1; j < tools.size() && last; ++j) last = tools[j] != tools[i];
    applied[i] = last;
  }
  return applied;
}

}  // namespace sim
