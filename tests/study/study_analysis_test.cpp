// The study over score files: inclusion and exclusion (reported, never silently counted), the
// per-cohort numbers equal the statistics functions (themselves checked against R in stats_test),
// Holm across metrics, face validity, learning curves, and byte-identical outputs whatever the
// order of the inputs.
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "../cli/cli_helpers.hpp"
#include "scoring/stats_holm.hpp"
#include "scoring/study_analysis.hpp"
#include "scoring/study_output.hpp"

namespace {

using nlohmann::json;

struct S {
  std::string digest, cohort, participant;
  int attempt;
  double time_s, path_mm, leak;
  std::string status = "completed", scene = "scene1";
};

std::string score_json(const S& s, bool with_answers = false) {
  json j;
  j["format"] = "staplesim-score";
  j["version"] = 1;
  j["session"] = {{"file", "/some/where/" + s.digest + ".db"}, {"digest", s.digest}, {"scene_digest", s.scene},
                  {"study", "T"}, {"participant", s.participant}, {"cohort", s.cohort}, {"attempt", s.attempt},
                  {"experience", ""}, {"synthetic", true}, {"status", s.status}, {"build", "b"}, {"steps", 100},
                  {"dt_s", 0.001}};
  j["metrics"] = json::array(
      {{{"id", "time.total_s"}, {"group", "timing"}, {"tool", nullptr}, {"value", s.time_s}, {"unit", "s"},
        {"step", 1}, {"lower_is_better", true}, {"definition", "total time"}},
       {{"id", "motion.path_mm"}, {"group", "motion"}, {"tool", "forceps"}, {"value", s.path_mm}, {"unit", "mm"},
        {"step", nullptr}, {"lower_is_better", true}, {"definition", "path"}},
       {{"id", "handling.never"}, {"group", "handling"}, {"tool", nullptr}, {"value", nullptr}, {"unit", ""},
        {"step", nullptr}, {"lower_is_better", false}, {"definition", "never measured"}}});
  j["leak_risk"] = {{"index", s.leak}, {"band", "low"},
                    {"components", json::array({{{"id", "depth"}, {"raw", 1.5}, {"unit", "mm"}, {"threshold", 1},
                                                 {"weight", 2}, {"score", 0.5}, {"points", 1}}})},
                    {"not_assessed", json::array()}};
  j["headline"] = {"time.total_s"};
  if (with_answers) {
    json as = json::array();
    const char* items[] = {"tissue_appearance", "tissue_behaviour", "instrument_realism", "stapler_insertion",
                           "stapler_lock_fire", "force_feedback", "force_feedback_distracting", "training_usefulness",
                           "training_curriculum", "training_not_useful"};
    int k = 0;
    for (const char* it : items) {
      const int v = 1 + (static_cast<int>(s.digest.back()) + k++) % 5;
      as.push_back({{"participant", s.participant}, {"item", it}, {"scale", 5}, {"answer", v}});
    }
    j["questionnaire"] = {{"instrument", "face_validity"}, {"version", "1"}, {"answers", as}};
  }
  return j.dump(2);
}

std::vector<S> base_sessions() {
  std::vector<S> v;
  // 3 novices x 2 attempts, 2 intermediates x 2, 3 experts x 2 (unequal groups), improving.
  const char* cs[] = {"novice", "intermediate", "expert"};
  const int np[] = {3, 2, 3};
  const double t0[] = {90, 70, 50};
  int d = 0;
  for (int c = 0; c < 3; ++c)
    for (int p = 1; p <= np[c]; ++p)
      for (int a = 1; a <= 2; ++a) {
        const double t = t0[c] + 3 * p - (c < 2 ? 8 * (a - 1) : 1 * (a - 1));
        v.push_back({"d" + std::to_string(d++), cs[c], std::string(1, "NIE"[c]) + std::to_string(p), a, t,
                     t * 10 + p, 40 - 10 * c + p});
      }
  return v;
}

scoring::StudyResult analyse(const std::vector<S>& ss, bool answers = false) {
  std::vector<scoring::SessionScore> in;
  for (const S& s : ss) in.push_back(scoring::parse_session_score(score_json(s, answers && s.attempt == 1), s.digest));
  scoring::StudyOptions o;
  o.instruments["face_validity"] =
      scoring::load_instrument(clitest::kSrc + "/sessions/questionnaires/face_validity.v1.json");
  return scoring::analyse_study(in, o);
}

const scoring::MetricStudy& metric(const scoring::StudyResult& r, const std::string& id) {
  for (const auto& m : r.metrics)
    if (m.info.id == id) return m;
  throw std::runtime_error("no metric " + id);
}

}  // namespace

TEST(StudyAnalysis, PerCohortNumbersAndTests) {
  const auto ss = base_sessions();
  const scoring::StudyResult r = analyse(ss);
  ASSERT_EQ(r.cohorts, (std::vector<std::string>{"novice", "intermediate", "expert"}));
  EXPECT_EQ(r.included.size(), 16u);
  EXPECT_TRUE(r.excluded.empty());
  const auto& t = metric(r, "time.total_s");
  std::vector<double> nov, exp;
  for (const S& s : ss) {
    if (s.cohort == "novice") nov.push_back(s.time_s);
    if (s.cohort == "expert") exp.push_back(s.time_s);
  }
  const auto sn = scoring::stats::summarize(nov);
  EXPECT_EQ(t.summary[0].n, 6);
  EXPECT_DOUBLE_EQ(t.summary[0].median, sn.median);
  EXPECT_DOUBLE_EQ(t.summary[0].iqr, sn.iqr);
  EXPECT_DOUBLE_EQ(t.summary[0].sd, sn.sd);
  // novice vs expert: every novice slower than every expert -> U = 36, exact p = 2 / C(12, 6).
  const scoring::PairTest* ne = nullptr;
  for (const auto& p : t.pairs)
    if (p.a == 0 && p.b == 2) ne = &p;
  ASSERT_NE(ne, nullptr);
  EXPECT_DOUBLE_EQ(ne->mw.w, 36);
  EXPECT_TRUE(ne->mw.exact);
  EXPECT_NEAR(ne->mw.p, 2.0 / 924, 1e-15);
  EXPECT_DOUBLE_EQ(ne->mw.rank_biserial, 1.0);
  ASSERT_TRUE(t.kw.has_value());
  EXPECT_EQ(t.kw->dunn.size(), 3u);
  // Holm across the metrics that have a p-value (time, path, leak index; the never-measured one has none).
  const auto& never = metric(r, "handling.never");
  EXPECT_TRUE(never.pairs.empty());
  EXPECT_EQ(never.missing[0], 6);
  std::vector<double> ps;
  for (const auto& m : r.metrics)
    for (const auto& p : m.pairs)
      if (p.a == 0 && p.b == 2) ps.push_back(p.mw.p);
  ASSERT_EQ(ps.size(), 3u);
  const auto adj = scoring::stats::holm(ps);
  EXPECT_DOUBLE_EQ(ne->p_holm, adj[0]);
  // Learning: novices improve (8 s per attempt), the expert band is the expert quartiles.
  ASSERT_EQ(r.learning.size(), 2u);  // the headline metric and the leak-risk index
  const auto& lc = r.learning[0];
  EXPECT_EQ(lc.metric, "time.total_s");
  EXPECT_EQ(lc.improved[0], true);
  EXPECT_DOUBLE_EQ(*lc.expert_q3, scoring::stats::quantile7(exp, 0.75));
  EXPECT_DOUBLE_EQ(*lc.proficiency, *lc.expert_q3);
  EXPECT_EQ(lc.participants.size(), 8u);
  // A novice at 90+ s fails both attempts against the expert q3 (~56 s): CUSUM rises by 1 - s twice.
  EXPECT_NEAR(lc.participants[0].cusum.path[1], 2 * (1 - lc.participants[0].cusum.s), 1e-12);
}

TEST(StudyAnalysis, ExclusionsAreReportedNeverCounted) {
  auto ss = base_sessions();
  ss[0].cohort = "";                      // participant N1 attempt 1 without a cohort
  ss[1].cohort = "";                      // and attempt 2
  ss[2].status = "failed:instability at step 7";
  ss[3].scene = "scene2";
  ss.push_back(ss[10]);                   // a duplicate
  const scoring::StudyResult r = analyse(ss);
  EXPECT_EQ(r.included.size(), 16u - 4u);
  ASSERT_EQ(r.excluded.size(), 5u);
  std::map<std::string, std::string> why;
  for (const auto& e : r.excluded) why[e.s.digest + (e.reason.rfind("duplicate", 0) == 0 ? "dup" : "")] = e.reason;
  EXPECT_EQ(why["d0"], "no cohort");
  EXPECT_EQ(why["d1"], "no cohort");
  EXPECT_EQ(why["d2"], "failed session (status failed:instability at step 7)");
  EXPECT_EQ(why["d3"], "another scene (scene2)");
  EXPECT_EQ(why["d10dup"], "duplicate of d10.db");
  EXPECT_EQ(metric(r, "time.total_s").summary[0].n, 2);  // novices: only N3's two sessions remain
  const std::string wide = scoring::study_wide_csv(r);
  EXPECT_NE(wide.find(",0,no cohort"), std::string::npos);
  EXPECT_NE(scoring::study_report_html(r, {}).find("another scene (scene2)"), std::string::npos);
}

TEST(StudyAnalysis, FaceValidityAndAlpha) {
  const scoring::StudyResult r = analyse(base_sessions(), true);
  ASSERT_TRUE(r.face.has_value());
  EXPECT_EQ(r.face->participants, 8);
  EXPECT_EQ(r.face->items.size(), 10u);
  EXPECT_EQ(r.face->alpha.complete_rows, 8);
  // Reverse-scored items are reversed before the summaries.
  const auto& rev = r.face->items[6];
  EXPECT_TRUE(rev.reverse_scored);
  for (const auto& c : rev.scored)
    for (double v : c) EXPECT_TRUE(v >= 1 && v <= 5);
}

TEST(StudyAnalysis, OutputsDoNotDependOnInputOrder) {
  auto ss = base_sessions();
  const scoring::StudyResult a = analyse(ss, true);
  std::reverse(ss.begin(), ss.end());
  std::rotate(ss.begin(), ss.begin() + 5, ss.end());
  const scoring::StudyResult b = analyse(ss, true);
  EXPECT_EQ(scoring::study_json(a), scoring::study_json(b));
  EXPECT_EQ(scoring::study_wide_csv(a), scoring::study_wide_csv(b));
  EXPECT_EQ(scoring::study_long_csv(a), scoring::study_long_csv(b));
  const auto pa = scoring::study_plots(a);
  EXPECT_EQ(scoring::study_report_html(a, pa), scoring::study_report_html(b, scoring::study_plots(b)));
  // study.json: parses, names the files without folders, NaN as null.
  const json j = json::parse(scoring::study_json(a));
  EXPECT_EQ(j["format"], "staplesim-study");
  EXPECT_EQ(j["sessions"][0]["file"], "d0.db");
  EXPECT_TRUE(j["metrics"][2]["cohorts"][0]["median"].is_null());  // handling.never
  // Wide CSV: one row per session, units in the column names, leak-risk components.
  const std::string wide = scoring::study_wide_csv(a);
  EXPECT_EQ(std::count(wide.begin(), wide.end(), '\n'), 17);
  EXPECT_NE(wide.find("time.total_s [s],motion.path_mm.forceps [mm]"), std::string::npos);
  EXPECT_NE(wide.find("leak_risk.depth.raw [mm],leak_risk.depth.points [points]"), std::string::npos);
  const std::string lng = scoring::study_long_csv(a);
  EXPECT_EQ(std::count(lng.begin(), lng.end(), '\n'), 1 + 16 * 4);
  // Plots: a box plot per metric, learning curve and CUSUM per headline metric.
  std::set<std::string> names;
  for (const auto& p : pa) names.insert(p.name);
  EXPECT_TRUE(names.count("box_time.total_s.svg"));
  EXPECT_TRUE(names.count("learning_time.total_s.svg"));
  EXPECT_TRUE(names.count("cusum_time.total_s.svg"));
}
