// staplesim synth: seeded error models on the expert trajectory; same seed, same bytes; the
// output is a valid trajectory for the scene and is labelled synthetic (also in a recorded session).
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "../cli/cli_helpers.hpp"
#include "record/session_reader.hpp"
#include "scoring/study_synth.hpp"
#include "sim/input_source.hpp"

using clitest::kSrc;

namespace {
std::string tmp(const std::string& name) { return testing::TempDir() + "/study_s_" + std::to_string(getpid()) + "_" + name; }
const sim::Scene& scene() {
  static const sim::Scene s = sim::load_scene(kSrc + "/sessions/side_to_side.json");
  return s;
}
const std::string& expert() {
  static const std::string e = clitest::slurp(kSrc + "/sessions/expert.trajectory.json");
  return e;
}
double last_time(const std::string& json) {
  const auto j = nlohmann::json::parse(json);
  double t = 0;
  for (const auto& [name, tool] : j["tools"].items()) t = std::max(t, tool["keyframes"].back()["t_s"].get<double>());
  return t;
}
}  // namespace

TEST(StudySynth, SameSeedSameBytesOtherSeedOtherBytes) {
  using scoring::SynthCohort;
  const auto a = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, 42, -1});
  const auto b = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, 42, -1});
  const auto c = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, 43, -1});
  EXPECT_EQ(a.json, b.json);
  EXPECT_NE(a.json, c.json);
  // The CLI writes exactly these bytes.
  const std::string out = tmp("n42.json");
  const auto r = clitest::run("synth --cohort novice --seed 42 --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(clitest::slurp(out), a.json);
}

TEST(StudySynth, ErrorModelsScaleWithTheCohort) {
  using scoring::SynthCohort;
  const double t_expert = last_time(expert());
  double novice = 0, inter = 0, exp = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const auto n = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, seed, -1});
    const auto i = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Intermediate, seed, -1});
    const auto e = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Expert, seed, -1});
    // Every result is a valid trajectory for the scene (the loader checks workspace, times, tools).
    EXPECT_NO_THROW(sim::open_trajectory_text(n.json, "novice", scene()));
    EXPECT_NO_THROW(sim::open_trajectory_text(e.json, "expert", scene()));
    novice += n.duration_s;
    inter += i.duration_s;
    exp += e.duration_s;
    EXPECT_NE(n.json.find("SYNTHETIC novice"), std::string::npos);
    EXPECT_FALSE(n.applied.empty());
  }
  // Pauses, regrasps and corrections add time; the shortened lock-to-fire hold removes a little.
  EXPECT_GT(novice / 8, inter / 8);
  EXPECT_GT(inter / 8, exp / 8);
  EXPECT_NEAR(exp / 8, t_expert, 3.0);
}

TEST(StudySynth, ZeroDeficitKeepsTheExpertPlan) {
  const auto z = scoring::synthesize_trajectory(expert(), "expert", scene(), {scoring::SynthCohort::Expert, 5, 0.0});
  const auto je = nlohmann::json::parse(expert());
  const auto jz = nlohmann::json::parse(z.json);
  for (const auto& [name, tool] : je["tools"].items()) {
    const auto& ke = tool["keyframes"];
    const auto& kz = jz["tools"][name]["keyframes"];
    ASSERT_EQ(ke.size(), kz.size()) << name;
    for (size_t i = 0; i < ke.size(); ++i) {
      EXPECT_DOUBLE_EQ(ke[i]["t_s"].get<double>(), kz[i]["t_s"].get<double>());
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(ke[i]["position_mm"][a].get<double>(), kz[i]["position_mm"][a].get<double>(), 1e-9);
    }
  }
}

TEST(StudySynth, LearningRuleImprovesOverAttempts) {
  using scoring::SynthCohort;
  for (int p = 1; p <= 4; ++p) {
    const double a1 = scoring::learning_deficit(SynthCohort::Novice, 7, p, 1);
    const double a3 = scoring::learning_deficit(SynthCohort::Novice, 7, p, 3);
    EXPECT_NEAR(a3, a1 * 0.49, 1e-12);
    EXPECT_GE(a1, 0.8);
    EXPECT_LE(a1, 1.2);
    EXPECT_LT(scoring::learning_deficit(SynthCohort::Expert, 7, p, 1), 0.13);
  }
}

TEST(StudySynth, RecordedSessionIsLabelledSynthetic) {
  const std::string t = tmp("i1.json");
  ASSERT_EQ(clitest::run("synth --cohort intermediate --seed 1 --out " + t).code, 0);
  const std::string db = tmp("i1.db");
  std::filesystem::remove(db);
  const auto r = clitest::run("record --scene " + kSrc + "/sessions/side_to_side.json --input " + t +
                              " --seconds 0.02 --cohort intermediate --out " + db);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(record::SessionReader(db).meta().at("synthetic"), "1");
  EXPECT_EQ(clitest::run("synth --cohort wizard --seed 1 --out " + t).code, 1);
}
