// Sample validation and application (issue 3): the documented, deterministic input rule.
#include <cmath>
#include <nlohmann/json.hpp>

#include "sim/tools.hpp"

namespace sim {

void init_tools(const Scene& sc, State& s) {
  s.tools.clear();
  for (const ToolSpec& t : sc.tools) {
    ToolState ts;
    ts.position = t.start_position;
    ts.orientation = t.start_orientation;
    s.tools.push_back(ts);
  }
}

namespace {
std::string reject_reason(const ToolContext& ctx, const State& s, const HapticSample& in, int tool) {
  if (tool < 0) return "unknown tool \"" + in.tool + "\"";
  const double vals[8] = {in.position_mm.x, in.position_mm.y, in.position_mm.z, in.orientation.w,
                          in.orientation.x, in.orientation.y, in.orientation.z, in.jaw};
  for (double v : vals)
    if (!std::isfinite(v)) return "non-finite number";
  for (int k = 0; k < 3; ++k)
    if (std::fabs(in.position_mm[k]) > 1e9) return "position out of range";
  const double qn2 = in.orientation.w * in.orientation.w + in.orientation.x * in.orientation.x +
                     in.orientation.y * in.orientation.y + in.orientation.z * in.orientation.z;
  if (qn2 == 0) return "zero quaternion";
  if (std::fabs(std::sqrt(qn2) - 1.0) > 0.01) return "quaternion far from unit length";
  if (in.jaw < 0 || in.jaw > 1) return "jaw opening outside [0, 1]";
  if (in.device_time_us < s.tools[tool].last_sample_time_us) return "device time went backwards";
  const WorkspaceSpec& w = ctx.scene.workspace;
  if (w.present) {
    const Vec3 p = in.position_mm * 1e-3;
    for (int k = 0; k < 3; ++k)
      if (p[k] < w.min[k] || p[k] > w.max[k]) return "pose outside the device workspace";
  }
  return "";
}
}  // namespace

std::vector<SampleOutcome> apply_input(const ToolContext& ctx, State& s, const InputFrame& frame, Events& ev) {
  std::vector<SampleOutcome> out(frame.samples.size());
  std::vector<int> last(s.tools.size(), -1);
  std::vector<bool> had_sample(s.tools.size());
  for (size_t t = 0; t < s.tools.size(); ++t) had_sample[t] = s.tools[t].last_sample_time_us >= 0;
  std::vector<HapticSample> grid(frame.samples.size());
  for (size_t k = 0; k < frame.samples.size(); ++k) {
    const HapticSample& raw = frame.samples[k];
    int tool = -1;
    for (size_t t = 0; t < ctx.scene.tools.size(); ++t)
      if (ctx.scene.tools[t].name == raw.tool) tool = static_cast<int>(t);
    out[k].tool = tool;
    std::string why = reject_reason(ctx, s, raw, tool);
    if (why.empty()) {
      grid[k] = dequantize(quantize(raw), raw.tool);  // the simulator sees only grid values
      why = reject_reason(ctx, s, grid[k], tool);     // rounding may not push a sample out
    }
    if (!why.empty()) {
      out[k].reason = why;
      nlohmann::json p;
      p["tool"] = raw.tool;
      p["device_time_us"] = raw.device_time_us;
      p["reason"] = why;
      ev.push_back({s.step, "rejected-sample", p.dump()});
      continue;
    }
    out[k].accepted = true;
    // A later accepted sample supersedes; times within a frame may not go backwards either.
    s.tools[tool].last_sample_time_us = grid[k].device_time_us;
    last[tool] = static_cast<int>(k);
  }
  const double dt = ctx.scene.dt;
  for (size_t t = 0; t < s.tools.size(); ++t) {
    ToolState& ts = s.tools[t];
    if (last[t] < 0) {
      ts.velocity = {};  // holds its last pose
      continue;
    }
    const HapticSample& g = grid[last[t]];
    out[last[t]].applied = true;
    const Vec3 p = g.position_mm * 1e-3;
    // The first sample of a device places the tool; it does not fling it from its start pose.
    ts.velocity = had_sample[t] ? (p - ts.position) / dt : Vec3{};
    ts.position = p;
    ts.orientation = qnormalized(g.orientation);
    ts.jaw = g.jaw;
    ts.buttons = g.buttons;
  }
  return out;
}

}  // namespace sim
