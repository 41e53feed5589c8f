// Every consumer steps through sim::run_steps, so every path through a session gives the same state
// hashes: `staplesim record` (cached, tests/replay/fixtures.hpp), the library recorder driven here,
// `staplesim run` on the same input, replay::verify, and the render/export path
// (Replayer::world_at + advance). And the events are data, not timings: two recordings of the same
// session have byte-identical events tables.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "record/event_json.hpp"
#include "record/excerpt.hpp"
#include "record/recorder.hpp"
#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "sim/step_loop.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string hex16(uint64_t v) {
  char b[20];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

// The events table as the sqlite3 shell prints it: every byte of every row.
std::string events_table(const std::string& db) {
  return rrtest::sqlite_shell(db, "SELECT step, seq, kind, payload FROM events ORDER BY step, seq", true);
}

// The session recorded again in this process through record::Recorder and sim::run_steps.
const std::string& library_recording() {
  static const std::string path = [] {
    const std::string p = testing::TempDir() + "/paths_" + std::to_string(getpid()) + ".db";
    for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
    auto sc = std::make_shared<const sim::Scene>(sim::load_scene(rrtest::scene_path()));
    auto src = sim::open_trajectory(rrtest::trajectory_path(), *sc);
    sim::World w(sc);
    record::Recorder rec(p, w, record::RecorderOptions{});
    record::RecordingObserver obs(rec, src.get());
    const sim::RunOutcome out = sim::run_steps(w, src.get(), {&obs}, {});
    EXPECT_TRUE(out.stable && out.source_ended);
    rec.finish(w, "completed", src->take_malformed());
    return p;
  }();
  return path;
}

TEST(StepPaths, TwoRecordingsHaveByteIdenticalEventsTablesAndHashes) {
  const rrtest::Recorded& cli = rrtest::full_session();
  const std::string& lib = library_recording();
  const std::string a = events_table(cli.db), b = events_table(lib);
  EXPECT_GT(a.size(), 100u) << a;
  EXPECT_EQ(a, b);
  if (rrtest::using_expert()) {
    // The split and join happened (their payloads held wall-clock timings before), with numbers
    // as rounded (1 um lengths) and no timing field.
    EXPECT_NE(a.find("|split|"), std::string::npos);
    EXPECT_NE(a.find("|join|"), std::string::npos);
  }
  EXPECT_EQ(a.find("timing_us"), std::string::npos);
  const record::SessionReader rc(cli.db), rl(lib);
  EXPECT_EQ(rc.hashes(), rl.hashes());
  EXPECT_EQ(rc.events(), rl.events());
  // Every event reads back into the struct it was written from: written again, the same bytes.
  for (const sim::Event& e : rl.events()) {
    const sim::Event again = record::event_from_row(e.step, e.kind(), record::event_payload(e), "again");
    EXPECT_EQ(again, e) << e.kind() << " " << record::event_payload(e);
  }
}

TEST(StepPaths, RunVerifyAndRenderPathsGiveTheRecordedHashes) {
  const rrtest::Recorded& s = rrtest::short_session();  // 3 s
  const record::SessionReader rd(s.db);
  const std::vector<record::HashRow> hashes = rd.hashes();
  ASSERT_EQ(static_cast<int64_t>(hashes.size()), s.steps);
  // run: the same input for the same time, final hash and events.
  const clitest::Result r = clitest::run("run --scene " + rrtest::scene_path() + " --input " + rrtest::trajectory_path() +
                                         " --seconds " + std::to_string(s.seconds) + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["steps"].get<int64_t>(), s.steps);
  EXPECT_EQ(j["final_hash"].get<std::string>(), hex16(hashes.back().hash));
  size_t replayable = 0;
  for (const sim::Event& e : rd.events()) {
    if (e.kind() == "rejected-sample") continue;
    ASSERT_LT(replayable, j["events"].size());
    const json& x = j["events"][replayable++];
    EXPECT_EQ(x["step"].get<int64_t>(), e.step);
    EXPECT_EQ(x["kind"].get<std::string>(), e.kind());
    EXPECT_EQ(x["payload"].dump(), record::event_payload(e));
  }
  // verify: every step's hash and events, serial and parallel.
  for (int jobs : {1, 2}) {
    replay::VerifyOptions vo;
    vo.jobs = jobs;
    const replay::VerifyReport rep = replay::verify(s.db, vo);
    EXPECT_TRUE(rep.ok) << rep.divergence;
    EXPECT_EQ(rep.steps_checked, s.steps);
  }
  // render / export at a time: a world from a checkpoint, advanced with the recorded frames.
  replay::Replayer rp(s.db);
  for (int64_t at : {int64_t{0}, int64_t{1234}, s.steps - 500}) {
    std::unique_ptr<sim::World> w = rp.world_at(at);
    ASSERT_EQ(w->step_count(), at);
    if (at > 0) EXPECT_EQ(hex16(w->hash()), hex16(rd.hash_at(at - 1).value_or(0))) << at;
    std::vector<uint64_t> got;
    sim::CallbackObserver obs([&](const sim::World& x, const sim::InputFrame&, const sim::StepResult&) { got.push_back(x.hash()); });
    rp.advance(*w, at + 300, {&obs});
    ASSERT_EQ(got.size(), 300u);
    for (int64_t i = 0; i < 300; ++i) ASSERT_EQ(hex16(got[i]), hex16(rd.hash_at(at + i).value_or(0))) << "step " << at + i;
  }
}

// An edited event diverges while the state stays the same: `staplesim replay` says so instead of
// announcing differing parts and listing none.
TEST(StepPaths, ReplayListsDifferingPartsOnlyWhenSomeDiffer) {
  if (!rrtest::using_expert()) GTEST_SKIP() << "needs the expert session's grasp at 6.9 s";
  const std::string ex = testing::TempDir() + "/paths_edit_" + std::to_string(getpid()) + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(ex + s);
  record::write_excerpt(rrtest::full_session().db, ex, {6000, 8000, false});
  // "particles":5 -> 6 (no double quote in the SQL: it goes through the shell's double quotes; the
  // per-limb count is followed by a brace, not a comma).
  rrtest::sqlite_shell(ex, "UPDATE events SET payload = replace(payload, ':5,', ':6,') WHERE kind = 'grasp'", false);
  ASSERT_NE(rrtest::sqlite_shell(ex, "SELECT payload FROM events WHERE kind = 'grasp'", true).find(":6,"), std::string::npos);
  ASSERT_EQ(rrtest::sqlite_count(ex, "SELECT count(*) FROM events WHERE kind = 'grasp'"), 1);
  const clitest::Result r = clitest::run("replay " + ex);
  EXPECT_EQ(r.code, 3) << r.out << r.err;
  EXPECT_NE(r.out.find("DIVERGED at step 6900"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("these parts differ"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no part of the state differs"), std::string::npos) << r.out;
}

}  // namespace
