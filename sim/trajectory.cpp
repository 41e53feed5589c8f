// Opening input sources (sim/input_source.hpp): trajectory files (schemas/trajectory.schema.json:
// keyframes, sim/trajectory_keyframes.cpp, or a dense sample list, sim/trajectory_samples.cpp) and
// live NDJSON sample streams (schemas/sample.schema.json, sim/sample_stream.cpp); what they share is
// in sim/input_parsing.cpp.
//
// Frames. Samples are taken in arrival order (file order, line order). Sample i goes to step
//   k_i = max(k_{i-1}, first step k with step_end_time_us(dt, k) >= t_i)      (k_{-1} = 0)
// i.e. to the step whose interval holds its device time, except that a sample never overtakes one
// that arrived before it: a late sample (its time already past) goes with its predecessor, where the
// world sees it and, if it is older than its tool's last sample, rejects it as going backwards. A
// live stream realises exactly this rule: next(k) reads lines until it has seen a sample later than
// step_end_time_us(dt, k), or the end of the stream, and delivers the samples assigned to steps
// <= k; at the end of the stream the remaining samples are delivered at their steps and next
// returns false once nothing is left. Same bytes in, same frames out.
//
// A device time more than kMaxLeadUs after every earlier sample (or after 0 for the first sample)
// cannot be honoured (it would stall the stream) and is refused at the source: an InputError in a
// file, a malformed line in a live stream. Device times start at the session start (0).
//
// Keyframe trajectories are interpolated per tool at the scene's device rate: sample times are the
// device ticks round(n * 1e6 / rate_hz) us within [first keyframe, last keyframe], plus every
// keyframe time; position and jaw linear, orientation nlerp, buttons held from a keyframe until the
// next one; at a keyframe time the sample is that keyframe exactly. Within a step, samples are
// ordered by time, then by tool order in the scene.
//
// Numbers too large for a double (1e999) are not rejected by the JSON reader here: they become
// +-infinity, reach the world in a dense sample list or stream, and are rejected there as
// non-finite. NaN and Infinity spelled out are not JSON: a line holding them is malformed.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "sim/budget.hpp"
#include "sim/error.hpp"
#include "sim/input_file.hpp"
#include "sim/input_parsing.hpp"
#include "sim/world.hpp"

namespace sim {

using namespace input_detail;

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

std::unique_ptr<InputSource> open_trajectory_text(const std::string& text, const std::string& name, const Scene& sc) {
  json doc;
  try {
    doc = parse_tolerant(text, name);
  } catch (const json::exception& e) {
    throw InputError(name, "", std::string("not valid JSON (") + e.what() + ")");
  }
  const jr::Node r = jr::root(doc, name);
  r.only({"staplesim_trajectory", "scene", "description", "generator", "tools", "samples"});
  if (r.at("staplesim_trajectory").integer(1, 1) != 1) r.fail("unsupported trajectory version");
  if (r.has("scene")) {
    const std::string s = r.at("scene").string();
    if (s != sc.name) r.at("scene").fail("trajectory made for scene \"" + s + "\", this scene is \"" + sc.name + "\"");
  }
  if (r.has("description")) r.at("description").string();
  if (r.has("generator")) r.at("generator").string();
  if (r.has("tools") == r.has("samples")) r.fail("expected exactly one of \"tools\" (keyframes) or \"samples\" (a dense list)");
  if (r.has("tools")) return parse_keyframes(r.at("tools"), sc);
  return parse_sample_list(r.at("samples"), sc);
}

std::unique_ptr<InputSource> open_trajectory(const std::string& path, const Scene& sc) {
  check_input_file(path, budget::kMaxJsonFileBytes, "trajectory");  // regular, bounded (sim/input_file.hpp)
  auto f = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*f) throw InputError(path, "", "cannot open the trajectory file");
  if (ends_with(path, ".ndjson") || ends_with(path, ".jsonl")) {
    std::istream& ref = *f;
    return make_stream_source(ref, std::move(f), sc, path);
  }
  std::ostringstream ss;
  ss << f->rdbuf();
  return open_trajectory_text(ss.str(), path, sc);
}

std::unique_ptr<InputSource> open_sample_stream(std::istream& in, const Scene& sc, const std::string& name) {
  return make_stream_source(in, nullptr, sc, name);
}

}  // namespace sim
