// The keyframe trajectory the synthetic cohorts are made from (scoring/study_synth.hpp): one track
// of keyframes per tool, its interpolation, and the two time warps every time change goes through
// (applied to all tools at once, so the tools stay in step). scoring/study_synth.cpp reads it from
// the expert file and writes it out; the error models (scoring/study_error_models.hpp) change it.
#pragma once
#include <algorithm>
#include <cstdint>
#include <ios>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "scoring/study_synth.hpp"
#include "sim/scene.hpp"
#include "sim/vec3.hpp"

namespace scoring::synth {

using sim::Quat;
using sim::Vec3;

struct Key {
  int64_t t_us = 0;
  Vec3 pos;  // mm
  Quat q;
  double jaw = 1;
  uint32_t buttons = 0;
};

struct Track {
  std::string name;
  sim::ToolKind kind = sim::ToolKind::Forceps;
  double length_mm = 60;  // fork length: its centre is length / 2 along +x from the heel
  std::string limb;       // stapler forks: the limb the fork is meant for (may be empty)
  std::vector<Key> keys;  // strictly increasing t_us
};

inline Key interp(const Track& tr, int64_t t) {
  const auto& k = tr.keys;
  if (t <= k.front().t_us) { Key r = k.front(); r.t_us = t; return r; }
  if (t >= k.back().t_us) { Key r = k.back(); r.t_us = t; return r; }
  size_t i = 1;
  while (k[i].t_us < t) ++i;
  const Key& a = k[i - 1];
  const Key& b = k[i];
  if (b.t_us == t) return b;
  const double u = static_cast<double>(t - a.t_us) / static_cast<double>(b.t_us - a.t_us);
  Key r;
  r.t_us = t;
  r.pos = a.pos + u * (b.pos - a.pos);
  r.q = sim::nlerp(a.q, b.q, u);
  r.jaw = a.jaw + u * (b.jaw - a.jaw);
  r.buttons = a.buttons;
  return r;
}

// Makes sure the track has a keyframe at t (inside its span); returns its index or -1.
inline int ensure_key(Track& tr, int64_t t) {
  if (t < tr.keys.front().t_us || t > tr.keys.back().t_us) return -1;
  for (size_t i = 0; i < tr.keys.size(); ++i) {
    if (tr.keys[i].t_us == t) return static_cast<int>(i);
    if (tr.keys[i].t_us > t) {
      const Key k = interp(tr, t);
      tr.keys.insert(tr.keys.begin() + static_cast<long>(i), k);
      return static_cast<int>(i);
    }
  }
  return -1;
}

struct Trajectory {
  std::vector<Track> tracks;
  std::vector<std::string> applied;
  SynthErrors errors;
  std::vector<std::pair<int64_t, int64_t>> pauses;  // [start, end] on the final timeline, us

  int64_t end() const {
    int64_t e = 0;
    for (const Track& t : tracks) e = std::max(e, t.keys.back().t_us);
    return e;
  }
  uint32_t buttons_at(int64_t t) const {
    uint32_t b = 0;
    for (const Track& tr : tracks) b |= interp(tr, t).buttons;
    return b;
  }

  // Time warp: at original time T, `dur` of extra time. Tools without an override hold their pose
  // at T; a tool with an override follows its keys (times relative to T, the last one at dur).
  void insert_time(int64_t T, int64_t dur, int override_tool = -1, const std::vector<Key>& inner = {}) {
    for (size_t ti = 0; ti < tracks.size(); ++ti) {
      Track& tr = tracks[ti];
      const int at = ensure_key(tr, T);
      for (Key& k : tr.keys)
        if (k.t_us > T) k.t_us += dur;
      if (at < 0) continue;  // T before the tool's first keyframe: it just starts later; after: nothing
      std::vector<Key> add;
      if (static_cast<int>(ti) == override_tool) {
        for (Key k : inner) { k.t_us += T; add.push_back(k); }
      } else {
        Key hold = tr.keys[static_cast<size_t>(at)];
        hold.t_us = T + dur;
        add.push_back(hold);
      }
      tr.keys.insert(tr.keys.begin() + at + 1, add.begin(), add.end());
    }
  }

  // Time warp: the interval [a, b] shrinks to [a, a + (b - a) * f].
  void compress(int64_t a, int64_t b, int64_t new_len) {
    for (Track& tr : tracks) {
      ensure_key(tr, a);
      ensure_key(tr, b);
      for (Key& k : tr.keys) {
        if (k.t_us > b) k.t_us -= (b - a) - new_len;
        else if (k.t_us > a) k.t_us = a + (k.t_us - a) * new_len / (b - a);  // integer: monotone
      }
      // Integer rounding may merge two keyframes inside the interval: keep the later one.
      std::vector<Key> out;
      for (const Key& k : tr.keys) {
        if (!out.empty() && out.back().t_us >= k.t_us) out.back() = k;
        else out.push_back(k);
      }
      tr.keys = out;
    }
  }
};

inline std::string fmt(double v, int decimals = 2) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(decimals);
  os << v;
  return os.str();
}

inline double secs(int64_t us) { return static_cast<double>(us) * 1e-6; }

}  // namespace scoring::synth
