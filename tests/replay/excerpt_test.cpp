// Excerpts (record/excerpt.hpp, `staplesim excerpt`): a small self-contained session of a window of
// a recorded one, which `staplesim replay` verifies bit for bit (the bug-report format).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "record/checkpoint_codec.hpp"
#include "record/excerpt.hpp"
#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "sim/error.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"

namespace {

using namespace rrtest;
using clitest::run;
using nlohmann::json;
namespace fs = std::filesystem;

std::string out_path(const std::string& name) {
  const std::string p = testing::TempDir() + "/rr_excerpt_" + std::to_string(getpid()) + "_" + name + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
  return p;
}

int64_t mesh_bytes(const record::SessionReader& r) {
  int64_t n = 0;
  for (const sim::MeshBlob& b : r.mesh_blobs()) n += static_cast<int64_t>(b.bytes.size());
  // The welded arrays (format 3) are, like the files, in every excerpt whole.
  for (const sim::LimbMesh& m : r.limb_meshes())
    n += static_cast<int64_t>(24 * m.mesh.vertices.size() + 12 * m.mesh.triangles.size());
  return n;
}

// The window of the full session used below: 1.7 s starting half a second after a checkpoint that
// is a delta (its keyframe lies before the window, so the excerpt must re-encode it), at about a
// third of the session.
struct Window {
  int64_t from, to, start;
};
Window window_of(const Recorded& s) {
  const record::SessionReader r(s.db);
  for (const record::CheckpointInfo& c : r.checkpoints())
    if (c.step >= s.steps / 3 && c.base_step && c.step + 2200 <= s.steps) return {c.step + 500, c.step + 2200, c.step};
  ADD_FAILURE() << "no delta checkpoint after a third of " << s.db;
  return {0, 0, 0};
}

TEST(Excerpt, HoldsExactlyTheWindowAndVerifiesBitForBit) {
  const Recorded& s = full_session();
  const Window w = window_of(s);
  ASSERT_LE(w.to, s.steps);
  const std::string out = out_path("lib");
  const uint64_t src_digest = file_digest(s.db);
  const record::ExcerptResult res = record::write_excerpt(s.db, out, {w.from, w.to, false});
  EXPECT_EQ(file_digest(s.db), src_digest);  // the source is only read
  EXPECT_EQ(res.start_step, w.start);
  EXPECT_EQ(res.end_step, w.to);
  EXPECT_EQ(res.source_digest, record::bytes_digest(clitest::slurp(s.db)));

  const record::SessionReader src(s.db), ex(out);
  // Rows: exactly those of steps [start, to) of the source.
  EXPECT_EQ(ex.samples(), src.samples(w.start, w.to));
  EXPECT_EQ(ex.rejected_samples(), src.rejected_samples(w.start, w.to));
  EXPECT_EQ(ex.hashes(), src.hashes(w.start, w.to));
  const sim::Events ee = ex.events(), se = src.events(w.start, w.to);
  ASSERT_EQ(ee.size(), se.size());
  for (size_t i = 0; i < ee.size(); ++i) {
    EXPECT_EQ(ee[i].step, se[i].step);
    EXPECT_EQ(ee[i], se[i]);
  }
  const record::TableCounts c = ex.counts();
  EXPECT_EQ(c.hashes, w.to - w.start);
  EXPECT_EQ(c.samples, static_cast<int64_t>(src.samples(w.start, w.to).size()));
  EXPECT_EQ(c, res.counts);
  EXPECT_EQ(c.questionnaire, 0);
  EXPECT_EQ(c.meshes, src.counts().meshes);
  EXPECT_EQ(ex.tools(), src.tools());
  // Checkpoints start .. to, the first self-contained, every one decoding to the source's bytes.
  const std::vector<record::CheckpointInfo> cps = ex.checkpoints();
  std::vector<int64_t> steps;
  for (const auto& cp : cps) steps.push_back(cp.step);
  std::vector<int64_t> want;
  for (int64_t k = w.start; k <= w.to; k += 1000) want.push_back(k);
  EXPECT_EQ(steps, want);
  ASSERT_FALSE(cps.empty());
  EXPECT_FALSE(cps.front().base_step.has_value());
  EXPECT_EQ(cps.front().encoding, record::kEncShuffleZlib);
  for (const auto& cp : cps) {
    EXPECT_EQ(ex.load_checkpoint(cp.step), src.load_checkpoint(cp.step)) << cp.step;
    if (cp.base_step) {
      EXPECT_EQ(*cp.base_step, w.start) << cp.step;
    }
  }
  // In the source the start checkpoint is a delta against a keyframe before it, which the excerpt
  // drops: re-encoded as a keyframe.
  for (const auto& cp : src.checkpoints())
    if (cp.step == w.start) EXPECT_LT(cp.base_step.value_or(w.start), w.start);
  EXPECT_GE(res.reencoded_checkpoints, 1);
  // Meta: the recording's own (fingerprint, layout, scene), plus where the excerpt comes from.
  EXPECT_EQ(ex.fingerprint(), src.fingerprint());
  EXPECT_EQ(ex.meta_value("layout_hash"), src.meta_value("layout_hash"));
  EXPECT_EQ(ex.meta_value("started_utc"), src.meta_value("started_utc"));
  EXPECT_EQ(ex.scene_json(), src.scene_json());
  EXPECT_EQ(ex.mesh_blobs().size(), src.mesh_blobs().size());
  EXPECT_EQ(ex.status(), src.status());
  EXPECT_EQ(ex.meta_value("excerpt_of"), s.db);
  char hex[24];
  std::snprintf(hex, sizeof hex, "0x%016" PRIx64, src_digest);
  EXPECT_EQ(ex.meta_value("excerpt_of_digest"), hex);
  EXPECT_EQ(ex.meta_value("excerpt_from_step"), std::to_string(w.start));
  EXPECT_EQ(ex.meta_value("excerpt_requested_from_step"), std::to_string(w.from));
  EXPECT_EQ(ex.meta_value("excerpt_to_step"), std::to_string(w.to));
  EXPECT_EQ(ex.steps_recorded(), w.to);
  EXPECT_EQ(ex.meta_value("count_hashes"), std::to_string(w.to - w.start));
  EXPECT_EQ(record::session_span(ex).first_step, w.start);
  EXPECT_EQ(record::session_span(ex).end_step, w.to);

  // Verified bit for bit from its first checkpoint to its last hash.
  const replay::VerifyReport rep = replay::verify(out, {});
  EXPECT_TRUE(rep.ok) << rep.divergence;
  EXPECT_EQ(rep.start_step, w.start);
  EXPECT_EQ(rep.steps_checked, w.to - w.start);
  int64_t replayable = 0;
  for (const sim::Event& e : se) replayable += e.kind() != "rejected-sample";
  EXPECT_EQ(rep.events_checked, replayable);

  // Much smaller than the session: what it holds besides the embedded meshes (which any session,
  // however short, carries) is the window's share plus one keyframe.
  const int64_t meshes = mesh_bytes(src);
  const double share = static_cast<double>(w.to - w.start) / s.steps;
  const double ratio = static_cast<double>(res.excerpt_bytes) / res.source_bytes;
  const double ratio_data = static_cast<double>(res.excerpt_bytes - meshes) / (res.source_bytes - meshes);
  std::printf("[excerpt] steps %" PRId64 "..%" PRId64 " of %" PRId64 " (%.1f %%): %" PRIu64 " of %" PRIu64
              " bytes = %.1f %% (without the %" PRId64 " bytes of embedded meshes: %.1f %%), keyframe %" PRId64
              " bytes\n",
              w.start, w.to - 1, s.steps, 100 * share, res.excerpt_bytes, res.source_bytes, 100 * ratio, meshes,
              100 * ratio_data, cps.front().stored_bytes);
  EXPECT_LT(static_cast<double>(res.excerpt_bytes),
            meshes + cps.front().stored_bytes + 1.5 * share * (res.source_bytes - meshes) + 65536);
  EXPECT_LT(ratio, 1.0);
  if (s.steps >= 30000) {
    EXPECT_LT(ratio, 0.25);  // a 1.7 s excerpt of a session of 30 s or more
  }
}

TEST(Excerpt, CliWritesAnExcerptThatReplaysBitForBit) {
  const Recorded& s = full_session();
  const Window w = window_of(s);
  const std::string out = out_path("cli");
  char args[512];
  std::snprintf(args, sizeof args, "excerpt %s --from %.3f --to %.3f --out %s --json", s.db.c_str(), w.from * 1e-3,
                w.to * 1e-3, out.c_str());
  const auto r = run(args);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["start_step"], w.start);
  EXPECT_EQ(j["end_step"], w.to);
  EXPECT_EQ(j["hashes"], w.to - w.start);
  EXPECT_EQ(j["excerpt_bytes"].get<uint64_t>(), fs::file_size(out));
  EXPECT_EQ(j["source_bytes"].get<uint64_t>(), fs::file_size(s.db));
  EXPECT_FALSE(fs::exists(out + "-wal"));
  EXPECT_FALSE(fs::exists(out + "-journal"));

  const auto t = run("replay " + out);
  ASSERT_EQ(t.code, 0) << t.out << t.err;
  EXPECT_NE(t.out.find("bit-for-bit: " + std::to_string(w.to - w.start) + " steps (from step " +
                       std::to_string(w.start) + ")"),
            std::string::npos)
      << t.out;
  const auto rj = run("replay " + out + " --json");
  const json v = json::parse(rj.out);
  EXPECT_EQ(v["steps_checked"], w.to - w.start);
  EXPECT_EQ(v["start_step"], w.start);
  // replay --from inside the excerpt starts at its checkpoint there.
  const auto rf = run("replay " + out + " --from " + std::to_string((w.start + 1000) * 1e-3 + 0.2) + " --json");
  ASSERT_EQ(rf.code, 0) << rf.out;
  EXPECT_EQ(json::parse(rf.out)["start_step"], w.start + 1000);
  // inspect shows where it comes from.
  const auto in = run("inspect " + out);
  EXPECT_EQ(in.code, 0);
  EXPECT_NE(in.out.find("excerpt_of"), std::string::npos);
  EXPECT_NE(in.out.find("excerpt_from_step      " + std::to_string(w.start)), std::string::npos) << in.out;
  // Existing output: refused unless --overwrite.
  const auto again = run(std::string(args));
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.err.find("exists"), std::string::npos);
  EXPECT_EQ(run(std::string(args) + " --overwrite").code, 0);
  EXPECT_EQ(run("replay " + out).code, 0);
}

// A range that does not fit is a usage error (exit 1) with the session's span in the message, and
// writes nothing; a source that is not a session is bad input (exit 2).
TEST(Excerpt, BadRangesAreRefusedAndWriteNothing) {
  const Recorded& s = short_session();  // 3 s
  const std::string out = out_path("bad");
  struct Case {
    const char* from;
    const char* to;
    const char* says;
  };
  for (const Case& c : {Case{"2", "1", "must be before"}, Case{"1", "1", "must be before"},
                        Case{"1", "3.5", "outside the session"}, Case{"-1", "1", "not negative"},
                        Case{"0", "99999", "outside the session"}}) {
    const auto r = run("excerpt " + s.db + " --from " + c.from + " --to " + c.to + " --out " + out);
    EXPECT_EQ(r.code, 1) << c.from << " " << c.to << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("t = 0.000 .. 3.000 s"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_THROW(record::write_excerpt(s.db, out, {2000, 1000, false}), record::ExcerptRangeError);
  EXPECT_THROW(record::write_excerpt(s.db, out, {0, 3001, false}), record::ExcerptRangeError);
  EXPECT_FALSE(fs::exists(out));
  // The whole session is a valid window.
  EXPECT_EQ(run("excerpt " + s.db + " --from 0 --to 3 --out " + out).code, 0);
  EXPECT_EQ(run("replay " + out).code, 0);
  // Not a session.
  const std::string junk = out_path("junk");
  std::ofstream(junk) << "not a database";
  const auto r = run("excerpt " + junk + " --from 0 --to 1 --out " + out_path("junk_out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(junk), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out_path("junk_out")));
  // No temporary files of these outputs left behind (other tests may be writing theirs right now).
  for (const auto& e : fs::directory_iterator(testing::TempDir()))
    for (const std::string& mine : {out, out_path("junk_out")})
      EXPECT_NE(e.path().string().rfind(mine + ".excerpt-tmp", 0), 0u) << e.path();
}

// An excerpt is a session like any other: an excerpt of it verifies, the world before its start is
// refused, and a sample changed in it makes replay diverge at that step: it is a real repro.
TEST(Excerpt, ExcerptOfAnExcerptAndTamperedExcerpt) {
  const Recorded& s = full_session();
  const std::string first = out_path("first"), second = out_path("second"), bad = out_path("tampered");
  // The last 2.5 s, ending with the session's final step (and final checkpoint).
  const int64_t from = s.steps - 2500;
  const record::ExcerptResult a = record::write_excerpt(s.db, first, {from, s.steps, false});
  const int64_t start = (from / 1000) * 1000;
  EXPECT_EQ(a.start_step, start);
  {
    const record::SessionReader r(first);
    EXPECT_EQ(r.checkpoints().back().step, s.steps);
    EXPECT_EQ(r.status(), "completed");
  }
  // Outside the excerpt: refused.
  EXPECT_THROW(record::write_excerpt(first, second, {start - 1, s.steps, false}), record::ExcerptRangeError);
  const record::ExcerptResult b = record::write_excerpt(first, second, {start + 1200, start + 1900, false});
  EXPECT_EQ(b.start_step, start + 1000);
  EXPECT_EQ(b.counts.hashes, 900);
  EXPECT_LT(b.excerpt_bytes, a.excerpt_bytes);
  const replay::VerifyReport rb = replay::verify(second, {});
  EXPECT_TRUE(rb.ok) << rb.divergence;
  EXPECT_EQ(rb.steps_checked, 900);
  {
    const record::SessionReader r(second);
    EXPECT_EQ(r.meta_value("excerpt_of"), first);
    EXPECT_EQ(r.fingerprint(), record::SessionReader(s.db).fingerprint());
  }

  replay::Replayer rp(first);
  EXPECT_THROW(rp.world_at(start - 1), sim::InputError);
  EXPECT_EQ(rp.world_at(start + 10)->hash(), *rp.reader().hash_at(start + 9));

  fs::copy_file(first, bad);
  // A step with an applied sample, some way into the excerpt.
  const int64_t k = sqlite_count(first, "SELECT min(step) FROM samples_full WHERE applied = 1 AND step >= " +
                                            std::to_string(start + 321));
  ASSERT_GT(k, start);
  ASSERT_EQ(sqlite_shell(bad,
                         "UPDATE samples SET pos_z_um = pos_z_um + 500 WHERE step = " + std::to_string(k) +
                             " AND seq = (SELECT min(seq) FROM samples_full WHERE step = " + std::to_string(k) +
                             " AND applied = 1); SELECT changes();",
                         false),
            "1");
  // The excerpt's views still give one hash row per step of its window.
  EXPECT_EQ(sqlite_count(first, "SELECT count(*) FROM hashes"), sqlite_count(first, "SELECT sum(count) FROM hash_runs"));
  const auto r = run("replay " + bad + " --json");
  EXPECT_EQ(r.code, 3) << r.out << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["first_divergent_step"], k);
  EXPECT_EQ(j["start_step"], start);
  EXPECT_EQ(j["steps_checked"], k - start + 1);
}

}  // namespace
