// Input sources (sim/input_source.hpp): trajectory files (schemas/trajectory.schema.json) and live
// NDJSON sample streams (schemas/sample.schema.json).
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
#include "sim/input_source.hpp"
#include "sim/json_read.hpp"
#include "sim/world.hpp"

namespace sim {

namespace {

using json = nlohmann::json;
constexpr int64_t kMaxLeadUs = 60'000'000;  // 60 s
const char* const kPosInf = "~staplesim-number-overflow:+inf";
const char* const kNegInf = "~staplesim-number-overflow:-inf";

// ---- JSON text with overflowing numbers ---------------------------------------------------------
// nlohmann refuses numbers beyond the double range (out_of_range.406). Replace every such number
// token (outside strings) by a marker string that the sample reader turns into +-infinity.
std::string tame_overflow(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  size_t i = 0;
  const size_t n = text.size();
  while (i < n) {
    const char c = text[i];
    if (c == '"') {  // copy a string literal with its escapes
      size_t j = i + 1;
      while (j < n && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
      j = std::min(n, j + 1);
      out.append(text, i, j - i);
      i = j;
      continue;
    }
    if (c == '-' || (c >= '0' && c <= '9')) {
      size_t j = i + 1;
      while (j < n && (std::isdigit(static_cast<unsigned char>(text[j])) || text[j] == '.' || text[j] == 'e' ||
                       text[j] == 'E' || text[j] == '+' || text[j] == '-'))
        ++j;
      const std::string tok = text.substr(i, j - i);
      const double v = std::strtod(tok.c_str(), nullptr);
      if (std::isinf(v)) {
        out += '"';
        out += v > 0 ? kPosInf : kNegInf;
        out += '"';
      } else {
        out += tok;
      }
      i = j;
      continue;
    }
    out += c;
    ++i;
  }
  return out;
}

json parse_tolerant(const std::string& text, const std::string& file) {
  try {
    json j = json::parse(text);
    jr::require_unique_keys(text, file);
    return j;
  } catch (const json::out_of_range&) {
    return jr::parse(tame_overflow(text), file);
  } catch (const json::parse_error&) {
    return jr::parse(text, file);  // rethrows as InputError with line and column
  }
}

// ---- Sample objects (dense lists and stream lines) ----------------------------------------------
struct Problem {
  std::string path, what;
};

bool lenient_number(const json& j, double* v) {
  if (j.is_number()) {
    *v = j.get<double>();
    return true;
  }
  if (j.is_string()) {
    const std::string& s = j.get_ref<const std::string&>();
    if (s == kPosInf) { *v = std::numeric_limits<double>::infinity(); return true; }
    if (s == kNegInf) { *v = -std::numeric_limits<double>::infinity(); return true; }
  }
  return false;
}

// Reads one sample object. Values are taken as they are (the world validates them); only the shape
// is checked here. Returns false with the problem (path relative to the object) on a bad shape.
bool read_sample(const json& j, HapticSample* s, Problem* pr) {
  if (!j.is_object()) {
    *pr = {"", "expected a sample object"};
    return false;
  }
  static const char* const kKeys[] = {"t_us", "tool", "position_mm", "orientation_wxyz", "jaw", "buttons"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return it.key() == k; }) ==
        std::end(kKeys)) {
      *pr = {"/" + it.key(), "unknown member (expected t_us, tool, position_mm, orientation_wxyz, jaw, buttons)"};
      return false;
    }
  auto need = [&](const char* k) -> const json* {
    auto it = j.find(k);
    if (it == j.end()) {
      *pr = {"", std::string("missing required member \"") + k + "\""};
      return nullptr;
    }
    return &*it;
  };
  const json* t = need("t_us");
  if (!t) return false;
  if (!t->is_number_integer() || (t->is_number_unsigned() && t->get<uint64_t>() > static_cast<uint64_t>(INT64_MAX))) {
    *pr = {"/t_us", "expected an integer number of microseconds"};
    return false;
  }
  s->device_time_us = t->get<int64_t>();
  if (s->device_time_us < 0) {
    *pr = {"/t_us", "expected a device time >= 0 (microseconds since the session start)"};
    return false;
  }
  const json* tool = need("tool");
  if (!tool) return false;
  if (!tool->is_string()) {
    *pr = {"/tool", "expected the tool name as a string"};
    return false;
  }
  s->tool = tool->get<std::string>();
  const json* p = need("position_mm");
  if (!p) return false;
  if (!p->is_array() || p->size() != 3) {
    *pr = {"/position_mm", "expected an array of 3 numbers"};
    return false;
  }
  for (int k = 0; k < 3; ++k)
    if (!lenient_number((*p)[k], &s->position_mm[k])) {
      *pr = {"/position_mm/" + std::to_string(k), "expected a number"};
      return false;
    }
  s->orientation = Quat{};
  if (auto it = j.find("orientation_wxyz"); it != j.end()) {
    if (!it->is_array() || it->size() != 4) {
      *pr = {"/orientation_wxyz", "expected a quaternion [w, x, y, z] of 4 numbers"};
      return false;
    }
    double q[4];
    for (int k = 0; k < 4; ++k)
      if (!lenient_number((*it)[k], &q[k])) {
        *pr = {"/orientation_wxyz/" + std::to_string(k), "expected a number"};
        return false;
      }
    s->orientation = {q[0], q[1], q[2], q[3]};
  }
  s->jaw = 1.0;
  if (auto it = j.find("jaw"); it != j.end() && !lenient_number(*it, &s->jaw)) {
    *pr = {"/jaw", "expected a number (0 closed .. 1 open)"};
    return false;
  }
  s->buttons = 0;
  if (auto it = j.find("buttons"); it != j.end()) {
    if (!it->is_number_integer() || it->get<int64_t>() < 0 || it->get<int64_t>() > UINT32_MAX) {
      *pr = {"/buttons", "expected an integer in [0, 4294967295] (button bits)"};
      return false;
    }
    s->buttons = static_cast<uint32_t>(it->get<int64_t>());
  }
  return true;
}

// Smallest k >= 0 with step_end_time_us(dt, k) >= t.
int64_t first_step_for(double dt, int64_t t) {
  if (t <= step_end_time_us(dt, 0)) return 0;
  const double dt_us = dt * 1e6;
  int64_t k = std::max<int64_t>(0, static_cast<int64_t>(static_cast<double>(t) / dt_us) - 2);
  while (step_end_time_us(dt, k) < t) ++k;
  while (k > 0 && step_end_time_us(dt, k - 1) >= t) --k;
  return k;
}

// Arrival-order step assignment shared by dense lists and streams.
struct Assigner {
  double dt = 1e-3;
  int64_t step = 0;   // step of the previous sample
  int64_t max_t = 0;  // latest device time so far (0 before the first sample)
  // Returns "" and the step, or why the time cannot be honoured.
  std::string assign(int64_t t, int64_t not_before, int64_t* k) {
    if (t > max_t && t - max_t > kMaxLeadUs)
      return "device time " + std::to_string(t) + " us is more than " + std::to_string(kMaxLeadUs / 1000000) +
             " s after every earlier sample (" + std::to_string(max_t) + " us); device times start at the session start";
    *k = std::max({step, first_step_for(dt, t), not_before});
    step = *k;
    max_t = std::max(max_t, t);
    return "";
  }
};

// ---- Dense sample lists -------------------------------------------------------------------------
class SampleListSource final : public InputSource {
 public:
  SampleListSource(std::vector<HapticSample> samples, std::vector<int64_t> steps)
      : samples_(std::move(samples)), steps_(std::move(steps)) {
    for (const HapticSample& s : samples_) end_ = std::max(end_, s.device_time_us);
  }
  bool next(int64_t k, InputFrame& out) override {
    out.samples.clear();
    while (next_ < samples_.size() && steps_[next_] <= k) out.samples.push_back(samples_[next_++]);
    return !out.samples.empty() || next_ < samples_.size();
  }
  int64_t end_time_us() const override { return end_; }

 private:
  std::vector<HapticSample> samples_;
  std::vector<int64_t> steps_;
  size_t next_ = 0;
  int64_t end_ = -1;
};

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

std::unique_ptr<InputSource> parse_sample_list(const jr::Node& list, const Scene& sc) {
  std::vector<HapticSample> samples;
  std::vector<int64_t> steps;
  Assigner as;
  as.dt = sc.dt;
  for (size_t i = 0; i < list.size(); ++i) {
    const jr::Node n = list.at(i);
    HapticSample s;
    Problem pr;
    if (!read_sample(*n.j, &s, &pr)) throw InputError(*list.file, n.path + pr.path, pr.what);
    int64_t k;
    const std::string why = as.assign(s.device_time_us, 0, &k);
    if (!why.empty()) throw InputError(*list.file, n.path + "/t_us", why);
    samples.push_back(std::move(s));
    steps.push_back(k);
  }
  return std::make_unique<SampleListSource>(std::move(samples), std::move(steps));
}

// ---- Live NDJSON streams ------------------------------------------------------------------------
class StreamSource final : public InputSource {
 public:
  StreamSource(std::istream& in, std::unique_ptr<std::istream> owned, const Scene& sc, std::string name)
      : in_(in), owned_(std::move(owned)), name_(std::move(name)) {
    as_.dt = sc.dt;
    dt_ = sc.dt;
  }
  bool next(int64_t k, InputFrame& out) override {
    out.samples.clear();
    const int64_t end = step_end_time_us(dt_, k);
    while (!eof_ && !(seen_any_ && as_.max_t > end)) read_line(k);
    while (!queue_.empty() && queue_.front().second <= k) {
      out.samples.push_back(std::move(queue_.front().first));
      queue_.pop_front();
    }
    return !out.samples.empty() || !eof_ || !queue_.empty();
  }
  int64_t end_time_us() const override { return -1; }
  std::vector<MalformedLine> take_malformed() override {
    std::vector<MalformedLine> m;
    m.swap(malformed_);
    return m;
  }

 private:
  void read_line(int64_t k) {
    // At most budget::kMaxStreamLineBytes of a line are kept (the rest is skipped): a stream
    // without newlines cannot grow memory without bound.
    std::string line;
    bool too_long = false, got = false;
    std::streambuf* sb = in_.rdbuf();
    for (;;) {
      const int c = sb ? sb->sbumpc() : std::char_traits<char>::eof();
      if (c == std::char_traits<char>::eof()) break;
      got = true;
      if (c == '\n') break;
      if (static_cast<int64_t>(line.size()) < budget::kMaxStreamLineBytes) line += static_cast<char>(c);
      else too_long = true;
    }
    if (!got) {
      eof_ = true;
      return;
    }
    ++line_no_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!too_long && line.find_first_not_of(" \t") == std::string::npos) return;  // blank lines are allowed
    std::string why;
    HapticSample s;
    if (too_long) {
      why = "line longer than " + std::to_string(budget::kMaxStreamLineBytes) + " bytes";
    } else {
      try {
        json j;
        try {
          j = json::parse(line);
        } catch (const json::out_of_range&) {
          j = json::parse(tame_overflow(line));
        }
        if (const std::string dup = jr::duplicate_key_path(line); !dup.empty())
          why = dup + ": duplicate key (the member is given twice)";
        Problem pr;
        if (why.empty() && !read_sample(j, &s, &pr)) why = (pr.path.empty() ? std::string() : pr.path + ": ") + pr.what;
      } catch (const json::exception& e) {
        why = std::string("not valid JSON (") + e.what() + ")";
      }
    }
    int64_t step = 0;
    if (why.empty()) why = as_.assign(s.device_time_us, k, &step);
    if (!why.empty()) {
      std::fprintf(stderr, "%s:%lld: malformed sample line skipped: %s\n", name_.c_str(),
                   static_cast<long long>(line_no_), why.c_str());
      malformed_.push_back({k, line, why});
      return;
    }
    seen_any_ = true;
    queue_.emplace_back(std::move(s), step);
  }

  std::istream& in_;
  std::unique_ptr<std::istream> owned_;
  std::string name_;
  double dt_ = 1e-3;
  Assigner as_;
  bool eof_ = false, seen_any_ = false;
  int64_t line_no_ = 0;
  std::deque<std::pair<HapticSample, int64_t>> queue_;
  std::vector<MalformedLine> malformed_;
};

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
    return std::make_unique<StreamSource>(ref, std::move(f), sc, path);
  }
  std::ostringstream ss;
  ss << f->rdbuf();
  return open_trajectory_text(ss.str(), path, sc);
}

std::unique_ptr<InputSource> open_sample_stream(std::istream& in, const Scene& sc, const std::string& name) {
  return std::make_unique<StreamSource>(in, nullptr, sc, name);
}

}  // namespace sim
