// sim::run_steps, the one step loop: it steps exactly like calling World::step in a loop (same
// hash every step), honours its limits and observers, and is the only loop over World::step in
// the code base (checked by reading the sources).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "sim/step_loop.hpp"
#include "sim/world.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kSrc = STAPLESIM_SOURCE_DIR;

std::shared_ptr<const sim::Scene> scene() {
  static auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  return sc;
}

// A frame moving the forceps along x, one sample per step at the window's end.
sim::InputFrame forceps_frame(int64_t k) {
  sim::InputFrame f;
  sim::HapticSample s;
  s.tool = "forceps";
  s.device_time_us = sim::step_end_time_us(scene()->dt, k);
  s.position_mm = {-60.0 + 0.02 * static_cast<double>(k), 0, 80};
  s.jaw = 1;
  f.samples.push_back(s);
  return f;
}

// A call of a `step` member with an argument.
const std::regex& world_step_call() {
  static const std::regex r(R"((\.|->)\s*step\s*\(\s*[^)\s])");
  return r;
}

// Records the order of the observer calls and the hash after every step.
struct Log : sim::StepObserver {
  std::vector<std::string> calls;
  std::vector<uint64_t> hashes;
  int64_t done_after = -1;
  int64_t steps = 0;
  void begin(const sim::World& w) override { calls.push_back("begin " + std::to_string(w.step_count())); }
  void after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult&) override {
    ++steps;
    hashes.push_back(w.hash());
  }
  void end(const sim::World& w) override { calls.push_back("end " + std::to_string(w.step_count())); }
  bool done() const override { return done_after >= 0 && steps >= done_after; }
};

// This is the reference loop: run_steps must step exactly like it.
TEST(StepLoop, SameHashesAsCallingWorldStepDirectly) {
  std::vector<sim::InputFrame> frames;
  for (int64_t k = 0; k < 200; ++k) frames.push_back(forceps_frame(k));
  std::vector<uint64_t> direct;
  {
    sim::World w(scene());
    for (const sim::InputFrame& f : frames) {
      ASSERT_TRUE(w.step(f).stable);
      direct.push_back(w.hash());
    }
  }
  sim::World w(scene());
  sim::FrameList src(frames);
  Log log;
  const sim::RunOutcome out = sim::run_steps(w, &src, {&log}, {});
  EXPECT_EQ(out.steps, 200);
  EXPECT_TRUE(out.source_ended && out.stable && !out.stopped && !out.observer_done);
  EXPECT_EQ(log.hashes, direct);
  EXPECT_EQ(log.calls, (std::vector<std::string>{"begin 0", "end 200"}));
}

TEST(StepLoop, LimitsStopAndObserverDone) {
  sim::World w(scene());
  Log log;
  // Without a source and without an end step nothing is stepped.
  EXPECT_EQ(sim::run_steps(w, nullptr, {&log}, {}).steps, 0);
  // An end step runs empty frames up to it, also past the end of a source.
  sim::FrameList two({forceps_frame(0), forceps_frame(1)});
  sim::RunLimits lim;
  lim.end_step = 5;
  sim::RunOutcome out = sim::run_steps(w, &two, {&log}, lim);
  EXPECT_EQ(out.steps, 5);
  EXPECT_EQ(w.step_count(), 5);
  EXPECT_FALSE(out.source_ended);
  // stop is asked before every step.
  int asked = 0;
  lim.end_step = 100;
  lim.stop = [&] { return ++asked > 3; };
  out = sim::run_steps(w, nullptr, {&log}, lim);
  EXPECT_TRUE(out.stopped);
  EXPECT_EQ(out.steps, 3);
  EXPECT_EQ(w.step_count(), 8);
  // An observer's done() ends the run after the step it became true.
  lim.stop = {};
  log.done_after = log.steps + 2;
  out = sim::run_steps(w, nullptr, {&log}, lim);
  EXPECT_TRUE(out.observer_done);
  EXPECT_EQ(out.steps, 2);
  EXPECT_EQ(w.step_count(), 10);
}

// The check behind "nothing else loops over World::step": every call of a `step` member with an
// argument (World::step takes a frame; SQLite statements' step() takes none) in the sources must be
// in sim/step_loop.cpp or in one of the files below, which test World::step itself.
TEST(StepLoop, NoOtherLoopOverWorldStep) {
  const std::set<std::string> allowed = {
      "sim/step_loop.cpp",                // the loop
      "tests/sim/step_loop_test.cpp",     // its reference loop (above)
      "tests/sim/world_test.cpp",         // World::step: hash sequences, equilibrium, instability
      "tests/sim/numerics_test.cpp",      // World::step: integrator numerics and the stability detector
      "tests/sim/tools_test.cpp",         // World::step: what one step does with tool input
      "tests/sim/input_test.cpp",         // World::step: sample acceptance and application rules
      "tests/sim/split_join_test.cpp",    // prescribes particle motion through sim::testing::StateEditor between steps
      "tests/sim/tissue_shape_test.cpp",  // World::step: shape, contact and energy of the tissue model per step
      "tests/sim/contact_cache_test.cpp", // World::step: its contact list against a fresh broadphase per step
      "tests/sim/energy_check_test.cpp",  // World::step: the energy check of one step
      "tests/sim/parallel_step_test.cpp", // World::step: the same bits with 1 and 2 threads, step by step
      "tests/sim/contact_rest_test.cpp",  // World::step: contact terms with and without the rest shape per step
  };
  const std::regex& call = world_step_call();
  std::vector<std::string> found;
  int files = 0;
  for (const char* dir : {"sim", "record", "replay", "scoring", "cli", "bench", "tests"}) {
    for (const fs::directory_entry& e : fs::recursive_directory_iterator(kSrc + "/" + dir)) {
      const std::string ext = e.path().extension().string();
      if (!e.is_regular_file() || (ext != ".cpp" && ext != ".hpp" && ext != ".h")) continue;
      ++files;
      const std::string rel = fs::relative(e.path(), kSrc).generic_string();
      std::ifstream in(e.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n) {
        const std::string code = line.substr(0, line.find("//"));
        if (std::regex_search(code, call) && !allowed.count(rel))
          found.push_back(rel + ":" + std::to_string(n) + ": " + line);
      }
    }
  }
  EXPECT_GT(files, 100);  // the walk saw the code base
  std::ostringstream msg;
  for (const std::string& f : found) msg << "\n  " << f;
  EXPECT_TRUE(found.empty()) << "loops over World::step outside sim::run_steps (use sim::run_steps with a "
                                "StepObserver, or add a World::step test to the list):"
                             << msg.str();
}

// The regular expression finds the calls it is meant to find and not SQLite's step().
TEST(StepLoop, TheCheckSeesWorldStepCalls) {
  const std::regex& call = world_step_call();
  for (const char* yes : {"w.step(none);", "const auto r = world->step(frame);", "a.step( f )", "x.step(sim::InputFrame{})"})
    EXPECT_TRUE(std::regex_search(std::string(yes), call)) << yes;
  for (const char* no : {"while (s.step()) {", "if (!jm.step() || x)", "check.step()", "w.step_count()"})
    EXPECT_FALSE(std::regex_search(std::string(no), call)) << no;
}

}  // namespace

namespace {

// bench/ and cli/ are compiled into one executable but do not include each other's headers the
// wrong way round: the verbs may run a bench suite (cli/cmd_bench.cpp), a bench never reaches into
// the CLI (what both need is in common/).
TEST(Layering, BenchIncludesNoCliHeader) {
  const std::regex inc(R"(^\s*#\s*include\s*"cli/)");
  std::vector<std::string> found;
  for (const fs::directory_entry& e : fs::directory_iterator(kSrc + "/bench")) {
    std::ifstream in(e.path());
    std::string line;
    for (int n = 1; std::getline(in, line); ++n)
      if (std::regex_search(line, inc)) found.push_back(e.path().filename().string() + ":" + std::to_string(n) + ": " + line);
  }
  std::ostringstream msg;
  for (const std::string& f : found) msg << "\n  " << f;
  EXPECT_TRUE(found.empty()) << msg.str();
}

}  // namespace

namespace {

// A session's state changes only through World::step: the simulator, recorder, replay, scoring and
// the CLI never edit it from outside (sim::testing::StateEditor is for tests and benches only).
TEST(Layering, NoStateEditorOutsideTestsAndBenches) {
  const std::regex use(R"(StateEditor|edit_state\s*\(|mutable_state\s*\()");
  std::vector<std::string> found;
  for (const char* dir : {"sim", "record", "replay", "scoring", "cli", "common"}) {
    if (!fs::exists(kSrc + "/" + dir)) continue;
    for (const fs::directory_entry& e : fs::recursive_directory_iterator(kSrc + "/" + dir)) {
      const std::string rel = fs::relative(e.path(), kSrc).generic_string();
      if (!e.is_regular_file() || rel == "sim/state_editor.hpp" || rel == "sim/world.hpp") continue;
      std::ifstream in(e.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n)
        if (std::regex_search(line.substr(0, line.find("//")), use)) found.push_back(rel + ":" + std::to_string(n));
    }
  }
  std::ostringstream msg;
  for (const std::string& f : found) msg << "\n  " << f;
  EXPECT_TRUE(found.empty()) << "state edited outside World::step:" << msg.str();
}

}  // namespace
