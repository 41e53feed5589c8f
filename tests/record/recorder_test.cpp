// record::Recorder, the observer that writes a running World into a session (issue "Session
// recording to SQLite and bit-for-bit replay"): step numbering, what each table holds against what
// the world consumed and produced, rejected samples and malformed lines, meta, a recorder killed
// mid-batch, and never a blown-up state in a checkpoint.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cinttypes>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "record/excerpt.hpp"
#include "record/fingerprint.hpp"
#include "record/recorder.hpp"
#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "sim/input_source.hpp"
#include "sim/serialize.hpp"
#include "sim/state_editor.hpp"
#include "sim/world.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kScene = std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json";

std::string fresh(const std::string& name) {
  const std::string p = testing::TempDir() + "/recorder_" + std::to_string(getpid()) + "_" + name + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
  return p;
}

std::shared_ptr<const sim::Scene> default_scene() {
  static auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kScene));
  return sc;
}

// All three tools move for `seconds` (keyframes interpolated at the device rate, 1 kHz).
std::string trajectory(double seconds) {
  json t;
  t["staplesim_trajectory"] = 1;
  t["scene"] = "side_to_side";
  t["tools"]["forceps"]["keyframes"] = {{{"t_s", 0}, {"position_mm", {-60, 0, 80}}, {"jaw", 1}},
                                        {{"t_s", seconds}, {"position_mm", {-20, 10, 50}}, {"jaw", 0.2}}};
  t["tools"]["anvil"]["keyframes"] = {{{"t_s", 0}, {"position_mm", {-100, 17, 17}}},
                                      {{"t_s", seconds}, {"position_mm", {-10, 17, 17}}}};
  t["tools"]["cartridge"]["keyframes"] = {{{"t_s", 0}, {"position_mm", {-100, -17, 17}}},
                                          {{"t_s", seconds}, {"position_mm", {-10, -17, 17}}}};
  return t.dump();
}

struct Observed {
  std::vector<uint64_t> hashes;            // after step k
  std::vector<size_t> accepted, rejected;  // per step
  sim::Events events;
  uint64_t initial_hash = 0;
};

// Steps `world` with `src` until it ends (or `max_steps`), recording with `rec` and noting what the
// world did.
Observed run(sim::World& world, sim::InputSource& src, record::Recorder& rec, int64_t max_steps = -1) {
  Observed o;
  o.initial_hash = world.hash();
  struct Noting : sim::StepObserver {
    Observed& o;
    explicit Noting(Observed& out) : o(out) {}
    void after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult& r) override {
      o.hashes.push_back(w.hash());
      size_t acc = 0;
      for (const auto& so : r.samples) acc += so.accepted;
      o.accepted.push_back(acc);
      o.rejected.push_back(r.samples.size() - acc);
      o.events.insert(o.events.end(), r.events.begin(), r.events.end());
    }
  } noting(o);
  record::RecordingObserver recording(rec, &src);
  sim::RunLimits lim;
  if (max_steps >= 0) lim.end_step = world.step_count() + max_steps;
  sim::run_steps(world, &src, {&recording, &noting}, lim);
  return o;
}

TEST(Recorder, StepNumberingAndTablesMatchWhatTheWorldDid) {
  const auto sc = default_scene();
  const std::string db = fresh("numbering");
  sim::World world(sc);
  auto src = sim::open_trajectory_text(trajectory(1.234), "generated", *sc);
  record::RecorderOptions ro;
  ro.participant = "p-17";
  ro.cohort = "novice";
  ro.attempt = 3;
  ro.checkpoint_interval = 250;
  Observed o;
  {
    record::Recorder rec(db, world, ro);
    o = run(world, *src, rec);
    rec.finish(world, "completed");
    EXPECT_EQ(rec.rejected(), 0);
    size_t acc = 0;
    for (size_t a : o.accepted) acc += a;
    EXPECT_EQ(rec.samples(), static_cast<int64_t>(acc));
  }
  const int64_t n = static_cast<int64_t>(o.hashes.size());
  // Samples up to t = 1.234 s: step k holds the samples of (k ms, k + 1 ms], so 1234 steps.
  ASSERT_EQ(n, 1234);
  EXPECT_EQ(world.step_count(), n);

  const record::SessionReader r(db);
  // hashes: step k = the k-th World::step, hash of the state after it.
  const auto hs = r.hashes();
  ASSERT_EQ(static_cast<int64_t>(hs.size()), n);
  for (int64_t k = 0; k < n; ++k) {
    ASSERT_EQ(hs[k].step, k);
    ASSERT_EQ(hs[k].hash, o.hashes[k]) << k;
  }
  // samples: the accepted samples of step k under step k, exactly one applied per tool and step.
  std::map<int64_t, size_t> per_step;
  std::map<std::pair<int64_t, std::string>, int> applied;
  for (const record::SampleRow& s : r.samples()) {
    ++per_step[s.step];
    if (s.applied) ++applied[{s.step, s.tool}];
  }
  for (int64_t k = 0; k < n; ++k) ASSERT_EQ(per_step[k], o.accepted[k]) << k;
  EXPECT_EQ(per_step.size(), static_cast<size_t>(n));
  EXPECT_EQ(applied.size(), static_cast<size_t>(3 * n));  // three tools in every step
  for (const auto& [key, count] : applied) ASSERT_EQ(count, 1) << key.first << " " << key.second;
  EXPECT_EQ(r.tools(), (std::vector<std::string>{"forceps", "anvil", "cartridge"}));
  // events: exactly the world's, with their steps.
  const sim::Events ev = r.events();
  ASSERT_EQ(ev.size(), o.events.size());
  for (size_t i = 0; i < ev.size(); ++i) {
    EXPECT_EQ(ev[i].step, o.events[i].step);
    EXPECT_EQ(ev[i].kind(), o.events[i].kind());
    EXPECT_EQ(ev[i], o.events[i]);  // read back into the same struct, every field
  }
  // checkpoints: State::step of the stored state, every 250 steps from 0, plus the final state.
  std::vector<int64_t> steps;
  for (const auto& c : r.checkpoints()) steps.push_back(c.step);
  EXPECT_EQ(steps, (std::vector<int64_t>{0, 250, 500, 750, 1000, 1234}));
  for (int64_t c : steps) {
    const sim::State s = sim::deserialize_state(r.load_checkpoint(c));
    EXPECT_EQ(s.step, c);
    EXPECT_EQ(sim::state_hash(s), c == 0 ? o.initial_hash : o.hashes[c - 1]) << c;
  }
  // meta: the scene as run, this build, the options, the counts.
  EXPECT_EQ(r.scene_json(), sc->json_text);
  const auto blobs = r.mesh_blobs();
  ASSERT_EQ(blobs.size(), sc->mesh_blobs.size());
  for (size_t i = 0; i < blobs.size(); ++i) {
    bool found = false;
    for (const auto& b : sc->mesh_blobs) found |= b.path == blobs[i].path && b.bytes == blobs[i].bytes;
    EXPECT_TRUE(found) << blobs[i].path;
  }
  EXPECT_EQ(r.fingerprint(), record::current_build());
  const record::SessionMeta m = r.session_meta();
  EXPECT_EQ(m.layout_hash, sim::layout_hash());
  EXPECT_EQ(m.seed, sc->seed);
  EXPECT_EQ(m.dt, sc->dt);
  EXPECT_EQ(m.scene_name, "side_to_side");
  EXPECT_EQ(m.integrator, "implicit_euler");
  EXPECT_EQ(m.participant, "p-17");
  EXPECT_EQ(m.cohort, "novice");
  EXPECT_EQ(m.attempt, 3);
  EXPECT_EQ(m.checkpoint_interval, 250);
  EXPECT_EQ(r.status(), "completed");
  EXPECT_EQ(r.steps_recorded(), n);
  const record::TableCounts c = r.counts();
  EXPECT_EQ(r.meta_value("count_samples"), std::to_string(c.samples));
  EXPECT_EQ(r.meta_value("count_hashes"), std::to_string(n));
  EXPECT_EQ(r.meta_value("count_checkpoints"), "6");
  // And it replays.
  const replay::VerifyReport rep = replay::verify(db, {});
  EXPECT_TRUE(rep.ok) << rep.divergence;
  EXPECT_EQ(rep.steps_checked, n);
}

// Default checkpoint interval: one simulated second.
TEST(Recorder, DefaultCheckpointEverySimulatedSecond) {
  const auto sc = default_scene();
  const std::string db = fresh("default_interval");
  sim::World world(sc);
  auto src = sim::open_trajectory_text(trajectory(2.5), "generated", *sc);
  {
    record::Recorder rec(db, world, {});
    run(world, *src, rec);
    rec.finish(world, "completed");
  }
  const record::SessionReader r(db);
  std::vector<int64_t> steps;
  for (const auto& c : r.checkpoints()) steps.push_back(c.step);
  EXPECT_EQ(steps, (std::vector<int64_t>{0, 1000, 2000, 2500}));
  EXPECT_EQ(r.session_meta().checkpoint_interval, 1000);
}

// A live stream with bad lines: every rejected sample and malformed line is kept with its reason and
// its arrival order (seq shared with the accepted samples); replay, which does not feed them again,
// is still bit for bit.
TEST(Recorder, RejectedSamplesAndMalformedLinesAreKept) {
  const auto sc = default_scene();
  const std::string db = fresh("rejected");
  std::ostringstream nd;
  auto line = [&](int64_t t, const std::string& tool, const std::string& x, double jaw) {
    nd << "{\"t_us\":" << t << ",\"tool\":\"" << tool << "\",\"position_mm\":[" << x
       << ",0,80],\"orientation_wxyz\":[1,0,0,0],\"jaw\":" << jaw << ",\"buttons\":0}\n";
  };
  for (int n = 1; n <= 400; ++n) {
    line(n * 1000, "forceps", std::to_string(-60 + 0.05 * n), 1.0);
    if (n == 100) line(n * 1000, "scalpel", "0", 1);       // unknown tool
    if (n == 150) line(n * 1000, "forceps", "0", 1.5);     // jaw outside [0, 1]
    if (n == 200) line(n * 1000 - 500, "forceps", "0", 1);  // device time went backwards (late)
    if (n == 250) nd << "this is not json\n";             // malformed
    if (n == 300) nd << "{\"t_us\": 300000, \"tool\": \"forceps\"}\n";  // missing fields
    if (n == 350) line(n * 1000, "forceps", "1e999", 1);   // overflows to infinity: non-finite
  }
  std::istringstream in(nd.str());
  sim::World world(sc);
  auto src = sim::open_sample_stream(in, *sc, "<test stream>");
  Observed o;
  int64_t rejected = 0;
  {
    record::Recorder rec(db, world, {});
    o = run(world, *src, rec);
    rec.finish(world, "completed");
    rejected = rec.rejected();
    EXPECT_EQ(rec.samples(), 400);
  }
  const record::SessionReader r(db);
  const auto rej = r.rejected_samples();
  ASSERT_EQ(static_cast<int64_t>(rej.size()), rejected);
  ASSERT_EQ(rej.size(), 6u);
  int world_rejected = 0;
  for (size_t n : o.rejected) world_rejected += static_cast<int>(n);
  EXPECT_EQ(world_rejected, 4);  // the two malformed lines never reached the world
  std::map<std::string, int> reasons;
  for (const auto& x : rej) {
    EXPECT_FALSE(x.reason.empty());
    EXPECT_FALSE(x.raw.empty());
    if (x.reason.find("unknown tool") != std::string::npos) {
      ++reasons["tool"];
      EXPECT_EQ(x.tool, "scalpel");
      EXPECT_EQ(x.step, 99);  // t = 100 ms is the end of step 99
    }
    if (x.reason.find("jaw") != std::string::npos) ++reasons["jaw"];
    if (x.reason.find("backwards") != std::string::npos) ++reasons["backwards"];
    if (x.reason.find("non-finite") != std::string::npos) {
      ++reasons["inf"];
      EXPECT_NE(x.raw.find("Infinity"), std::string::npos) << x.raw;
    }
    if (x.raw == "this is not json") {
      ++reasons["malformed"];
      EXPECT_EQ(x.tool, "");
    }
    if (x.raw.find("300000") != std::string::npos && x.tool.empty()) ++reasons["missing"];
  }
  EXPECT_EQ(reasons, (std::map<std::string, int>{
                         {"backwards", 1}, {"inf", 1}, {"jaw", 1}, {"malformed", 1}, {"missing", 1}, {"tool", 1}}));
  // (step, seq) is unique across samples and rejected samples.
  std::set<std::pair<int64_t, int32_t>> keys;
  for (const auto& s : r.samples()) EXPECT_TRUE(keys.insert({s.step, s.seq}).second);
  for (const auto& x : rej) EXPECT_TRUE(keys.insert({x.step, x.seq}).second) << x.step << " " << x.seq;
  // The world's rejected-sample events are in the events table too.
  int64_t rejected_events = 0;
  for (const auto& e : r.events()) rejected_events += e.kind() == "rejected-sample";
  EXPECT_EQ(rejected_events, 4);
  const replay::VerifyReport rep = replay::verify(db, {});
  EXPECT_TRUE(rep.ok) << rep.divergence;
  EXPECT_EQ(rep.steps_checked, static_cast<int64_t>(o.hashes.size()));
}

// The recording process killed mid-batch (SIGKILL): the file is a valid database marked
// 'recording' holding exactly the committed batches, which replay verifies; an excerpt of it works.
TEST(Recorder, KilledMidBatchKeepsTheCommittedSteps) {
  const auto sc = default_scene();
  const std::string db = fresh("killed");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      sim::World world(sc);
      auto src = sim::open_trajectory_text(trajectory(3.0), "generated", *sc);
      record::RecorderOptions ro;
      ro.writer.batch_steps = 100;
      record::Recorder rec(db, world, ro);
      run(world, *src, rec, 1550);  // steps 0 .. 1549
      // Let the writer thread catch up with what was handed over (batches up to step 1499), so
      // that what is committed at the kill does not depend on the machine's load.
      usleep(500 * 1000);
      raise(SIGKILL);
    } catch (...) {
    }
    _exit(3);
  }
  int st = 0;
  ASSERT_EQ(waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL) << st;

  // The simulation thread hands the writer thread a batch every 100 steps (0 .. 99, ..., 900 .. 999
  // with the checkpoint at 1000, ..., 1400 .. 1499); the writer commits each one. Steps 1500 .. 1549,
  // still in the simulation thread's batch at the kill, are lost.
  const int64_t committed = 1500;
  {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(h, "PRAGMA integrity_check", -1, &s, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "ok");
    sqlite3_finalize(s);
    sqlite3_close(h);
  }
  const record::SessionReader r(db);
  EXPECT_EQ(r.status(), "recording");
  EXPECT_EQ(r.steps_recorded(), committed);
  const auto hs = r.hashes();
  ASSERT_EQ(static_cast<int64_t>(hs.size()), committed);
  EXPECT_EQ(hs.back().step, committed - 1);
  // Three tools, one sample each per step, and step 0 also holds the samples of t = 0.
  EXPECT_EQ(r.counts().samples, 3 * committed + 3);
  EXPECT_EQ(r.checkpoints().size(), 2u);          // 0 and 1000
  const replay::VerifyReport rep = replay::verify(db, {});
  EXPECT_TRUE(rep.ok) << rep.divergence;
  EXPECT_EQ(rep.steps_checked, committed);

  // Excerpt from the WAL-mode file of the killed session.
  const std::string ex = fresh("killed_excerpt");
  const record::ExcerptResult e = record::write_excerpt(db, ex, {1200, committed, false});
  EXPECT_EQ(e.start_step, 1000);
  const replay::VerifyReport re = replay::verify(ex, {});
  EXPECT_TRUE(re.ok) << re.divergence;
  EXPECT_EQ(re.steps_checked, committed - 1000);
  EXPECT_EQ(record::SessionReader(ex).status(), "recording");  // the excerpt is of an interrupted recording
}

// A blown-up state (NaN) is never stored as a checkpoint, even when one is due at it: the last good
// checkpoint stands, and the hashes still cover every step up to the unstable one. The NaN is put
// into the state directly: the scene's stability limits stop a real blow-up (speed, stretch) before
// it reaches inf/NaN.
TEST(Recorder, NeverCheckpointsANonFiniteState) {
  const auto sc = default_scene();
  const std::string db = fresh("blowup");
  sim::World world(sc);
  record::RecorderOptions ro;
  ro.checkpoint_interval = 50;
  std::istringstream none;
  auto src = sim::open_sample_stream(none, *sc, "<none>");
  Observed o;
  {
    record::Recorder rec(db, world, ro);
    o = run(world, *src, rec, 99);  // steps 0 .. 98: checkpoints 0 and 50
    sim::testing::edit_state(world).x[7].y = std::numeric_limits<double>::quiet_NaN();
    const Observed last = run(world, *src, rec, 1);  // step 99: unstable, a checkpoint due at 100
    ASSERT_EQ(last.events.size(), 1u);
    o.events = last.events;
    rec.finish(world, "failed:instability");
  }
  EXPECT_EQ(o.events.back().kind(), "instability");
  EXPECT_EQ(o.events.back().step, 99);
  const sim::InstabilityEvent& p = *o.events.back().as<sim::InstabilityEvent>();
  EXPECT_NE(p.reason.find("non-finite"), std::string::npos) << p.reason;
  EXPECT_TRUE(world.stopped());
  const record::SessionReader r(db);
  EXPECT_EQ(r.hashes().size(), 100u);
  std::vector<int64_t> steps;
  for (const auto& c : r.checkpoints()) steps.push_back(c.step);
  EXPECT_EQ(steps, (std::vector<int64_t>{0, 50}));  // not the blown-up state at 100
  EXPECT_EQ(r.status(), "failed:instability");
  // A world that stopped consumes nothing (sim::run_steps takes no step of it; World::step of it
  // returns no sample outcome, tests/sim/world_test.cpp): recording such a step is refused, not misread.
  EXPECT_EQ(sim::run_steps(world, src.get(), {}, {world.step_count() + 1, {}}).steps, 0);
  sim::InputFrame f;
  f.samples.push_back(sim::HapticSample{});
  sim::StepResult stopped;
  stopped.stable = false;
  record::Recorder again(fresh("blowup_again"), world, ro);
  EXPECT_THROW(again.on_step(world, f, stopped, {}), std::logic_error);
}

}  // namespace
