// Haptic input (issue 3): the documented input rule (schemas/sample.schema.json, sim/tool_input.cpp),
// bad-sample rejection without side effects, device rates vs the step, and live NDJSON streams
// (sim/trajectory.cpp): malformed lines, blocking reads, end of stream.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "sim/error.hpp"
#include "sim/input_source.hpp"
#include "sim/tool_geometry.hpp"
#include "sim/world.hpp"

namespace {

using sim::HapticSample;
using sim::InputFrame;
using sim::Quat;
using sim::Vec3;
using nlohmann::json;

// One limb on a table with a forceps and the device workspace of the default scene.
std::shared_ptr<const sim::Scene> scene() {
  static const std::shared_ptr<const sim::Scene> sc = [] {
    const json j = {
        {"staplesim_scene", 1},
        {"name", "input_test"},
        {"dt_s", 0.001},
        {"integrator", {{"type", "symplectic_euler"}}},
        {"gravity_mm_s2", {0, 0, 0}},
        {"table", {{"height_mm", 0}}},
        {"device", {{"rate_hz", 1000}, {"workspace_mm", {{"min", {-250, -200, -50}}, {"max", {250, 200, 250}}}}}},
        {"limbs",
         {{{"name", "A"},
           {"mesh", {{"tube", {{"length_mm", 60}, {"diameter_mm", 20}, {"around", 16}, {"along", 12}}}}},
           {"position_mm", {0, 0, 12}},
           {"orientation_wxyz", {0.5, 0.5, 0.5, 0.5}},
           {"grid", {{"layers", 8}, {"particles_per_layer", 12}, {"rings", 2}}},
           {"mass_g", 8},
           {"stretch", {{"stiffness_N_per_m", 10}, {"damping_N_s_per_m", 0.01}}},
           {"pinned_layers", {7}}}}},
        {"tools",
         {{{"name", "forceps"}, {"kind", "forceps"}, {"grasp_stiffness_N_per_m", 20}, {"grasp_damping_N_s_per_m", 0.02},
           {"start_position_mm", {-30, 0, 40}}}}}};
    return std::make_shared<const sim::Scene>(sim::parse_scene(j.dump(), "input_test.json", "."));
  }();
  return sc;
}

HapticSample smp(int64_t t, const Vec3& pos_mm, double jaw = 1.0, const Quat& q = {}, const std::string& tool = "forceps") {
  HapticSample s;
  s.device_time_us = t;
  s.tool = tool;
  s.position_mm = pos_mm;
  s.orientation = q;
  s.jaw = jaw;
  return s;
}

// The valid motion (so the compared runs do something): the open forceps slides over the top of the
// limb's open end (top particle at (0, 0, 22) mm), closes on it, and lifts it 8 mm.
HapticSample valid_at(int k) {
  const int64_t t = k * 1000 + 500;
  if (k < 100) return smp(t, {-30 + 16 * (k / 100.0), 0, 22}, 1.0);
  if (k < 200) return smp(t, {-14, 0, 22}, 1.0 - (k - 100) / 100.0);
  return smp(t, {-14, 0, 22 + 8 * ((k - 200) / 100.0)}, 0.0);
}

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

struct Bad {
  HapticSample s;
  const char* reason;  // expected prefix
};

}  // namespace

// Every kind of bad sample is rejected with its reason, each with a "rejected-sample" event; the
// run's state hash at every step is that of the same run without them.
TEST(Input, BadSamplesAreRejectedAndChangeNothing) {
  const double h = std::sqrt(0.5);
  std::vector<std::pair<int, Bad>> bad = {
      {10, {smp(10500, {0, 0, 30}, 1, {}, "scalpel"), "unknown tool \"scalpel\""}},
      {20, {smp(20500, {kNaN, 0, 30}), "non-finite number in position_mm"}},
      {30, {smp(30500, {0, 0, 30}, 1, {kInf, 0, 0, 0}), "non-finite number in orientation_wxyz"}},
      {40, {smp(40500, {0, 0, 30}, kNaN), "non-finite number in jaw"}},
      {50, {smp(50500, {0, -kInf, 30}), "non-finite number in position_mm"}},
      {60, {smp(60500, {2e9, 0, 30}), "position out of range"}},
      {70, {smp(70500, {0, 0, 30}, 1, {0, 0, 0, 0}), "zero quaternion"}},
      {80, {smp(80500, {0, 0, 30}, 1, {1.5 * h, 0, 0, 1.5 * h}), "quaternion far from unit length"}},
      {90, {smp(90500, {0, 0, 30}, 1, {0.98, 0, 0, 0}), "quaternion far from unit length"}},
      {100, {smp(100500, {0, 0, 30}, 1.5), "jaw opening outside [0, 1]"}},
      {110, {smp(110500, {0, 0, 30}, -0.01), "jaw opening outside [0, 1]"}},
      {120, {smp(-5, {0, 0, 30}), "negative device time"}},
      {130, {smp(129000, {0, 0, 30}), "device time went backwards"}},  // before step 129's sample
      {140, {smp(140500, {300, 0, 30}), "pose outside the device workspace"}},
      {150, {smp(150500, {0, 0, -60}), "pose outside the device workspace"}},
  };
  sim::World clean(scene()), dirty(scene());
  int rejected = 0, grasps = 0;
  for (int k = 0; k < 300; ++k) {
    InputFrame fc, fd;
    fc.samples.push_back(valid_at(k));
    // Odd steps: the bad sample arrives before the valid one, even steps after it.
    const Bad* b = nullptr;
    for (const auto& [step, bd] : bad)
      if (step == k) b = &bd;
    int bad_index = -1;
    if (b && k % 20 == 10) {
      fd.samples = {b->s, valid_at(k)};
      bad_index = 0;
    } else if (b) {
      fd.samples = {valid_at(k), b->s};
      bad_index = 1;
    } else {
      fd.samples = fc.samples;
    }
    const sim::StepResult rc = clean.step(fc), rd = dirty.step(fd);
    ASSERT_TRUE(rc.stable && rd.stable) << k;
    for (const sim::Event& e : rc.events) grasps += e.kind() == "grasp";
    ASSERT_EQ(clean.hash(), dirty.hash()) << "step " << k;
    ASSERT_EQ(rd.samples.size(), fd.samples.size());
    if (!b) continue;
    ++rejected;
    const sim::SampleOutcome& o = rd.samples[bad_index];
    EXPECT_FALSE(o.accepted) << k;
    EXPECT_FALSE(o.applied) << k;
    EXPECT_EQ(o.reason.rfind(b->reason, 0), 0u) << k << ": " << o.reason;
    const sim::SampleOutcome& good = rd.samples[1 - bad_index];
    EXPECT_TRUE(good.accepted && good.applied) << k;
    int events = 0;
    for (const sim::Event& e : rd.events)
      if (const auto* p = e.as<sim::RejectedSampleEvent>()) {
        ++events;
        EXPECT_EQ(p->reason, o.reason);
        EXPECT_EQ(p->tool, b->s.tool);
        EXPECT_EQ(p->device_time_us, b->s.device_time_us);
        EXPECT_EQ(p->index, bad_index);
        EXPECT_EQ(e.step, k);
      }
    EXPECT_EQ(events, 1) << k;
  }
  EXPECT_EQ(rejected, static_cast<int>(bad.size()));
  EXPECT_EQ(grasps, 1);  // the valid motion did grasp: the compared runs were not trivial
}

// A near-unit quaternion is accepted and renormalised; the position and jaw come from the grid.
TEST(Input, NearUnitQuaternionIsRenormalised) {
  sim::World w(scene());
  const double h = std::sqrt(0.5) * 1.008;  // norm 1.008: within the 1 % allowance
  InputFrame f;
  f.samples = {smp(500, {1.23456789, -2.0000004, 30.0000006}, 0.123456, {h, 0, 0, h})};
  const sim::StepResult r = w.step(f);
  ASSERT_TRUE(r.samples.at(0).accepted);
  const sim::ToolState& t = w.state().tools[0];
  EXPECT_NEAR(sim::qnorm(t.orientation), 1.0, 1e-15);
  EXPECT_NEAR(t.orientation.w, std::sqrt(0.5), 1e-7);
  EXPECT_NEAR(t.orientation.z, std::sqrt(0.5), 1e-7);
  EXPECT_EQ(t.position.x, (1235 / 1000.0) * 1e-3);  // 1.23456789 mm -> 1235 um
  EXPECT_EQ(t.position.y, (-2000 / 1000.0) * 1e-3);
  EXPECT_EQ(t.position.z, (30000 / 1000.0) * 1e-3);
  EXPECT_EQ(t.jaw, 0.1235);  // units of 1e-4
  EXPECT_EQ(t.last_sample_time_us, 500);
  EXPECT_EQ(t.velocity, Vec3{});  // the first sample places the tool
}

// Devices at 500 Hz, 1 kHz and 2 kHz with dt = 1 ms: step k gets exactly the samples with device
// time in (end(k - 1), end(k)], all kept, the last applied; steps without a sample hold the pose.
TEST(Input, DeviceRatesFollowTheRule) {
  for (int rate : {500, 1000, 2000}) {
    json samples = json::array();
    std::vector<int64_t> times;
    const int n = rate / 20;  // 50 ms of samples
    for (int i = 0; i < n; ++i) {
      const int64_t t = static_cast<int64_t>(i) * 1000000 / rate;
      times.push_back(t);
      samples.push_back({{"t_us", t}, {"tool", "forceps"}, {"position_mm", {-30 + 0.5 * i, 0, 40}}});
    }
    const json doc = {{"staplesim_trajectory", 1}, {"samples", samples}};
    auto src = sim::open_trajectory_text(doc.dump(), "rates.json", *scene());
    sim::World w(scene());
    size_t next = 0;
    int empty_steps = 0;
    for (int64_t k = 0;; ++k) {
      InputFrame f;
      if (!src->next(k, f)) break;
      ASSERT_LT(k, 100);
      const int64_t lo = k == 0 ? std::numeric_limits<int64_t>::min() : sim::step_end_time_us(0.001, k - 1);
      const int64_t hi = sim::step_end_time_us(0.001, k);
      std::vector<int64_t> expect;
      while (next < times.size() && times[next] > lo && times[next] <= hi) expect.push_back(times[next++]);
      ASSERT_EQ(f.samples.size(), expect.size()) << rate << " Hz, step " << k;
      for (size_t i = 0; i < expect.size(); ++i) EXPECT_EQ(f.samples[i].device_time_us, expect[i]);
      const Vec3 before = w.state().tools[0].position;
      const sim::StepResult r = w.step(f);
      ASSERT_EQ(r.samples.size(), f.samples.size());
      for (size_t i = 0; i < r.samples.size(); ++i) {
        EXPECT_TRUE(r.samples[i].accepted);
        EXPECT_EQ(r.samples[i].applied, i + 1 == r.samples.size()) << rate << " Hz, step " << k << ", sample " << i;
      }
      const sim::ToolState& t = w.state().tools[0];
      if (f.samples.empty()) {
        ++empty_steps;
        EXPECT_EQ(t.position, before);
        EXPECT_EQ(t.velocity, Vec3{});
      } else {
        EXPECT_EQ(t.last_sample_time_us, f.samples.back().device_time_us);
        EXPECT_NEAR(t.position.x, f.samples.back().position_mm.x * 1e-3, 1e-12);
        if (k > 0) {
          EXPECT_NEAR(t.velocity.x, (t.position.x - before.x) / 0.001, 1e-9);
        }
      }
    }
    EXPECT_EQ(next, times.size()) << rate;
    // 500 Hz: the n samples go to steps 0, 1, 3, 5, ..., and the steps in between are empty;
    // 1 and 2 kHz: none (step 0 holds 1 and 3 samples).
    EXPECT_EQ(empty_steps, rate == 500 ? n - 2 : 0) << rate;
  }
}

// ---- Live NDJSON streams ---------------------------------------------------------------------------

namespace {

std::string line(int64_t t, double x, const std::string& tool = "forceps") {
  return json{{"t_us", t}, {"tool", tool}, {"position_mm", {x, 0, 40}}, {"orientation_wxyz", {1, 0, 0, 0}},
              {"jaw", 1}, {"buttons", 0}}
             .dump() +
         "\n";
}

struct Drained {
  std::vector<InputFrame> frames;
  std::vector<sim::MalformedLine> malformed;
};

Drained drain(sim::InputSource& src, int64_t max_steps = 1000) {
  Drained d;
  for (int64_t k = 0; k < max_steps; ++k) {
    InputFrame f;
    const bool more = src.next(k, f);
    auto m = src.take_malformed();
    d.malformed.insert(d.malformed.end(), m.begin(), m.end());
    if (!more) break;
    d.frames.push_back(f);
  }
  return d;
}

}  // namespace

// Malformed lines are reported on stderr with the file name and line number, kept with their
// reason and the step during which they arrived, and skipped; the stream goes on.
TEST(SampleStream, MalformedLinesAreReportedAndSkipped) {
  std::string text = line(0, -30);                                                        // 1
  text += "not json at all\n";                                                            // 2
  text += R"({"t_us": 1500, "tool": "forceps", "position_mm": [NaN, 0, 40]})" "\n";        // 3
  text += R"({"t_us": 1600, "tool": "forceps", "position_mm": [Infinity, 0, 40]})" "\n";   // 4
  text += R"({"t_us": 1700, "tool": "forceps"})" "\n";                                    // 5
  text += R"({"t_us": 1.5, "tool": "forceps", "position_mm": [0, 0, 40]})" "\n";          // 6
  text += R"({"t_us": 1800, "tool": 7, "position_mm": [0, 0, 40]})" "\n";                 // 7
  text += R"({"t_us": 1900, "tool": "forceps", "position_mm": [0, 0, 40], "speed": 1})" "\n";  // 8
  text += R"({"t_us": -3, "tool": "forceps", "position_mm": [0, 0, 40]})" "\n";           // 9
  text += R"([1, 2, 3])" "\n";                                                            // 10
  text += "\n";                                                                           // 11 (blank: ignored)
  text += line(2500, -29);                                                                // 12
  text += line(90000000, -28);                                                            // 13: 90 s ahead
  text += R"({"t_us": 3500, "tool": "forceps", "position_mm": [1e999, 0, 40]})" "\n";     // 14: reaches the world
  text += line(4500, -27);                                                                // 15
  std::istringstream in(text);
  auto src = sim::open_sample_stream(in, *scene(), "bridge.ndjson");
  testing::internal::CaptureStderr();
  const Drained d = drain(*src);
  const std::string err = testing::internal::GetCapturedStderr();
  struct Expect {
    int line;
    const char* what;
  };
  const std::vector<Expect> expect = {{2, "not valid JSON"},       {3, "not valid JSON"},
                                      {4, "not valid JSON"},       {5, "missing required member \"position_mm\""},
                                      {6, "/t_us: expected an integer"}, {7, "/tool: expected the tool name"},
                                      {8, "/speed: unknown member"}, {9, "/t_us: expected a device time >= 0"},
                                      {10, "expected a sample object"}, {13, "device time 90000000 us is more than 60 s"}};
  ASSERT_EQ(d.malformed.size(), expect.size()) << err;
  for (size_t i = 0; i < expect.size(); ++i) {
    EXPECT_NE(d.malformed[i].reason.find(expect[i].what), std::string::npos) << d.malformed[i].reason;
    EXPECT_NE(err.find("bridge.ndjson:" + std::to_string(expect[i].line) + ": "), std::string::npos)
        << "line " << expect[i].line << " not reported: " << err;
  }
  EXPECT_EQ(d.malformed[0].raw, "not json at all");
  EXPECT_EQ(d.malformed[0].step, 0);  // read while step 0 waited for a sample beyond 1000 us
  // The good samples arrive at their steps: 0 -> step 0, 2500 -> 2, 3500 (inf) -> 3, 4500 -> 4.
  std::vector<std::pair<int64_t, int64_t>> got;  // (step, t)
  for (size_t k = 0; k < d.frames.size(); ++k)
    for (const HapticSample& s : d.frames[k].samples) got.emplace_back(k, s.device_time_us);
  const std::vector<std::pair<int64_t, int64_t>> want = {{0, 0}, {2, 2500}, {3, 3500}, {4, 4500}};
  EXPECT_EQ(got, want);
  EXPECT_EQ(d.frames.size(), 5u);  // next() returned false right after the last sample's step
  // The overflowing number reaches the world as infinity and is rejected there as non-finite.
  sim::World w(scene());
  std::string reason;
  for (const InputFrame& f : d.frames) {
    const sim::StepResult r = w.step(f);
    for (const sim::SampleOutcome& o : r.samples)
      if (!o.accepted) reason = o.reason;
  }
  EXPECT_EQ(reason, "non-finite number in position_mm");
  EXPECT_EQ(w.state().tools[0].last_sample_time_us, 4500);
}

// next(k) reads no further than the first sample later than the end of step k (a live source
// blocks there until the device has moved past the step), then delivers; at the end of the stream
// the remaining samples come at their steps and next returns false after them.
TEST(SampleStream, ReadsJustFarEnoughAndEndsAfterTheLastSample) {
  const std::vector<int64_t> ts = {0, 500, 1000, 1500, 2200, 2300, 6100};
  std::string text;
  std::vector<std::streamoff> after;  // stream offset after each line
  for (size_t i = 0; i < ts.size(); ++i) {
    text += line(ts[i], i);
    after.push_back(static_cast<std::streamoff>(text.size()));
  }
  std::istringstream in(text);
  auto src = sim::open_sample_stream(in, *scene(), "live");
  auto times = [](const InputFrame& f) {
    std::vector<int64_t> v;
    for (const HapticSample& s : f.samples) v.push_back(s.device_time_us);
    return v;
  };
  InputFrame f;
  ASSERT_TRUE(src->next(0, f));  // end 1000: reads up to 1500
  EXPECT_EQ(times(f), (std::vector<int64_t>{0, 500, 1000}));
  EXPECT_EQ(static_cast<std::streamoff>(in.tellg()), after[3]);
  ASSERT_TRUE(src->next(1, f));  // end 2000: 1500 seen already is <= 2000, reads up to 2200
  EXPECT_EQ(times(f), (std::vector<int64_t>{1500}));
  EXPECT_EQ(static_cast<std::streamoff>(in.tellg()), after[4]);
  ASSERT_TRUE(src->next(2, f));  // end 3000: reads 2300 and 6100
  EXPECT_EQ(times(f), (std::vector<int64_t>{2200, 2300}));
  EXPECT_EQ(static_cast<std::streamoff>(in.tellg()), after[6]);
  for (int k = 3; k <= 5; ++k) {
    ASSERT_TRUE(src->next(k, f)) << k;  // 6100 > end(5) = 6000: nothing to read, nothing due
    EXPECT_TRUE(f.samples.empty()) << k;
  }
  ASSERT_TRUE(src->next(6, f));  // end 7000: hits the end of the stream, delivers 6100
  EXPECT_EQ(times(f), (std::vector<int64_t>{6100}));
  EXPECT_FALSE(src->next(7, f));
  EXPECT_TRUE(f.samples.empty());
  EXPECT_EQ(src->end_time_us(), -1);
}

// A live stream and a dense sample list with the same samples give the same frames, also for a late
// sample of another tool and a sample going backwards (which waits for its predecessor and is then
// rejected by the world).
TEST(SampleStream, SameFramesAsADenseList) {
  struct S {
    int64_t t;
    const char* tool;
  };
  const std::vector<S> seq = {{0, "forceps"},    {900, "forceps"}, {1800, "forceps"}, {1200, "other"},
                              {2500, "forceps"}, {1900, "forceps"}, {4100, "forceps"}, {4000, "forceps"}};
  std::string text;
  json list = json::array();
  for (const S& s : seq) {
    text += line(s.t, 0, s.tool);
    list.push_back(json::parse(line(s.t, 0, s.tool)));
  }
  std::istringstream in(text);
  auto live = sim::open_sample_stream(in, *scene(), "live");
  auto dense = sim::open_trajectory_text(json{{"staplesim_trajectory", 1}, {"samples", list}}.dump(), "dense.json", *scene());
  const Drained a = drain(*live), b = drain(*dense);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  std::vector<std::vector<int64_t>> fa;
  for (size_t k = 0; k < a.frames.size(); ++k) {
    std::vector<int64_t> ta, tb;
    for (const HapticSample& s : a.frames[k].samples) ta.push_back(s.device_time_us);
    for (const HapticSample& s : b.frames[k].samples) tb.push_back(s.device_time_us);
    EXPECT_EQ(ta, tb) << "step " << k;
    fa.push_back(ta);
  }
  // Step 0: 0, 900; step 1: 1800, then 1200 (late, arrived after 1800) and 1900 goes with 2500? No:
  // 2500 belongs to step 2 and 1900 arrived after it, so 1900 waits for step 2 (and is backwards).
  const std::vector<std::vector<int64_t>> want = {{0, 900}, {1800, 1200}, {2500, 1900}, {}, {4100, 4000}};
  EXPECT_EQ(fa, want);
  sim::World w(scene());
  std::vector<std::string> reasons;
  for (const InputFrame& f : a.frames)
    for (const sim::SampleOutcome& o : w.step(f).samples)
      if (!o.accepted) reasons.push_back(o.reason);
  ASSERT_EQ(reasons.size(), 3u);
  EXPECT_EQ(reasons[0], "unknown tool \"other\"");
  EXPECT_EQ(reasons[1].rfind("device time went backwards (1900 us after 2500 us)", 0), 0u) << reasons[1];
  EXPECT_EQ(reasons[2].rfind("device time went backwards (4000 us after 4100 us)", 0), 0u) << reasons[2];
}

namespace {

// The applied-sample rule (sim/input.hpp): the last accepted sample of each tool in arrival order.
TEST(AppliedSamples, LastAcceptedSampleOfEachTool) {
  EXPECT_EQ(sim::applied_samples({0, 1, 0, -1, 1, 2}), (std::vector<bool>{false, false, true, false, true, true}));
  EXPECT_EQ(sim::applied_samples({-1, -1}), (std::vector<bool>{false, false}));
  EXPECT_TRUE(sim::applied_samples({}).empty());
}

}  // namespace
