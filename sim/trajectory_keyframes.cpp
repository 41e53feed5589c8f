// Keyframe trajectories (schemas/trajectory.schema.json "tools"): per-tool keyframes interpolated to
// the scene's device rate (the rule at the top of sim/trajectory.cpp).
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

namespace sim::input_detail {

namespace {

// ---- Keyframe trajectories ----------------------------------------------------------------------
struct Keyframe {
  int64_t t_us = 0;
  Vec3 position_mm;
  Quat q;
  double jaw = 1;
  uint32_t buttons = 0;
};

struct Track {
  int tool = 0;
  std::string name;
  std::vector<Keyframe> keys;
  std::vector<int64_t> times;  // sample times, increasing
  size_t cursor = 0;           // next sample time to deliver
  size_t seg = 0;              // keyframe segment of the last sample
};

HapticSample sample_at(Track& tr, int64_t t) {
  HapticSample s;
  s.device_time_us = t;
  s.tool = tr.name;
  const std::vector<Keyframe>& K = tr.keys;
  while (tr.seg + 1 < K.size() && K[tr.seg + 1].t_us <= t) ++tr.seg;
  const Keyframe& a = K[tr.seg];
  if (t == a.t_us || tr.seg + 1 == K.size()) {
    s.position_mm = a.position_mm;
    s.orientation = a.q;
    s.jaw = a.jaw;
    s.buttons = a.buttons;
    return s;
  }
  const Keyframe& b = K[tr.seg + 1];
  const double u = static_cast<double>(t - a.t_us) / static_cast<double>(b.t_us - a.t_us);
  const double w = 1.0 - u;
  s.position_mm = a.position_mm * w + b.position_mm * u;
  s.orientation = nlerp(a.q, b.q, u);
  s.jaw = a.jaw * w + b.jaw * u;
  s.buttons = a.buttons;
  return s;
}

class KeyframeSource final : public InputSource {
 public:
  KeyframeSource(std::vector<Track> tracks, double dt) : tracks_(std::move(tracks)), dt_(dt) {
    for (const Track& t : tracks_)
      if (!t.times.empty()) end_ = std::max(end_, t.times.back());
  }
  bool next(int64_t k, InputFrame& out) override {
    out.samples.clear();
    const int64_t end = step_end_time_us(dt_, k);
    struct Item {
      int64_t t;
      size_t track;
      HapticSample s;
    };
    std::vector<Item> items;
    bool remaining = false;
    for (size_t i = 0; i < tracks_.size(); ++i) {
      Track& tr = tracks_[i];
      while (tr.cursor < tr.times.size() && tr.times[tr.cursor] <= end) {
        const int64_t t = tr.times[tr.cursor++];
        items.push_back({t, i, sample_at(tr, t)});
      }
      remaining = remaining || tr.cursor < tr.times.size();
    }
    std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
      return a.t != b.t ? a.t < b.t : a.track < b.track;
    });
    for (Item& it : items) out.samples.push_back(std::move(it.s));
    return !out.samples.empty() || remaining;
  }
  int64_t end_time_us() const override { return end_; }

 private:
  std::vector<Track> tracks_;
  double dt_;
  int64_t end_ = -1;
};

std::vector<int64_t> sample_times(const std::vector<Keyframe>& K, double rate_hz) {
  const double period = 1e6 / rate_hz;
  const int64_t t0 = K.front().t_us, t1 = K.back().t_us;
  std::vector<int64_t> ticks;
  int64_t n = std::max<int64_t>(0, static_cast<int64_t>(static_cast<double>(t0) / period) - 1);
  for (;; ++n) {
    const int64_t t = std::llround(static_cast<double>(n) * period);
    if (t > t1) break;
    if (t >= t0) ticks.push_back(t);
  }
  std::vector<int64_t> keys;
  for (const Keyframe& k : K) keys.push_back(k.t_us);
  std::vector<int64_t> all;
  std::merge(ticks.begin(), ticks.end(), keys.begin(), keys.end(), std::back_inserter(all));
  all.erase(std::unique(all.begin(), all.end()), all.end());
  return all;
}

// A keyframe number: like jr::Node::number, but a number beyond the double range is named as such.
double kf_number(const jr::Node& n, double lo, double hi) {
  double v;
  if (n.j->is_string() && lenient_number(*n.j, &v)) n.fail("number beyond the range of a double");
  return n.number(lo, hi);
}
Vec3 kf_vec3(const jr::Node& n, double lo, double hi) {
  if (!n.j->is_array() || n.j->size() != 3) n.fail("expected an array of 3 numbers");
  return {kf_number(n.at(size_t{0}), lo, hi), kf_number(n.at(1), lo, hi), kf_number(n.at(2), lo, hi)};
}
Quat kf_quat(const jr::Node& n) {
  if (!n.j->is_array() || n.j->size() != 4) n.fail("expected a quaternion [w, x, y, z] of 4 numbers");
  for (size_t k = 0; k < 4; ++k) kf_number(n.at(k), -2, 2);
  return n.quat();
}

std::string tool_list(const Scene& sc) {
  std::string s;
  for (const ToolSpec& t : sc.tools) s += (s.empty() ? "" : ", ") + t.name;
  return s.empty() ? "none" : s;
}

}  // namespace

std::unique_ptr<InputSource> parse_keyframes(const jr::Node& tools, const Scene& sc) {
  tools.require_object();
  std::vector<Track> tracks;
  for (auto it = tools.j->begin(); it != tools.j->end(); ++it) {
    const jr::Node tn{&*it, tools.file, tools.path + "/" + it.key()};
    int tool = -1;
    for (size_t t = 0; t < sc.tools.size(); ++t)
      if (sc.tools[t].name == it.key()) tool = static_cast<int>(t);
    if (tool < 0)
      tn.fail("no tool named \"" + it.key() + "\" in scene \"" + sc.name + "\" (its tools: " + tool_list(sc) + ")");
    tn.only({"keyframes"});
    const jr::Node kfs = tn.at("keyframes");
    if (kfs.size() == 0) kfs.fail("expected at least one keyframe");
    Track tr;
    tr.tool = tool;
    tr.name = it.key();
    Quat q = sc.tools[tool].start_orientation;
    double jaw = 1.0;
    for (size_t i = 0; i < kfs.size(); ++i) {
      const jr::Node k = kfs.at(i);
      k.only({"t_s", "position_mm", "orientation_wxyz", "jaw", "buttons"});
      Keyframe f;
      const jr::Node ts = k.at("t_s");
      const double t_s = kf_number(ts, 0, 1e6);
      f.t_us = std::llround(t_s * 1e6);
      if (f.t_us > budget::kMaxTrajectoryUs)
        ts.fail("keyframe at " + std::to_string(t_s) + " s: a trajectory may last at most " +
                std::to_string(budget::kMaxTrajectoryUs / 1'000'000) + " s (budget)");
      if (!tr.keys.empty() && f.t_us <= tr.keys.back().t_us)
        ts.fail("keyframe times must be strictly increasing (" + std::to_string(f.t_us) + " us after " +
                std::to_string(tr.keys.back().t_us) + " us)");
      f.position_mm = kf_vec3(k.at("position_mm"), -1e6, 1e6);
      if (sc.workspace.present) {
        const Vec3 p = f.position_mm * 1e-3;
        for (int a = 0; a < 3; ++a)
          if (p[a] < sc.workspace.min[a] || p[a] > sc.workspace.max[a])
            k.at("position_mm").fail("keyframe position outside the scene's device workspace");
      }
      if (k.has("orientation_wxyz")) q = kf_quat(k.at("orientation_wxyz"));
      f.q = q;
      if (k.has("jaw")) jaw = kf_number(k.at("jaw"), 0, 1);
      f.jaw = jaw;
      f.buttons = k.has("buttons") ? static_cast<uint32_t>(k.at("buttons").integer(0, UINT32_MAX)) : 0u;
      tr.keys.push_back(f);
    }
    {
      // The interpolated samples are allocated up front: bounded by the budget first.
      const double ticks = static_cast<double>(tr.keys.back().t_us - tr.keys.front().t_us) * 1e-6 * sc.device_rate_hz;
      if (ticks > static_cast<double>(budget::kMaxSamplesPerTrack))
        kfs.fail("the keyframes span " + std::to_string(ticks / sc.device_rate_hz) + " s at " +
                 std::to_string(sc.device_rate_hz) + " Hz: " + std::to_string(static_cast<int64_t>(ticks)) +
                 " samples, over the budget of " + std::to_string(budget::kMaxSamplesPerTrack) + " per tool");
    }
    tr.times = sample_times(tr.keys, sc.device_rate_hz);
    tracks.push_back(std::move(tr));
  }
  std::sort(tracks.begin(), tracks.end(), [](const Track& a, const Track& b) { return a.tool < b.tool; });
  return std::make_unique<KeyframeSource>(std::move(tracks), sc.dt);
}

}  // namespace sim::input_detail
