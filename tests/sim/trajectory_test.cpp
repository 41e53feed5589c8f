// Trajectory files (issue 3; schemas/trajectory.schema.json, sim/trajectory.cpp): keyframe
// interpolation at the device rate, dense sample lists, errors with JSON paths, the schemas checked
// with a real validator, and the shipped expert trajectory run through the default scene.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <unistd.h>

#include "sim/error.hpp"
#include "sim/input_source.hpp"
#include "sim/tool_geometry.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"
#include "record/event_json.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using sim::HapticSample;
using sim::InputFrame;
using sim::Quat;
using sim::Vec3;

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

std::shared_ptr<const sim::Scene> scene(double rate_hz = 1000) {
  const json j = {
      {"staplesim_scene", 1},
      {"name", "traj_test"},
      {"dt_s", 0.001},
      {"integrator", {{"type", "symplectic_euler"}}},
      {"device", {{"rate_hz", rate_hz}, {"workspace_mm", {{"min", {-250, -200, -50}}, {"max", {250, 200, 250}}}}}},
      {"limbs",
       {{{"name", "A"},
         {"mesh", {{"tube", {{"length_mm", 60}, {"diameter_mm", 20}, {"around", 16}, {"along", 12}}}}},
         {"position_mm", {0, 0, 12}},
         {"orientation_wxyz", {0.5, 0.5, 0.5, 0.5}},
         {"grid", {{"layers", 8}, {"particles_per_layer", 12}, {"rings", 2}}},
         {"mass_g", 8},
         {"stretch", {{"stiffness_N_per_m", 10}}},
         {"pinned_layers", {7}}}}},
      {"tools",
       {{{"name", "forceps"}, {"kind", "forceps"}, {"start_position_mm", {-30, 0, 40}}, {"start_orientation_wxyz", {0, 0, 0, 1}}},
        {{"name", "anvil"}, {"kind", "stapler_anvil"}, {"start_position_mm", {-100, 0, 12}}}}}};
  return std::make_shared<const sim::Scene>(sim::parse_scene(j.dump(), "traj_test.json", "."));
}

std::vector<std::pair<int64_t, HapticSample>> drain(sim::InputSource& src) {
  std::vector<std::pair<int64_t, HapticSample>> out;
  for (int64_t k = 0; k < 1000000; ++k) {
    InputFrame f;
    if (!src.next(k, f)) break;
    for (HapticSample& s : f.samples) out.emplace_back(k, std::move(s));
  }
  return out;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs tests/tools/validate_json.py: one verdict line per file.
std::vector<std::string> validate(const std::string& schema, const std::vector<std::string>& files) {
  std::string cmd = "/usr/bin/python3 " + kSrc + "/tests/tools/validate_json.py " + schema;
  for (const auto& f : files) cmd += " '" + f + "'";
  FILE* p = popen(cmd.c_str(), "r");
  EXPECT_NE(p, nullptr);
  std::vector<std::string> lines;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) lines.emplace_back(buf);
  EXPECT_EQ(p ? pclose(p) : -1, 0) << cmd;
  return lines;
}

const double kH = std::sqrt(0.5);

}  // namespace

// Keyframes: a sample at every device tick between the first and last keyframe plus every keyframe
// time; exact at keyframes; position and jaw linear, orientation nlerp, buttons held.
TEST(Trajectory, KeyframeInterpolation) {
  const json doc = {
      {"staplesim_trajectory", 1},
      {"scene", "traj_test"},
      {"tools",
       {{"forceps",
         {{"keyframes",
           {{{"t_s", 0.0}, {"position_mm", {-30, 0, 40}}},
            {{"t_s", 0.010}, {"position_mm", {-10, 4, 30}}, {"orientation_wxyz", {kH, 0, 0, kH}}, {"jaw", 0.2}, {"buttons", 1}},
            {{"t_s", 0.0125}, {"position_mm", {-10, 4, 25}}, {"buttons", 3}},
            {{"t_s", 0.030}, {"position_mm", {0, 0, 25}}, {"jaw", 1}}}}}},
        {"anvil", {{"keyframes", {{{"t_s", 0.005}, {"position_mm", {-90, 0, 12}}}, {{"t_s", 0.020}, {"position_mm", {-60, 0, 12}}}}}}}}}};
  auto src = sim::open_trajectory_text(doc.dump(), "kf.json", *scene());
  EXPECT_EQ(src->end_time_us(), 30000);
  const auto all = drain(*src);
  std::vector<HapticSample> f, a;
  for (const auto& [k, s] : all) {
    // Each sample in the step whose interval holds its time.
    EXPECT_EQ(k, std::max<int64_t>(0, (s.device_time_us + 999) / 1000 - 1)) << s.device_time_us;
    (s.tool == "forceps" ? f : a).push_back(s);
  }
  // Forceps: ticks 0, 1000, ..., 30000 plus the keyframe at 12500.
  ASSERT_EQ(f.size(), 32u);
  std::vector<int64_t> want;
  for (int64_t t = 0; t <= 30000; t += 1000) {
    want.push_back(t);
    if (t == 12000) want.push_back(12500);
  }
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(f[i].device_time_us, want[i]);
  auto at = [&](int64_t t) -> const HapticSample& {
    for (const HapticSample& s : f)
      if (s.device_time_us == t) return s;
    ADD_FAILURE() << "no sample at " << t;
    return f[0];
  };
  // Exact at keyframes (first keyframe: the tool's start orientation and jaw 1 by default).
  EXPECT_EQ(at(0).position_mm, (Vec3{-30, 0, 40}));
  EXPECT_EQ(at(0).orientation, (Quat{0, 0, 0, 1}));
  EXPECT_EQ(at(0).jaw, 1.0);
  EXPECT_EQ(at(10000).position_mm, (Vec3{-10, 4, 30}));
  EXPECT_EQ(at(10000).orientation, sim::qnormalized(Quat{kH, 0, 0, kH}));
  EXPECT_EQ(at(10000).jaw, 0.2);
  EXPECT_EQ(at(10000).buttons, 1u);
  EXPECT_EQ(at(12500).position_mm, (Vec3{-10, 4, 25}));
  EXPECT_EQ(at(12500).jaw, 0.2);  // carried over
  EXPECT_EQ(at(12500).buttons, 3u);
  EXPECT_EQ(at(30000).position_mm, (Vec3{0, 0, 25}));
  EXPECT_EQ(at(30000).buttons, 0u);  // buttons default to 0
  // Linear between.
  for (int64_t t : {1000, 4000, 5000, 9000}) {
    const double u = t / 10000.0;
    const HapticSample& s = at(t);
    EXPECT_NEAR(s.position_mm.x, -30 + 20 * u, 1e-12) << t;
    EXPECT_NEAR(s.position_mm.y, 4 * u, 1e-12) << t;
    EXPECT_NEAR(s.position_mm.z, 40 - 10 * u, 1e-12) << t;
    EXPECT_NEAR(s.jaw, 1 - 0.8 * u, 1e-12) << t;
    EXPECT_EQ(s.buttons, 0u) << t;
    const Quat q = sim::nlerp({0, 0, 0, 1}, sim::qnormalized({kH, 0, 0, kH}), u);
    EXPECT_NEAR(s.orientation.w, q.w, 1e-15);
    EXPECT_NEAR(s.orientation.z, q.z, 1e-15);
  }
  // nlerp midpoint between (0,0,0,1) and (h,0,0,h) is the normalised sum.
  const Quat mid = at(5000).orientation;
  const double n = std::sqrt(kH * kH + (1 + kH) * (1 + kH));
  EXPECT_NEAR(mid.w, kH / n, 1e-15);
  EXPECT_NEAR(mid.z, (1 + kH) / n, 1e-15);
  for (int64_t t : {11000, 12000}) EXPECT_EQ(at(t).buttons, 1u) << t;  // held until the next keyframe
  for (int64_t t : {13000, 20000, 29000}) {
    EXPECT_EQ(at(t).buttons, 3u) << t;
    const double u = (t - 12500) / 17500.0;
    EXPECT_NEAR(at(t).position_mm.x, -10 + 10 * u, 1e-12) << t;
    EXPECT_NEAR(at(t).jaw, 0.2 + 0.8 * u, 1e-12) << t;
  }
  // Anvil: only from its first to its last keyframe.
  ASSERT_EQ(a.size(), 16u);
  EXPECT_EQ(a.front().device_time_us, 5000);
  EXPECT_EQ(a.back().device_time_us, 20000);
  EXPECT_NEAR(a[5].position_mm.x, -80, 1e-12);  // t = 10000
  // Within a step, samples are in time order, then tool order (forceps is tool 0).
  for (size_t i = 1; i < all.size(); ++i)
    if (all[i].first == all[i - 1].first) {
      EXPECT_LE(all[i - 1].second.device_time_us, all[i].second.device_time_us);
    }
}

// A device rate whose period is not a whole number of microseconds: ticks are rounded.
TEST(Trajectory, NonIntegerDevicePeriod) {
  const json doc = {{"staplesim_trajectory", 1},
                    {"tools", {{"forceps", {{"keyframes", {{{"t_s", 0.0}, {"position_mm", {0, 0, 30}}},
                                                           {{"t_s", 0.01}, {"position_mm", {10, 0, 30}}}}}}}}}};
  auto src = sim::open_trajectory_text(doc.dump(), "kf.json", *scene(300));
  const auto all = drain(*src);
  const std::vector<int64_t> want = {0, 3333, 6667, 10000};
  ASSERT_EQ(all.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(all[i].second.device_time_us, want[i]);
    EXPECT_NEAR(all[i].second.position_mm.x, want[i] / 1000.0, 1e-12);
  }
}

// A dense sample list is delivered as logged, in arrival order, each sample in its step.
TEST(Trajectory, DenseSampleList) {
  json samples = json::array();
  for (int i = 0; i < 10; ++i)
    samples.push_back({{"t_us", i * 700}, {"tool", i == 4 ? "nope" : "forceps"}, {"position_mm", {i, 0, 30}},
                       {"orientation_wxyz", {1, 0, 0, 0}}, {"jaw", 0.5}, {"buttons", i}});
  auto src = sim::open_trajectory_text(json{{"staplesim_trajectory", 1}, {"samples", samples}}.dump(), "d.json", *scene());
  EXPECT_EQ(src->end_time_us(), 6300);
  const auto all = drain(*src);
  ASSERT_EQ(all.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    const int64_t t = i * 700;
    EXPECT_EQ(all[i].first, std::max<int64_t>(0, (t + 999) / 1000 - 1));
    EXPECT_EQ(all[i].second.device_time_us, t);
    EXPECT_EQ(all[i].second.buttons, static_cast<uint32_t>(i));
  }
  EXPECT_EQ(all[4].second.tool, "nope");  // passed on: the world rejects it
}

// Bad trajectory files: InputError naming the file and the JSON path.
TEST(Trajectory, BadFilesNameTheJsonPath) {
  const std::string kf0 = R"({"t_s": 0, "position_mm": [0, 0, 30]})";
  auto tools = [&](const std::string& more) {
    return R"({"staplesim_trajectory": 1, "tools": {"forceps": {"keyframes": [)" + kf0 + more + "]}}}";
  };
  struct Case {
    std::string text, field, what;
  };
  const std::vector<Case> cases = {
      {tools(R"(, {"t_s": 0.5, "position_mm": [1, 0, 30]}, {"t_s": 0.5, "position_mm": [2, 0, 30]})"),
       "/tools/forceps/keyframes/2/t_s", "strictly increasing"},
      {tools(R"(, {"t_s": 0.4, "position_mm": [1, 0, 30]}, {"t_s": 0.3, "position_mm": [2, 0, 30]})"),
       "/tools/forceps/keyframes/2/t_s", "strictly increasing"},
      {tools(R"(, {"t_s": 0.0000001, "position_mm": [1, 0, 30]})"), "/tools/forceps/keyframes/1/t_s",
       "strictly increasing"},  // rounds to the same microsecond
      {R"({"staplesim_trajectory": 1, "tools": {"scalpel": {"keyframes": [)" + kf0 + "]}}}", "/tools/scalpel",
       "no tool named \"scalpel\""},
      {tools(R"(, {"t_s": 1, "position_mm": [1, 0, 30], "orientation_wxyz": [1, 1, 0, 0]})"),
       "/tools/forceps/keyframes/1/orientation_wxyz", "unit quaternion"},
      {tools(R"(, {"t_s": 1, "position_mm": [1, 0, 30], "jaw": 2})"), "/tools/forceps/keyframes/1/jaw", "found 2"},
      {tools(R"(, {"t_s": 1})"), "/tools/forceps/keyframes/1", "missing required member \"position_mm\""},
      {tools(R"(, {"t_s": 1, "position_mm": [1, 0]})"), "/tools/forceps/keyframes/1/position_mm", "3 numbers"},
      {tools(R"(, {"t_s": 1, "position_mm": [1e999, 0, 30]})"), "/tools/forceps/keyframes/1/position_mm/0",
       "beyond the range of a double"},
      {tools(R"(, {"t_s": 1, "position_mm": [900, 0, 30]})"), "/tools/forceps/keyframes/1/position_mm", "workspace"},
      {tools(R"(, {"t_s": 1, "position_mm": [1, 0, 30], "buttons": -1})"), "/tools/forceps/keyframes/1/buttons",
       "integer"},
      {tools(R"(, {"t_s": 1, "position_mm": [1, 0, 30], "grip": 1})"), "/tools/forceps/keyframes/1/grip",
       "unknown member"},
      {R"({"staplesim_trajectory": 1, "tools": {"forceps": {"keyframes": []}}})", "/tools/forceps/keyframes",
       "at least one keyframe"},
      {R"({"staplesim_trajectory": 2, "samples": []})", "/staplesim_trajectory", "[1, 1]"},
      {R"({"staplesim_trajectory": 1, "samples": [], "tools": {}})", "/", "exactly one of"},
      {R"({"staplesim_trajectory": 1})", "/", "exactly one of"},
      {R"({"staplesim_trajectory": 1, "scene": "other", "samples": []})", "/scene", "this scene is \"traj_test\""},
      {R"({"staplesim_trajectory": 1, "samples": [{"t_us": 0.5, "tool": "forceps", "position_mm": [0, 0, 30]}]})",
       "/samples/0/t_us", "integer"},
      {R"({"staplesim_trajectory": 1, "samples": [{"t_us": 0, "tool": "forceps"}]})", "/samples/0",
       "missing required member \"position_mm\""},
      {R"({"staplesim_trajectory": 1, "samples": [{"t_us": 0, "tool": "forceps", "position_mm": [0, "a", 30]}]})",
       "/samples/0/position_mm/1", "expected a number"},
      {R"({"staplesim_trajectory": 1, "samples": [{"t_us": 0, "tool": "forceps", "position_mm": [0, 0, 30]},
          {"t_us": 70000000, "tool": "forceps", "position_mm": [0, 0, 30]}]})",
       "/samples/1/t_us", "more than 60 s"},
      {"{\"staplesim_trajectory\": 1,\n \"samples\": [\n  {\"t_us\": 0, \"tool\": \"forceps\", \"position_mm\": [NaN, 0, 30]}]}",
       "line 3, column", "not valid JSON"},
  };
  for (const Case& c : cases) {
    try {
      sim::open_trajectory_text(c.text, "bad.json", *scene());
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const sim::InputError& e) {
      EXPECT_EQ(e.file(), "bad.json");
      EXPECT_EQ(e.field().rfind(c.field, 0), 0u) << e.what() << "\n  for: " << c.text;
      EXPECT_NE(std::string(e.what()).find(c.what), std::string::npos) << e.what();
    }
  }
  // A missing file names itself.
  try {
    sim::open_trajectory("/nonexistent/t.json", *scene());
    ADD_FAILURE();
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/t.json");
  }
}

// A dense list may hold samples with overflowing numbers: they reach the world as infinity.
TEST(Trajectory, OverflowingNumbersReachTheWorld) {
  const std::string text = R"({"staplesim_trajectory": 1, "samples": [
      {"t_us": 0, "tool": "forceps", "position_mm": [0, 0, 30]},
      {"t_us": 500, "tool": "forceps", "position_mm": [0, 0, 30], "jaw": -1e999}]})";
  auto src = sim::open_trajectory_text(text, "d.json", *scene());
  InputFrame f;
  ASSERT_TRUE(src->next(0, f));
  ASSERT_EQ(f.samples.size(), 2u);
  EXPECT_TRUE(std::isinf(f.samples[1].jaw) && f.samples[1].jaw < 0);
  sim::World w(scene());
  sim::FrameList one({f});
  sim::StepResult r;
  sim::CallbackObserver keep([&](const sim::World&, const InputFrame&, const sim::StepResult& x) { r = x; });
  ASSERT_EQ(sim::run_steps(w, &one, {&keep}, {}).steps, 1);
  ASSERT_EQ(r.samples.size(), 2u);
  EXPECT_TRUE(r.samples[0].accepted);
  EXPECT_EQ(r.samples[1].reason, "non-finite number in jaw");
}

// The schemas are valid draft-7 schemas; the dense-sample definition inside the trajectory schema is
// the sample schema; example documents pass and bad ones fail.
TEST(Trajectory, SchemasAgreeWithTheLoader) {
  const json traj = json::parse(slurp(kSrc + "/schemas/trajectory.schema.json"));
  json sample = json::parse(slurp(kSrc + "/schemas/sample.schema.json"));
  json def = traj["definitions"]["sample"];
  for (const char* k : {"$schema", "$id", "title", "description"}) {
    sample.erase(k);
    def.erase(k);
  }
  EXPECT_EQ(def, sample);
  const fs::path dir = fs::temp_directory_path() / ("staplesim_traj_schema_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << text;
    return p;
  };
  const std::vector<std::pair<std::string, bool>> docs = {
      {R"({"staplesim_trajectory": 1, "tools": {"forceps": {"keyframes": [{"t_s": 0, "position_mm": [0, 0, 30]}]}}})", true},
      {R"({"staplesim_trajectory": 1, "samples": [{"t_us": 0, "tool": "forceps", "position_mm": [0, 0, 30], "jaw": 5}]})", true},
      {R"({"staplesim_trajectory": 1, "tools": {"forceps": {"keyframes": [{"t_s": 0, "position_mm": [0, 0, 30], "jaw": 2}]}}})", false},
      {R"({"staplesim_trajectory": 1, "samples": [{"t_us": 0.5, "tool": "forceps", "position_mm": [0, 0, 30]}]})", false},
      {R"({"staplesim_trajectory": 1})", false},
  };
  std::vector<std::string> files;
  for (size_t i = 0; i < docs.size(); ++i) files.push_back(write("t" + std::to_string(i) + ".json", docs[i].first));
  const auto verdicts = validate(kSrc + "/schemas/trajectory.schema.json", files);
  ASSERT_EQ(verdicts.size(), docs.size());
  for (size_t i = 0; i < docs.size(); ++i) {
    EXPECT_EQ(verdicts[i].rfind("ok ", 0) == 0, docs[i].second) << verdicts[i];
    // The loader agrees (schema-expressible rules only).
    bool loads = true;
    try {
      sim::open_trajectory_text(docs[i].first, "x.json", *scene());
    } catch (const sim::InputError&) {
      loads = false;
    }
    EXPECT_EQ(loads, docs[i].second) << docs[i].first;
  }
  const auto line_ok = validate(kSrc + "/schemas/sample.schema.json",
                                {write("s0.json", R"({"t_us": 12, "tool": "anvil", "position_mm": [1, 2, 3], "buttons": 1})"),
                                 write("s1.json", R"({"t_us": -1, "tool": "anvil", "position_mm": [1, 2, 3]})"),
                                 write("s2.json", R"({"t_us": 1, "tool": "anvil", "position_mm": [1, 2, 3], "x": 0})")});
  ASSERT_EQ(line_ok.size(), 3u);
  EXPECT_EQ(line_ok[0].rfind("ok ", 0), 0u) << line_ok[0];
  EXPECT_EQ(line_ok[1].rfind("invalid ", 0), 0u) << line_ok[1];
  EXPECT_EQ(line_ok[2].rfind("invalid ", 0), 0u) << line_ok[2];
  fs::remove_all(dir);
}

// The shipped expert trajectory read to its end through the input source, without the physics: what
// the sanitizer stage (scripts/ci_stages/20-sanitizers.sh) runs on the shipped file instead of the
// whole simulation below (a minute of stepping there is minutes under ASan and adds nothing to the
// input path). Every step's frame: finite values on the sample grid's ranges, device time
// increasing per tool, the last sample at the file's end time; the fire button is pressed.
TEST(Trajectory, ExpertTrajectoryStreamsToItsEnd) {
  auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  auto src = sim::open_trajectory(kSrc + "/sessions/expert.trajectory.json", *sc);
  const int64_t end_us = src->end_time_us();
  EXPECT_GE(end_us, 40000000);
  const auto all = drain(*src);
  EXPECT_TRUE(src->take_malformed().empty());
  ASSERT_GT(all.size(), 40000u);
  std::map<std::string, int64_t> last_t;
  int64_t last_step = -1, max_t = -1;
  bool fired = false;
  for (const auto& [k, smp] : all) {
    EXPECT_GE(k, last_step);
    last_step = k;
    auto it = last_t.find(smp.tool);
    if (it != last_t.end()) EXPECT_GT(smp.device_time_us, it->second) << smp.tool << " at step " << k;
    last_t[smp.tool] = smp.device_time_us;
    max_t = std::max(max_t, smp.device_time_us);
    for (double c : {smp.position_mm.x, smp.position_mm.y, smp.position_mm.z}) ASSERT_TRUE(std::isfinite(c)) << k;
    const double qn = smp.orientation.w * smp.orientation.w + smp.orientation.x * smp.orientation.x +
                      smp.orientation.y * smp.orientation.y + smp.orientation.z * smp.orientation.z;
    EXPECT_NEAR(qn, 1.0, 1e-6) << k;
    EXPECT_GE(smp.jaw, 0.0);
    EXPECT_LE(smp.jaw, 1.0);
    fired = fired || (smp.buttons & 1u);
  }
  EXPECT_EQ(max_t, end_us);
  EXPECT_GE(last_t.size(), 3u);  // forceps and the two stapler halves
  EXPECT_TRUE(fired);
}

// The shipped expert performance: passes the schema and lasts 40-90 s. What it does on the default
// scene (runs through without instability, grasps and releases, inserts both forks, locks and fires
// once with 5..10 layers cut and >= 9 layers in both limbs, both forks out again) is checked on its
// recording, ExpertSession.RunsThroughTheDefaultScene (tests/replay/replay_test.cpp): the session
// recorded once for all suites (tests/tools/expert_session.sh) is that simulation, step for step
// (ReplayCli.RecordedSessionReplaysBitForBit), so the minute of stepping is not paid again here.
TEST(Trajectory, ExpertPassesTheSchemaAndLastsFortyToNinetySeconds) {
  const std::string traj = kSrc + "/sessions/expert.trajectory.json";
  const auto v = validate(kSrc + "/schemas/trajectory.schema.json", {traj});
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].rfind("ok ", 0), 0u) << v[0];
  auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  auto src = sim::open_trajectory(traj, *sc);
  const double duration = src->end_time_us() * 1e-6;
  EXPECT_GE(duration, 40);
  EXPECT_LE(duration, 90);
}
