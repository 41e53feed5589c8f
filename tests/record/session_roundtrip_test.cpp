// Writing and reading a session: every table round-trips exactly, batching commits what it says,
// the writer refuses to overwrite, a finished file is one self-contained file, reading changes
// nothing, and the stock sqlite3 shell reads it.
#include <gtest/gtest.h>

#include <string>
#include <unistd.h>
#include <sqlite3.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "record/fingerprint.hpp"
#include "record/schema.hpp"
#include "record/session_bench.hpp"
#include "record/session_reader.hpp"
#include "record/session_writer.hpp"
#include "sim/error.hpp"
#include "sim/hash.hpp"

namespace {

using namespace record;
namespace fs = std::filesystem;

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
uint64_t file_digest(const std::string& path) { return sim::hash_bytes(read_bytes(path)); }

std::string fresh_path(const std::string& name) {
  const std::string p = testing::TempDir() + "record_rt_" + std::to_string(getpid()) + "_" + name + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
  return p;
}

SessionMeta make_meta() {
  SessionMeta m;
  m.scene_name = "side_to_side";
  m.scene_json = "{\"name\": \"side_to_side\", \"note\": \"caf\xc3\xa9 'quoted' \\\"x\\\"\"}\n";
  m.meshes = {{"meshes/limb_a.obj", std::string("v 0 0 0\nv 1 0 0\0binary\xff\x00tail", 27)},
              {"meshes/limb_b.obj", "v 0 0 1\n"},
              {"meshes/empty.obj", ""}};
  m.seed = std::numeric_limits<uint64_t>::max() - 5;  // does not fit int64
  m.dt = 0.001;
  m.integrator = "implicit_euler";
  m.layout_hash = 0xFEDCBA9876543210ull;
  m.participant = "P07";
  m.cohort = "novice";
  m.attempt = 3;
  m.checkpoint_interval = 4;
  return m;
}

sim::QuantizedSample sample_with(int64_t base) {
  sim::QuantizedSample q;
  q.device_time_us = base * 1000 - 17;
  q.pos_um[0] = -base * 31;
  q.pos_um[1] = base * 1000003;
  q.pos_um[2] = -9000000000000000000 + base;
  q.quat[0] = 9999999;
  q.quat[1] = -base;
  q.quat[2] = std::numeric_limits<int32_t>::min();
  q.quat[3] = std::numeric_limits<int32_t>::max();
  q.jaw = static_cast<int32_t>(base % 10001);
  q.buttons = base % 2 ? 0xFFFFFFFFu : 1u;
  return q;
}

struct Expected {
  std::vector<SampleRow> samples;
  std::vector<RejectedRow> rejected;
  sim::Events events;
  std::vector<HashRow> hashes;
  std::vector<std::pair<int64_t, std::string>> checkpoints;
  std::vector<QuestionnaireAnswer> answers;
};

// Steps 1..12: two tools, sometimes two samples of one tool in a step, a rejected sample every
// 5th step, events, a hash every step, checkpoints at 4 (keyframe), 8 (delta), 12 (other length).
Expected write_session(const std::string& path, WriterOptions opt = {}) {
  Expected x;
  SessionWriter w = SessionWriter::create(path, make_meta(), opt);
  const std::string k4 = synthetic_state_blob(60, 200, 4);
  for (int64_t s = 1; s <= 12; ++s) {
    int32_t seq = 0;
    const bool twice = s % 3 == 0;
    auto add = [&](const std::string& tool, int64_t b, bool applied) {
      SampleRow r{s, seq++, tool, sample_with(b), applied};
      w.add_sample(r.step, r.seq, r.tool, r.q);
      x.samples.push_back(r);
    };
    add("forceps_left", s * 10, !twice);
    if (twice) add("forceps_left", s * 10 + 1, true);
    if (s % 5 == 0) {
      RejectedRow r{s, seq++, s == 10 ? "" : "stapler", "{\"tool\":\"stapler\",\"pos_mm\":[1e999,0,0]}\n'q'",
                    "position is not finite"};
      w.add_rejected(r.step, r.seq, r.tool, r.raw, r.reason);
      x.rejected.push_back(r);
    }
    add("stapler_anvil", s * 10 + 2, true);
    if (s % 4 == 1) {
      for (int32_t e = 0; e < 2; ++e) {
        sim::Event ev{s, {}};
        if (e == 0) ev.data = sim::GraspEvent{"forceps_\xc3\xa9", s, {{"A", s}}, 0.25};
        else ev.data = sim::SplitEvent{sim::CutSpec{s, 0, 1, 3, 4, -1}, sim::SplitStats{}};
        w.add_event(ev, e);
        x.events.push_back(ev);
      }
    }
    const uint64_t h = s == 7 ? std::numeric_limits<uint64_t>::max() : (0x8000000000000000ull | uint64_t(s) * 977);
    w.add_hash(s, h);
    x.hashes.push_back({s, h});
    if (s % 4 == 0) {
      std::string blob = s == 12 ? synthetic_state_blob(61, 200, s) : synthetic_state_blob(60, 200, s);
      if (s == 8) blob = k4, blob[100] ^= 1, blob[5000] ^= 0x40;  // a small change against the keyframe
      w.add_checkpoint(s, blob);
      x.checkpoints.emplace_back(s, blob);
    }
    w.end_step(s);
  }
  // One checkpoint per explicit encoding too (steps beyond the last ended one are still open).
  const std::string raw_blob(std::string("raw\0state", 9)), zlib_blob = synthetic_state_blob(10, 20, 13);
  w.add_checkpoint(13, raw_blob, CheckpointEncoding::Raw);
  w.add_checkpoint(14, zlib_blob, CheckpointEncoding::Zlib);
  x.checkpoints.emplace_back(13, raw_blob);
  x.checkpoints.emplace_back(14, zlib_blob);
  x.answers = {{"P07", "q1_realism", 5, 4, ""}, {"P07", "q2_usefulness", 7, std::nullopt, "free text only \xe2\x9c\x93"}};
  for (const auto& a : x.answers) w.add_questionnaire(a);
  w.finish();
  return x;
}

TEST(SessionRoundTrip, EveryTableReadsBackExactly) {
  const std::string path = fresh_path("every_table");
  const Expected x = write_session(path);
  SessionReader r(path);
  EXPECT_EQ(r.format_version(), kFormatVersion);

  const SessionMeta in = make_meta(), out = r.session_meta();
  EXPECT_EQ(out.scene_name, in.scene_name);
  EXPECT_EQ(out.scene_json, in.scene_json);
  EXPECT_EQ(r.scene_json(), in.scene_json);
  EXPECT_EQ(out.seed, in.seed);
  EXPECT_EQ(out.dt, in.dt);  // bit-exact
  EXPECT_EQ(out.integrator, in.integrator);
  EXPECT_EQ(out.layout_hash, in.layout_hash);
  EXPECT_EQ(out.participant, in.participant);
  EXPECT_EQ(out.cohort, in.cohort);
  EXPECT_EQ(out.attempt, in.attempt);
  EXPECT_EQ(out.checkpoint_interval, in.checkpoint_interval);
  ASSERT_EQ(out.meshes.size(), 3u);  // ordered by path
  EXPECT_EQ(out.meshes[0].path, "meshes/empty.obj");
  EXPECT_EQ(out.meshes[0].bytes, "");
  EXPECT_EQ(out.meshes[1].path, "meshes/limb_a.obj");
  EXPECT_EQ(out.meshes[1].bytes, in.meshes[0].bytes);
  EXPECT_EQ(out.meshes[1].bytes.size(), 27u);
  EXPECT_EQ(out.meshes[2].bytes, in.meshes[1].bytes);

  EXPECT_EQ(r.fingerprint(), current_build());
  EXPECT_FALSE(r.fingerprint().cpu_features.empty());
  EXPECT_EQ(r.status(), "completed");
  EXPECT_TRUE(r.completed());
  EXPECT_EQ(r.steps_recorded(), 12);
  const auto meta = r.meta();
  EXPECT_EQ(meta.at("format"), "staplesim-session");
  EXPECT_EQ(meta.at("format_version"), "3");
  EXPECT_EQ(meta.at("dt_us"), "1000");
  EXPECT_EQ(meta.at("seed"), "18446744073709551610");
  EXPECT_EQ(meta.at("dt"), "0.001");
  EXPECT_EQ(meta.at("layout_hash"), "0xfedcba9876543210");
  EXPECT_EQ(meta.at("batch_steps"), "100");
  EXPECT_EQ(meta.at("count_samples"), std::to_string(x.samples.size()));
  EXPECT_EQ(meta.at("count_rejected_samples"), "2");
  EXPECT_EQ(meta.at("count_events"), std::to_string(x.events.size()));
  EXPECT_EQ(meta.at("count_hashes"), "12");
  EXPECT_EQ(meta.at("count_checkpoints"), "5");
  EXPECT_EQ(meta.at("started_utc").size(), 20u);  // 2026-01-01T00:00:00Z
  EXPECT_EQ(meta.at("finished_utc").size(), 20u);
  EXPECT_THROW(r.meta_value("no_such_key"), sim::InputError);

  EXPECT_EQ(r.tools(), (std::vector<std::string>{"forceps_left", "stapler_anvil"}));
  EXPECT_EQ(r.samples(), x.samples);
  EXPECT_EQ(x.samples.size(), 28u);  // 12 steps x 2 tools + 4 doubled
  EXPECT_EQ(r.rejected_samples(), x.rejected);
  EXPECT_EQ(r.events().size(), x.events.size());
  for (size_t i = 0; i < x.events.size() && i < r.events().size(); ++i) {
    EXPECT_EQ(r.events()[i].step, x.events[i].step);
    EXPECT_EQ(r.events()[i], x.events[i]);
  }
  EXPECT_EQ(r.hashes(), x.hashes);
  EXPECT_EQ(r.hash_at(7), std::numeric_limits<uint64_t>::max());
  EXPECT_EQ(r.hash_at(99), std::nullopt);

  // Ranges are half-open [from, to) and ordered by (step, seq).
  const auto mid = r.samples(3, 6);
  ASSERT_EQ(mid.size(), 7u);  // steps 3 (3 samples), 4, 5
  EXPECT_EQ(mid.front().step, 3);
  EXPECT_EQ(mid.back().step, 5);
  EXPECT_EQ(r.hashes(5, 8), (std::vector<HashRow>{x.hashes[4], x.hashes[5], x.hashes[6]}));
  EXPECT_EQ(r.events(2, 6).size(), 2u);
  EXPECT_EQ(r.rejected_samples(6, 100).size(), 1u);

  const auto cps = r.checkpoints();
  ASSERT_EQ(cps.size(), 5u);
  EXPECT_EQ(cps[0].encoding, "shuffle8+zlib");
  EXPECT_FALSE(cps[0].base_step);
  EXPECT_EQ(cps[1].encoding, "xor+shuffle8+zlib");
  EXPECT_EQ(cps[1].base_step, 4);
  EXPECT_LT(cps[1].stored_bytes * 20, cps[0].stored_bytes);  // two flipped bits cost almost nothing
  EXPECT_EQ(cps[2].encoding, "shuffle8+zlib");  // a different length: a new keyframe
  EXPECT_EQ(cps[3].encoding, "raw");
  EXPECT_EQ(cps[4].encoding, "zlib");
  for (size_t i = 0; i < cps.size(); ++i) {
    EXPECT_EQ(cps[i].step, x.checkpoints[i].first);
    EXPECT_EQ(cps[i].size, static_cast<int64_t>(x.checkpoints[i].second.size()));
    EXPECT_EQ(r.load_checkpoint(cps[i].step), x.checkpoints[i].second) << cps[i].step;
  }
  EXPECT_EQ(r.checkpoint_at_or_before(11), 8);
  EXPECT_EQ(r.checkpoint_at_or_before(3), std::nullopt);
  EXPECT_THROW(r.load_checkpoint(5), sim::InputError);

  EXPECT_EQ(r.questionnaire(), x.answers);
  const TableCounts c = r.counts();
  EXPECT_EQ(c, (TableCounts{3, 2, 28, 2, static_cast<int64_t>(x.events.size()), 12, 5, 2}));
}

TEST(SessionRoundTrip, FinishedFileIsOneSelfContainedFileInRollbackMode) {
  const std::string path = fresh_path("self_contained");
  write_session(path);
  EXPECT_FALSE(fs::exists(path + "-wal"));
  EXPECT_FALSE(fs::exists(path + "-shm"));
  const std::string bytes = read_bytes(path);
  ASSERT_GE(bytes.size(), 100u);
  EXPECT_EQ(bytes[18], 1);  // legacy (rollback journal) file format version, not WAL (2)
  EXPECT_EQ(bytes[19], 1);
}

TEST(SessionRoundTrip, ReadingChangesNothingAndCreatesNoSideFiles) {
  const std::string path = fresh_path("read_only");
  write_session(path);
  const uint64_t before = file_digest(path);
  const auto mtime = fs::last_write_time(path);
  {
    SessionReader r(path);
    r.meta();
    r.samples();
    r.rejected_samples();
    r.events();
    r.hashes();
    for (const auto& c : r.checkpoints()) r.load_checkpoint(c.step);
    r.questionnaire();
    r.mesh_blobs();
    r.counts();
    EXPECT_FALSE(fs::exists(path + "-wal"));
    EXPECT_FALSE(fs::exists(path + "-shm"));
  }
  EXPECT_EQ(file_digest(path), before);
  EXPECT_EQ(fs::last_write_time(path), mtime);
  EXPECT_FALSE(fs::exists(path + "-journal"));
}

TEST(SessionRoundTrip, RefusesToOverwriteUnlessTold) {
  const std::string path = fresh_path("overwrite");
  write_session(path);
  const uint64_t before = file_digest(path);
  try {
    SessionWriter::create(path, make_meta());
    FAIL() << "overwrote an existing file";
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find("refusing to overwrite"), std::string::npos) << e.what();
  }
  EXPECT_EQ(file_digest(path), before);
  WriterOptions opt;
  opt.overwrite = true;
  {
    SessionWriter w = SessionWriter::create(path, make_meta(), opt);
    w.add_hash(1, 42);
    w.end_step(1);
    w.finish();
  }
  SessionReader r(path);
  EXPECT_EQ(r.counts().hashes, 1);
  EXPECT_EQ(r.counts().samples, 0);
}

// With batch_steps = 10 a second connection sees exactly the rows of the committed batches: a batch
// is committed when it covers 10 ended steps, and a checkpoint commits at once (starting a new batch).
TEST(SessionRoundTrip, BatchesCommitEveryNStepsAndOnCheckpoints) {
  const std::string path = fresh_path("batching");
  WriterOptions opt;
  opt.batch_steps = 10;
  SessionWriter w = SessionWriter::create(path, make_meta(), opt);
  EXPECT_EQ(w.commits(), 1);  // creation
  sqlite3* peek = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &peek, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  auto visible = [&](const char* sql) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(peek, sql, -1, &s, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_step(s), SQLITE_ROW);
    const int64_t v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
  };
  // Commits expected at end_step 10 and 20, at the checkpoint of step 23 (before its end_step), then
  // after 10 more end_steps (23..32) at end_step 32.
  const std::vector<int64_t> commit_after_end = {10, 20, 32};
  int64_t committed_hashes = 0, committed_steps = 0, expected_commits = 1;
  for (int64_t s = 1; s <= 38; ++s) {
    w.add_sample(s, 0, "forceps", sample_with(s));
    w.add_hash(s, static_cast<uint64_t>(s));
    if (s == 23) {
      w.add_checkpoint(s, synthetic_state_blob(20, 40, s));  // commits the rows of steps 21..23 at once
      committed_hashes = 23;
      committed_steps = 22;
      ++expected_commits;
    }
    EXPECT_EQ(visible("SELECT count(*) FROM hashes"), committed_hashes) << "before end_step " << s;
    w.end_step(s);
    if (std::find(commit_after_end.begin(), commit_after_end.end(), s) != commit_after_end.end()) {
      committed_hashes = committed_steps = s;
      ++expected_commits;
    }
    EXPECT_EQ(visible("SELECT count(*) FROM hashes"), committed_hashes) << "after end_step " << s;
    EXPECT_EQ(visible("SELECT count(*) FROM samples"), committed_hashes) << s;
    EXPECT_EQ(visible("SELECT value FROM meta WHERE key = 'steps'"), committed_steps) << s;
    EXPECT_EQ(w.commits(), expected_commits) << s;
  }
  EXPECT_EQ(expected_commits, 5);
  {
    SessionReader live(path);  // a reader on the live file sees the same committed state
    EXPECT_EQ(live.status(), "recording");
    EXPECT_EQ(live.counts().hashes, 32);
    EXPECT_EQ(live.steps_recorded(), 32);
    EXPECT_EQ(live.checkpoints().size(), 1u);
  }
  sqlite3_close(peek);
  w.finish();
  SessionReader r(path);
  EXPECT_EQ(r.counts().hashes, 38);
  EXPECT_EQ(r.steps_recorded(), 38);
  EXPECT_EQ(r.status(), "completed");
}

TEST(SessionRoundTrip, DroppedWithoutFinishCommitsAndStaysRecording) {
  const std::string path = fresh_path("no_finish");
  {
    WriterOptions opt;
    opt.batch_steps = 10;
    SessionWriter w = SessionWriter::create(path, make_meta(), opt);
    for (int64_t s = 1; s <= 15; ++s) {
      w.add_hash(s, 7);
      w.end_step(s);
    }
    w.add_hash(16, 8);  // a step that never ended: its rows are kept too
  }
  // Closed without finish: the WAL was folded in on close, but the header still says WAL mode; the
  // reader opens it without creating -wal/-shm files and without changing a byte.
  EXPECT_FALSE(fs::exists(path + "-wal"));
  EXPECT_EQ(read_bytes(path)[18], 2);
  const uint64_t before = file_digest(path);
  SessionReader r(path);
  EXPECT_FALSE(fs::exists(path + "-wal"));
  EXPECT_FALSE(fs::exists(path + "-shm"));
  EXPECT_EQ(r.status(), "recording");
  EXPECT_FALSE(r.completed());
  EXPECT_EQ(r.steps_recorded(), 15);
  EXPECT_EQ(r.counts().hashes, 16);
  EXPECT_THROW(r.meta_value("finished_utc"), sim::InputError);
  EXPECT_EQ(file_digest(path), before);
}

TEST(SessionRoundTrip, UncreatablePathIsAnInputError) {
  const std::string path = testing::TempDir() + "no_such_dir_for_record/s.db";
  EXPECT_THROW(SessionWriter::create(path, make_meta()), sim::InputError);
  EXPECT_FALSE(fs::exists(path));
}

TEST(SessionRoundTrip, FailedStatusAndMisuse) {
  const std::string path = fresh_path("misuse");
  SessionWriter w = SessionWriter::create(path, make_meta());
  w.add_hash(1, 1);
  w.end_step(1);
  EXPECT_THROW(w.add_hash(1, 2), std::logic_error);       // step 1 already ended
  EXPECT_THROW(w.end_step(1), std::logic_error);
  w.add_sample(2, 0, "t", sample_with(1));
  EXPECT_THROW(w.add_sample(2, 0, "t", sample_with(2)), std::runtime_error);  // duplicate (step, seq)
  EXPECT_THROW(w.finish("done"), std::invalid_argument);
  EXPECT_THROW(w.finish("failed:"), std::invalid_argument);
  EXPECT_THROW(w.add_questionnaire({"P", "q", 5, 6, ""}), sim::InputError);
  w.add_hash(2, 2);  // every ended step has a hash, or the reader refuses the file (issue 15)
  w.end_step(2);
  w.finish("failed:instability");
  EXPECT_THROW(w.add_hash(3, 1), std::logic_error);
  SessionReader r(path);
  EXPECT_EQ(r.status(), "failed:instability");
  EXPECT_FALSE(r.completed());
  EXPECT_EQ(r.counts().samples, 1);
}

TEST(SessionRoundTrip, QuestionnaireAttachedAfterwardsAllOrNothing) {
  const std::string path = fresh_path("questionnaire");
  const Expected x = write_session(path);
  attach_questionnaire(path, {{"P08", "q1_realism", 5, 1, "rough"}, {"P08", "q2_usefulness", 7, 7, ""}});
  std::vector<QuestionnaireAnswer> all;
  {
    SessionReader r(path);
    all = r.questionnaire();
  }
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all[2], (QuestionnaireAnswer{"P08", "q1_realism", 5, 1, "rough"}));
  EXPECT_EQ(all[3].answer, 7);
  const uint64_t before = file_digest(path);
  auto expect_refused = [&](const std::vector<QuestionnaireAnswer>& a, const std::string& field, const std::string& what) {
    try {
      attach_questionnaire(path, a, "answers.json");
      ADD_FAILURE() << "accepted: " << what;
    } catch (const sim::InputError& e) {
      EXPECT_EQ(e.file(), "answers.json");
      EXPECT_EQ(e.field(), field);
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
    EXPECT_EQ(file_digest(path), before);
  };
  expect_refused({{"P09", "q1", 5, 3, ""}, {"P09", "q2", 5, 6, ""}}, "questionnaire.answer", "answer 6 outside 1..5");
  expect_refused({{"P09", "q1", 5, 0, ""}}, "questionnaire.answer", "outside 1..5");
  expect_refused({{"P09", "q1", 6, 3, ""}}, "questionnaire.scale", "expected 5 or 7");
  expect_refused({{"", "q1", 5, 3, ""}}, "questionnaire.participant", "empty participant");
  expect_refused({{"P09", "q1", 5, 3, ""}, {"P08", "q1_realism", 5, 2, ""}}, "questionnaire", "already recorded");
  expect_refused({{"P09", "q1", 5, 3, ""}, {"P09", "q1", 5, 2, ""}}, "questionnaire", "already recorded");
}

std::string run_shell(const std::string& args) {
  const std::string cmd = "/usr/bin/sqlite3 -readonly " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return "";
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  pclose(p);
  return out;
}

TEST(SessionRoundTrip, StockSqliteShellListsTablesAndCountsSamples) {
  if (!fs::exists("/usr/bin/sqlite3")) GTEST_SKIP() << "/usr/bin/sqlite3 is not installed";
  const std::string path = fresh_path("shell");
  const Expected x = write_session(path);
  const uint64_t before = file_digest(path);
  const std::string tables = run_shell("'" + path + "' '.tables'");
  for (const char* t : {"meta", "meshes", "tools", "samples", "samples_full", "rejected_samples", "events", "hash_runs",
                        "hashes", "checkpoints", "questionnaire"})
    EXPECT_NE(tables.find(t), std::string::npos) << t << " not in: " << tables;
  EXPECT_EQ(run_shell("'" + path + "' 'SELECT count(*) FROM samples'"), std::to_string(x.samples.size()) + "\n");
  EXPECT_EQ(run_shell("'" + path + "' \"SELECT value FROM meta WHERE key = 'status'\""), "completed\n");
  EXPECT_EQ(run_shell("'" + path + "' 'PRAGMA application_id'"), std::to_string(kApplicationId) + "\n");
  EXPECT_EQ(run_shell("'" + path + "' 'PRAGMA integrity_check'"), "ok\n");
  EXPECT_EQ(run_shell("'" + path + "' 'SELECT pos_x_um, quat_z, buttons FROM samples WHERE step = 1 AND seq = 0'"),
            "-310|2147483647|1\n");
  // The views give back plain rows: the absolute device time and the applied flag as fed, one hash
  // row per step with the hash's bits (as signed int64).
  std::string want_samples, want_hashes;
  for (const SampleRow& r : x.samples)
    want_samples += std::to_string(r.step) + "|" + std::to_string(r.seq) + "|" + r.tool + "|" +
                    std::to_string(r.q.device_time_us) + "|" + std::to_string(r.q.pos_um[0]) + "|" +
                    (r.applied ? "1" : "0") + "\n";
  for (const HashRow& h : x.hashes) want_hashes += std::to_string(h.step) + "|" + std::to_string(static_cast<int64_t>(h.hash)) + "\n";
  EXPECT_EQ(run_shell("'" + path + "' 'SELECT step, seq, tool_name, device_time_us, pos_x_um, applied FROM samples_full"
                      " ORDER BY step, seq'"),
            want_samples);
  EXPECT_EQ(run_shell("'" + path + "' 'SELECT count(*) FROM hashes'"), std::to_string(x.hashes.size()) + "\n");
  EXPECT_EQ(run_shell("'" + path + "' 'SELECT step, hash FROM hashes ORDER BY step'"), want_hashes);
  EXPECT_EQ(file_digest(path), before);
}

}  // namespace
