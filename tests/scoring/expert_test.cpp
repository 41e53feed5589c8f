// The shipped expert session and perturbations of it, scored through the executable: the expert is
// in the low band, each perturbation scores worse on its matching component; the score JSON
// validates against its schema with a real validator and is the same bytes on every run, with any
// --jobs and live during record. Bands and orderings, not constants: the tissue physics may change.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <tuple>

#include "scoring_helpers.hpp"
#include "record/event_json.hpp"

using namespace scoretest;
using json = nlohmann::json;

namespace {

std::string validate(const std::string& schema, const std::string& file) {
  const std::string out = testing::TempDir() + "/validate_" + std::to_string(getpid()) + ".txt";
  EXPECT_EQ(clitest::sh("python3 " + kSrc + "/tests/tools/validate_json.py " + kSrc + "/schemas/" + schema + " " + file +
                        " > " + out),
            0);
  return clitest::slurp(out);
}

std::string tmp(const std::string& name) { return testing::TempDir() + "/" + std::to_string(getpid()) + "_" + name; }

}  // namespace

// The three perturbed sessions, each a whole simulation: ctest runs these first, as the fixtures
// sessions.scoring_* (CMakeLists.txt), so that they are recorded side by side with other tests
// instead of one after the other inside the first scoring test that needs them.
TEST(ScoringSessions, Shallow) { EXPECT_TRUE(fs::exists(shallow())); }
TEST(ScoringSessions, FiredAtLock) { EXPECT_TRUE(fs::exists(fired_at_lock())); }
TEST(ScoringSessions, Rotated) { EXPECT_TRUE(fs::exists(rotated())); }

TEST(ScoringExpert, ExpertScoresInTheLowBand) {
  const json s = json::parse(score_cached(expert()), nullptr, false);
  ASSERT_TRUE(s.is_object());
  EXPECT_EQ(s["leak_risk"]["band"], "low") << s["leak_risk"].dump(1);
  EXPECT_LT(s["leak_risk"]["index"].get<double>(), 25);
  EXPECT_TRUE(s["with_replay"].get<bool>());
  // The scripted expert compresses 15 s (make_expert.py: lever closed at 33 s, fire at 48 s; the
  // lock falls a little before the lever is fully closed).
  const double comp = metric(s, "compression_time").get<double>();
  EXPECT_GE(comp, 14.5);
  EXPECT_LE(comp, 16.0);
  EXPECT_EQ(component(s, "compression_time"), 0);
  EXPECT_EQ(component(s, "depth_mismatch"), 0);
  EXPECT_EQ(component(s, "fork_parallelism"), 0);
  EXPECT_EQ(component(s, "handling_errors"), 0);
  EXPECT_EQ(component(s, "seam_integrity"), 0);
  // Its cut lies on the antimesenteric borders: within a link of the half-link floor on each limb.
  for (const char* tool : {"anvil", "cartridge"}) {
    const double links = metric(s, "antimesenteric_error_links", tool).get<double>();
    EXPECT_GE(links, 0.5) << tool;
    EXPECT_LE(links, 1.5) << tool;
  }
  // Task and phase sanity: the task covers the phases, forks inserted before the lock.
  const double task = metric(s, "task_time").get<double>();
  EXPECT_GT(task, 40);
  EXPECT_LT(task, 62);
  EXPECT_GT(metric(s, "path_length", "anvil").get<double>(), 100);  // ~62 mm in, 60 mm entry, out again
  EXPECT_EQ(metric(s, "insertions", "anvil").get<double>(), 1);
  EXPECT_EQ(metric(s, "fire_attempts").get<double>(), 1);
  EXPECT_GT(metric(s, "staple_line_length_mm").get<double>(), 20);
  EXPECT_FALSE(metric(s, "seam_strain_max").is_null());  // the replay measured the staple line
  EXPECT_FALSE(metric(s, "force_max", "forceps").is_null());
  EXPECT_GT(metric(s, "force_max", "forceps").get<double>(), 0);  // it lifted the rim
  // not assessed: the five unmodelled factors, never in the components.
  EXPECT_EQ(s["leak_risk"]["not_assessed"].size(), 5u);
}

TEST(ScoringExpert, FirePayloadCarriesTheGeometryAndTheLockStep) {
  const record::SessionReader r(expert());
  int64_t lock = -1;
  bool fired = false;
  for (const sim::Event& e : r.events()) {
    if (e.kind() == "lock") lock = e.step;
    if (e.kind() != "fire") continue;
    fired = true;
    const json p = json::parse(record::event_payload(e));
    EXPECT_EQ(p["lock_step"].get<int64_t>(), lock);
    for (const char* k : {"heel_offset_mm", "lateral_mm", "jaw", "am_a", "am_b", "dj_a", "dj_b"}) EXPECT_TRUE(p.contains(k)) << k;
    EXPECT_EQ(p["am_a"], 15);
    EXPECT_EQ(p["am_b"], 5);
    // dj is the circular offset of j_c + 1/2 from the index on the 20-particle ring.
    for (const auto& [jc, am, dj] : {std::tuple{"jc_a", "am_a", "dj_a"}, std::tuple{"jc_b", "am_b", "dj_b"}}) {
      double d = p[jc].get<int>() + 0.5 - p[am].get<int>();
      while (d > 10) d -= 20;
      while (d <= -10) d += 20;
      EXPECT_EQ(p[dj].get<double>(), d) << dj;
    }
  }
  EXPECT_TRUE(fired);
}

TEST(ScoringExpert, PerturbationsScoreWorseOnTheirComponents) {
  const json e = score_json(expert(), "--no-replay");
  const json sh = score_json(shallow(), "--no-replay");
  const json fa = score_json(fired_at_lock(), "--no-replay");
  const json ro = score_json(rotated(), "--no-replay");
  const double ie = e["leak_risk"]["index"].get<double>();
  // Both forks only 30 mm deep: ratio 0.5 of the 60 mm forks.
  EXPECT_GT(component(sh, "incomplete_insertion"), component(e, "incomplete_insertion") + 0.3);
  EXPECT_LT(metric(sh, "layers_cut").get<double>(), metric(e, "layers_cut").get<double>());
  EXPECT_GT(sh["leak_risk"]["index"].get<double>(), ie);
  // Fired 0.3 s after the lever closed: no compression.
  EXPECT_LT(metric(fa, "compression_time").get<double>(), 1.0);
  EXPECT_GT(component(fa, "compression_time"), 0.9);
  EXPECT_GT(fa["leak_risk"]["index"].get<double>(), ie + 20);
  EXPECT_NE(fa["leak_risk"]["band"], "low");
  // Limbs rolled 90 degrees: the same cut is 5 links further from the border.
  EXPECT_GE(metric(ro, "antimesenteric_error_deg").get<double>(), metric(e, "antimesenteric_error_deg").get<double>() + 45);
  EXPECT_GT(component(ro, "antimesenteric_misalignment"), component(e, "antimesenteric_misalignment") + 0.4);
  EXPECT_GT(ro["leak_risk"]["index"].get<double>(), ie);
}

TEST(ScoringExpert, JsonValidatesAndIsTheSameOnEveryRunAndWithAnyJobs) {
  const std::vector<std::string> dbs = {expert(), shallow(), fired_at_lock(), rotated()};
  std::string list;
  for (const std::string& d : dbs) list += d + " ";
  const std::string d1 = tmp("jobs1"), d3 = tmp("jobs3"), again = tmp("again");
  ASSERT_EQ(clitest::run("score " + list + "--no-replay --quiet --jobs 1 --json " + d1).code, 0);
  ASSERT_EQ(clitest::run("score " + list + "--no-replay --quiet --jobs 3 --json " + d3).code, 0);
  ASSERT_EQ(clitest::run("score " + list + "--no-replay --quiet --jobs 2 --json " + again).code, 0);
  for (const std::string& d : dbs) {
    const std::string name = fs::path(d).stem().string() + ".score.json";
    const std::string a = clitest::slurp(d1 + "/" + name);
    ASSERT_FALSE(a.empty()) << name;
    EXPECT_EQ(a, clitest::slurp(d3 + "/" + name)) << name << " differs between --jobs 1 and 3";
    EXPECT_EQ(a, clitest::slurp(again + "/" + name)) << name << " differs between runs";
    const std::string v = validate("score.schema.json", d1 + "/" + name);
    EXPECT_EQ(v.rfind("ok ", 0), 0u) << v;
  }
  // With the replay, twice: the same bytes, valid. The other run is the cached one (score_cached:
  // made by another test process, or here when this test runs alone), so that a whole replay of the
  // expert session is not paid twice more per ctest run; it is still two separate runs.
  const std::string r1 = tmp("replay1.json");
  ASSERT_EQ(clitest::run("score " + expert() + " --quiet --json " + r1).code, 0);
  EXPECT_EQ(clitest::slurp(r1), score_cached(expert()));
  const std::string v = validate("score.schema.json", r1);
  EXPECT_EQ(v.rfind("ok ", 0), 0u) << v;
}

// record --score runs the same observers live: the score equals the one from the replay. The shared
// expert session is recorded with --score (tests/tools/expert_session.sh): its live score is that
// recording's, the replay score is score_cached()'s of the same file.
TEST(ScoringExpert, LiveScoreDuringRecordEqualsTheReplayScore) {
  const std::string live = clitest::expert_session().live_score;
  const std::string db = expert();
  ASSERT_TRUE(fs::exists(live));
  const std::string replayed = tmp("replayed.json");
  std::ofstream(replayed, std::ios::binary) << score_cached(db);
  // Equal bytes, but for the file name: the live score was written while the file had its temporary
  // name (expert_session.sh renames it when the recording is complete).
  std::string l = clitest::slurp(live);
  const std::string tmpname = fs::path(db).filename().string() + ".tmp";
  const size_t at = l.find("\"file\": \"" + tmpname + "\"");
  ASSERT_NE(at, std::string::npos);
  l.replace(at, tmpname.size() + 10, "\"file\": \"" + fs::path(db).filename().string() + "\"");
  EXPECT_EQ(l, clitest::slurp(replayed));
}

TEST(ScoringExpert, TableCsvAndReferencePercentiles) {
  const std::string ref = tmp("ref.json"), csv = tmp("s.csv");
  ASSERT_EQ(clitest::run("score " + expert() + " --no-replay --quiet --json " + ref).code, 0);
  const clitest::Result r =
      clitest::run("score " + expert() + " " + fired_at_lock() + " --no-replay --reference " + ref + " --csv " + csv);
  ASSERT_EQ(r.code, 0) << r.err;
  // The table: the expert against itself sits at the 50th percentile (mid-rank of one equal value).
  EXPECT_NE(r.out.find("compression_time"), std::string::npos);
  EXPECT_NE(r.out.find("expert-like"), std::string::npos);
  EXPECT_NE(r.out.find("below experts"), std::string::npos);  // the fast fire's compression
  EXPECT_NE(r.out.find("leak-risk index"), std::string::npos);
  std::istringstream in(clitest::slurp(csv));
  std::string header, row;
  std::vector<std::string> rows;
  std::getline(in, header);
  while (std::getline(in, row)) rows.push_back(row);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(header.rfind("file,digest,", 0), 0u);
  EXPECT_NE(header.find("compression_time"), std::string::npos);
}

TEST(ScoringCli, ShippedConfigValidatesAndBadOnesAreRefused) {
  const std::string v = validate("scoring.schema.json", kSrc + "/sessions/scoring.default.json");
  EXPECT_EQ(v.rfind("ok ", 0), 0u) << v;
  json c = json::parse(clitest::slurp(kSrc + "/sessions/scoring.default.json"));
  c["leak_risk"]["components"][1]["id"] = "crossing_staple_lines";
  const std::string bad = tmp("bad_scoring.json");
  std::ofstream(bad) << c.dump();
  const clitest::Result r = clitest::run("score " + expert() + " --no-replay --config " + bad);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/leak_risk/components/1/id"), std::string::npos) << r.err;
  EXPECT_NE(validate("scoring.schema.json", bad).find("invalid"), std::string::npos);
  // Not a session: exit 2 with the file named.
  const std::string junk = tmp("junk.db");
  std::ofstream(junk) << "not sqlite";
  const clitest::Result j = clitest::run("score " + junk + " --no-replay");
  EXPECT_EQ(j.code, 2);
  EXPECT_NE(j.err.find(junk), std::string::npos) << j.err;
}
