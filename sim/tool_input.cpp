// Sample validation and application (issue 3): the documented, deterministic input rule
// (schemas/sample.schema.json).
//
// Step k consumes the input frame of step k: the samples whose device time falls in
// (step_end_time_us(dt, k - 1), step_end_time_us(dt, k)] (sim/world.hpp; the sources of
// sim/input_source.hpp build the frames). In that frame, per tool:
//   - every sample is validated in arrival order and kept (one SampleOutcome each, for the
//     recorder); the last accepted one is applied (pose, jaw, buttons), the earlier ones are kept
//     but not applied;
//   - a tool with no accepted sample holds its last pose (velocity 0);
//   - a sample is first checked as received, then put on the QuantizedSample grid (1 um, 1e-7,
//     1e-4) and checked again, so the simulator only ever uses grid values;
//   - rejected samples (unknown tool, non-finite number, position beyond 1e9 mm, zero or far from
//     unit quaternion (|norm - 1| > 0.01), jaw outside [0, 1], negative device time, device time
//     before the tool's last accepted sample, pose outside the scene's device workspace) raise a
//     "rejected-sample" event {tool, device_time_us, reason} and change nothing else: the run
//     goes on exactly as without them;
//   - near-unit quaternions are renormalised when applied;
//   - the tool velocity is (new position - old position) / dt, capped at kMaxToolSpeed (a jump
//     between samples is not a motion), and 0 for a tool's first sample (it places the tool without
//     flinging it from its start pose) and in steps without a sample.
#include <cmath>
#include <cstdio>

#include "sim/tool_geometry.hpp"
#include "sim/tools.hpp"

namespace sim {

void init_tools(const Scene& sc, State& s) {
  s.tools.clear();
  for (const ToolSpec& t : sc.tools) {
    ToolState ts;
    ts.position = t.start_position;
    ts.orientation = t.start_orientation;
    init_tool_extra(ts);
    s.tools.push_back(ts);
  }
}

namespace {
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string reject_reason(const ToolContext& ctx, const State& s, const HapticSample& in, int tool) {
  if (tool < 0) return "unknown tool \"" + in.tool + "\"";
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(in.position_mm[k])) return "non-finite number in position_mm";
  const double q[4] = {in.orientation.w, in.orientation.x, in.orientation.y, in.orientation.z};
  for (double v : q)
    if (!std::isfinite(v)) return "non-finite number in orientation_wxyz";
  if (!std::isfinite(in.jaw)) return "non-finite number in jaw";
  for (int k = 0; k < 3; ++k)
    if (std::fabs(in.position_mm[k]) > 1e9) return "position out of range (" + num(in.position_mm[k]) + " mm)";
  const double qn2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (qn2 == 0) return "zero quaternion";
  if (std::fabs(std::sqrt(qn2) - 1.0) > 0.01)
    return "quaternion far from unit length (norm " + num(std::sqrt(qn2)) + ", allowed 0.99 .. 1.01)";
  if (in.jaw < 0 || in.jaw > 1) return "jaw opening outside [0, 1] (" + num(in.jaw) + ")";
  if (in.device_time_us < 0) return "negative device time";
  if (in.device_time_us < s.tools[tool].last_sample_time_us)
    return "device time went backwards (" + std::to_string(in.device_time_us) + " us after " +
           std::to_string(s.tools[tool].last_sample_time_us) + " us)";
  const WorkspaceSpec& w = ctx.scene.workspace;
  if (w.present) {
    const Vec3 p = in.position_mm * 1e-3;
    static const char* axis[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k)
      if (p[k] < w.min[k] || p[k] > w.max[k])
        return std::string("pose outside the device workspace (") + axis[k] + " = " + num(in.position_mm[k]) +
               " mm, allowed " + num(w.min[k] * 1e3) + " .. " + num(w.max[k] * 1e3) + ")";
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
  std::vector<int64_t> accepted_tool(frame.samples.size(), -1);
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
      ev.push_back({s.step, RejectedSampleEvent{raw.tool, raw.device_time_us, why, static_cast<int64_t>(k)}});
      continue;
    }
    out[k].accepted = true;
    // Times within a frame may not go backwards either.
    s.tools[tool].last_sample_time_us = grid[k].device_time_us;
    accepted_tool[k] = tool;
  }
  // Which sample of each tool is applied (sim/input.hpp, applied_samples).
  const std::vector<bool> applied = applied_samples(accepted_tool);
  for (size_t k = 0; k < applied.size(); ++k)
    if (applied[k]) last[static_cast<size_t>(accepted_tool[k])] = static_cast<int>(k);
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
    Vec3 vel = had_sample[t] ? (p - ts.position) / dt : Vec3{};
    const double speed = norm(vel);
    if (speed > kMaxToolSpeed) vel = vel * (kMaxToolSpeed / speed);  // a jump, not a motion
    ts.velocity = vel;
    ts.position = p;
    ts.orientation = qnormalized(g.orientation);
    ts.jaw = g.jaw;
    ts.buttons = g.buttons;
  }
  return out;
}

}  // namespace sim
