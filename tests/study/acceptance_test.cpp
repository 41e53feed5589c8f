// The synthetic-study acceptance check (issue 14), run by scripts/study_acceptance.sh on a study it
// recorded (STAPLESIM_ACCEPTANCE_DIR: synth/, scores/, study/); skipped with a message otherwise,
// because recording 72 full sessions does not fit in the test suite's time.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "../cli/cli_helpers.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
std::string dir() {
  const char* d = std::getenv("STAPLESIM_ACCEPTANCE_DIR");
  return d ? d : "";
}
}  // namespace

TEST(StudyAcceptance, ExpertAndNoviceSeparateAndNovicesImprove) {
  if (dir().empty()) GTEST_SKIP() << "set STAPLESIM_ACCEPTANCE_DIR (run scripts/study_acceptance.sh)";
  const json j = json::parse(clitest::slurp(dir() + "/study/study.json"));
  EXPECT_EQ(j["cohorts"], (json{"novice", "intermediate", "expert"}));
  const size_t n = j["sessions"].size();
  std::printf("sessions analysed: %zu, excluded: %zu\n", n, j["excluded"].size());
  EXPECT_TRUE(j["excluded"].empty());
  int headline = 0, separated = 0, improved = 0, with_curve = 0;
  for (const json& m : j["metrics"]) {
    if (!m["headline"].get<bool>()) continue;
    for (const json& t : m["mann_whitney"]) {
      if (t["a"] != "novice" || t["b"] != "expert") continue;
      ++headline;
      const bool sep = !t["p"].is_null() && t["p"].get<double>() < 0.05;
      separated += sep ? 1 : 0;
      std::printf("  %-32s novice median %-10s expert median %-10s U %6.1f p %.3g (Holm %.3g) %s\n",
                  m["id"].get<std::string>().c_str(), m["cohorts"][0]["median"].dump().c_str(),
                  m["cohorts"][2]["median"].dump().c_str(), t["u"].get<double>(),
                  t["p"].is_null() ? NAN : t["p"].get<double>(), t["p_holm"].is_null() ? NAN : t["p_holm"].get<double>(),
                  sep ? "separates" : "");
    }
  }
  for (const json& lc : j["learning_curves"]) {
    if (lc["cohorts"][0]["improved"].is_null()) continue;
    ++with_curve;
    improved += lc["cohorts"][0]["improved"].get<bool>() ? 1 : 0;
    // Least-squares slope of the novices' median over the attempts (per attempt, and relative to the
    // first attempt's median), for the record.
    const json& med = lc["cohorts"][0]["median_by_attempt"];
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n_pts = 0, first = NAN;
    for (size_t a = 0; a < med.size(); ++a) {
      if (med[a].is_null()) continue;
      const double x = static_cast<double>(a + 1), y = med[a].get<double>();
      if (std::isnan(first)) first = y;
      sx += x; sy += y; sxx += x * x; sxy += x * y; n_pts += 1;
    }
    const double slope = n_pts >= 2 ? (n_pts * sxy - sx * sy) / (n_pts * sxx - sx * sx) : NAN;
    std::printf("  learning %-30s novice medians %s slope %.4g per attempt (%.1f %% of attempt 1) improved %s\n",
                lc["metric"].get<std::string>().c_str(), med.dump().c_str(), slope,
                first != 0 ? 100.0 * slope / first : NAN, lc["cohorts"][0]["improved"].dump().c_str());
  }
  ASSERT_GT(headline, 0);
  // Every headline metric separates novice from expert, and every novice learning curve improves
  // from the first to the last attempt (issue 14's must-show).
  EXPECT_EQ(separated, headline) << separated << " of " << headline << " headline metrics separate";
  EXPECT_EQ(improved, with_curve) << improved << " of " << with_curve << " learning curves improve";
}

TEST(StudyAcceptance, ParticipantWithoutCohortIsExcluded) {
  if (dir().empty()) GTEST_SKIP() << "set STAPLESIM_ACCEPTANCE_DIR (run scripts/study_acceptance.sh)";
  const std::string scores = dir() + "/scores_nocohort", out = dir() + "/study_nocohort";
  fs::remove_all(scores);
  fs::create_directories(scores);
  int edited = 0;
  for (const auto& e : fs::directory_iterator(dir() + "/scores")) {
    json s = json::parse(clitest::slurp(e.path().string()));
    if (s["session"]["participant"] == "N03") { s["session"]["cohort"] = ""; ++edited; }
    std::ofstream(scores + "/" + e.path().filename().string()) << s.dump(2);
  }
  ASSERT_GE(edited, 1);
  const auto r = clitest::run("study --from-scores " + scores + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(clitest::slurp(out + "/study.json"));
  ASSERT_EQ(static_cast<int>(j["excluded"].size()), edited);
  for (const json& x : j["excluded"]) {
    EXPECT_EQ(x["participant"], "N03");
    EXPECT_EQ(x["reason"], "no cohort");
  }
  EXPECT_NE(r.out.find("(participant 'N03'): no cohort"), std::string::npos) << r.out;
}
