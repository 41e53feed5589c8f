// staplesim synth: seeded error models on the expert trajectory; same seed, same bytes; the
// output is a valid trajectory for the scene and is labelled synthetic (also in a recorded session).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "../cli/cli_helpers.hpp"
#include "record/session_reader.hpp"
#include "scoring/study_synth.hpp"
#include "sim/input_source.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"
#include "sim/vec3.hpp"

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

namespace {
// Position of a tool at time t from a trajectory's keyframes (linear, as the player interpolates).
sim::Vec3 position_at(const nlohmann::json& keys, double t) {
  auto pos = [&](size_t i) {
    const auto& p = keys[i]["position_mm"];
    return sim::Vec3{p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
  };
  if (t <= keys.front()["t_s"].get<double>()) return pos(0);
  for (size_t i = 1; i < keys.size(); ++i) {
    const double t1 = keys[i]["t_s"].get<double>();
    if (t1 < t) continue;
    const double t0 = keys[i - 1]["t_s"].get<double>();
    const double u = (t - t0) / (t1 - t0);
    return pos(i - 1) + u * (pos(i) - pos(i - 1));
  }
  return pos(keys.size() - 1);
}
}  // namespace

// Same seed, same trajectory, also through the learning rule of synth-study.
TEST(StudySynth, SameSessionSeedSameTrajectory) {
  using scoring::SynthCohort;
  const uint64_t seed = scoring::synth_session_seed(7, SynthCohort::Novice, 3, 2);
  const double s = scoring::learning_deficit(SynthCohort::Novice, 7, 3, 2);
  const auto a = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, seed, s});
  const auto b = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, seed, s});
  EXPECT_EQ(a.json, b.json);
  EXPECT_EQ(a.applied, b.applied);
  EXPECT_NE(seed, scoring::synth_session_seed(7, SynthCohort::Novice, 3, 3));
}

// The documented rule: with the same draws (seed), a smaller deficit never gives a larger error of
// any kind; over seeds, the mean size of every error model shrinks from attempt to attempt of the
// learning rule (deficit x 0.7 per attempt for novices).
TEST(StudySynth, ErrorMagnitudesShrinkWithTheDeficit) {
  using scoring::SynthCohort;
  const double deficits[] = {1.1, 0.77, 0.539};  // a novice's three attempts (f_p = 1.1)
  scoring::SynthErrors mean[3];
  constexpr int kSeeds = 12;
  for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
    scoring::SynthErrors e[3];
    for (int a = 0; a < 3; ++a)
      e[a] = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, seed, deficits[a]}).errors;
    for (int a = 1; a < 3; ++a) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " attempt " + std::to_string(a + 1));
      EXPECT_LE(e[a].hold_cut_s, e[a - 1].hold_cut_s);
      EXPECT_LE(e[a].insertion_loss_mm, e[a - 1].insertion_loss_mm);
      EXPECT_LE(e[a].roll_deg, e[a - 1].roll_deg);
      EXPECT_LE(e[a].overshoot_mm, e[a - 1].overshoot_mm);
      EXPECT_LE(e[a].wander_mm, e[a - 1].wander_mm);
      EXPECT_LE(e[a].regrasps, e[a - 1].regrasps);
      EXPECT_LE(e[a].pause_s, e[a - 1].pause_s);
      EXPECT_NEAR(e[a].tremor_mm, 0.4 * deficits[a], 1e-12);
    }
    for (int a = 0; a < 3; ++a) {
      mean[a].hold_cut_s += e[a].hold_cut_s / kSeeds;
      mean[a].insertion_loss_mm += e[a].insertion_loss_mm / kSeeds;
      mean[a].roll_deg += e[a].roll_deg / kSeeds;
      mean[a].overshoot_mm += e[a].overshoot_mm / kSeeds;
      mean[a].wander_mm += e[a].wander_mm / kSeeds;
      mean[a].regrasps += e[a].regrasps;
      mean[a].pause_s += e[a].pause_s / kSeeds;
    }
  }
  // Every model acts on a novice's first attempt and strictly less on the last (in the mean).
  EXPECT_GT(mean[0].hold_cut_s, mean[2].hold_cut_s + 2.0);  // s U(0.5, 0.85) x 15 s: ~8.7 s -> ~4.3 s
  EXPECT_GT(mean[0].insertion_loss_mm, mean[2].insertion_loss_mm + 2.0);  // 2 x s x (3 + 2) mm
  EXPECT_GT(mean[0].roll_deg, 1.5 * mean[2].roll_deg);  // probability and size both scale
  EXPECT_GT(mean[0].overshoot_mm, 1.5 * mean[2].overshoot_mm);
  EXPECT_GT(mean[0].wander_mm, 1.5 * mean[2].wander_mm);
  EXPECT_GT(mean[0].regrasps, mean[2].regrasps);
  EXPECT_GT(mean[0].pause_s, 2.0 * mean[2].pause_s);  // count and length both scale
  EXPECT_GT(mean[2].roll_deg, 0);
}

// Tremor is an action tremor: during a pause (and any hold of the plan) every tool is exactly still,
// so hesitation shows as idle time; while a tool moves, it trembles.
TEST(StudySynth, NoTremorDuringPauses) {
  using scoring::SynthCohort;
  int pauses = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const auto r = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, seed, 1.0});
    const auto j = nlohmann::json::parse(r.json);
    EXPECT_EQ(r.pauses_s.size(), static_cast<size_t>(std::count_if(r.applied.begin(), r.applied.end(), [](const std::string& a) {
                return a.rfind("pause ", 0) == 0;
              })));
    for (const auto& [a, b] : r.pauses_s) {
      ++pauses;
      ASSERT_GT(b, a);
      for (const auto& [name, tool] : j["tools"].items()) {
        const sim::Vec3 p0 = position_at(tool["keyframes"], a);
        for (double t = a; t <= b; t += 0.005)
          ASSERT_LT(sim::norm(position_at(tool["keyframes"], t) - p0), 1e-9) << name << " moves at " << t << " s in the pause " << a << "-" << b;
      }
    }
    // The cartridge holds still over the compression (lock to fire) too, and trembles on its way in.
    const auto& cart = j["tools"]["cartridge"]["keyframes"];
    double lock = -1, fire = -1;
    for (size_t i = 1; i < cart.size(); ++i) {
      if (lock < 0 && cart[i].value("jaw", 1.0) == 0.0 && cart[i - 1].value("jaw", 1.0) > 0) lock = cart[i]["t_s"].get<double>();
      if (lock >= 0 && fire < 0 && cart[i].value("buttons", 0) != 0) fire = cart[i]["t_s"].get<double>();
    }
    ASSERT_GT(fire, lock);
    ASSERT_GT(lock, 0);
    // The compression interval (the fire press itself and the lock are its ends), minus any pause.
    const sim::Vec3 c0 = position_at(cart, lock);
    for (double t = lock; t <= fire; t += 0.01) EXPECT_LT(sim::norm(position_at(cart, t) - c0), 1e-9) << t;
    // The forceps' first move ((-60, 0, 80) to (-40, 17, 30) mm over 1.0-2.5 s, before any time
    // warp) leaves the straight line only by the tremor (0.4 mm per axis at this deficit).
    const auto& fc = j["tools"]["forceps"]["keyframes"];
    const sim::Vec3 l0{-60, 0, 80}, l1{-40, 17, 30};
    const sim::Vec3 dir = (1.0 / sim::norm(l1 - l0)) * (l1 - l0);
    double off_line = 0;
    for (double t = 1.05; t < 2.45; t += 0.01) {
      const sim::Vec3 d = position_at(fc, t) - l0;
      off_line = std::max(off_line, sim::norm(d - sim::dot(d, dir) * dir));
    }
    EXPECT_GT(off_line, 0.1);
    EXPECT_LT(off_line, 0.4 * std::sqrt(3.0) + 1e-6);
  }
  EXPECT_GE(pauses, 4);
}

namespace {
// Simulates a synthetic trajectory up to the stapler's fire and returns the fire event (nullopt when
// the session ends without one).
std::optional<sim::FireEvent> fire_of(const std::string& trajectory) {
  auto sc = std::make_shared<const sim::Scene>(scene());
  sim::World world(sc);
  auto src = sim::open_trajectory_text(trajectory, "synthetic", *sc);
  std::optional<sim::FireEvent> fire;
  sim::CallbackObserver obs(
      [&](const sim::World&, const sim::InputFrame&, const sim::StepResult& r) {
        for (const sim::Event& e : r.events)
          if (const auto* f = e.as<sim::FireEvent>()) fire = *f;
      },
      [&] { return fire.has_value(); });
  sim::run_steps(world, src.get(), {&obs}, {});
  return fire;
}
}  // namespace

// Model 3 on the round limbs: each fork rolls about its own limb's axis, so the cutting plane through
// the two forks crosses the limbs' layer-0 rings away from their antimesenteric borders. One session
// per error level of the same seed (28: at deficit 1.0 both forks roll 27.0 deg down the facing
// walls: cut j_c 1 / 0, dj 6.5 / -4.5 links; at 0.1 this seed draws no roll: j_c 14 / 5, dj -0.5 / 0.5), simulated
// up to the fire; the cut's offset dj from the border (FireEvent dj_a / dj_b, in links of 18 deg, what
// the scoring's antimesenteric error is made of) is the half-link floor at the expert level and
// at least 1.5 links at the novice level. Cost: two sessions simulated up to their fire (about 50 s
// each, in parallel): 234 s wall-clock at load average 8 on the 2-core machine.
TEST(StudySynth, RollMovesTheCutOffTheAntimesentericBorder) {
  using scoring::SynthCohort;
  constexpr uint64_t kSeed = 28;
  const auto expert_level = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Expert, kSeed, 0.1});
  const auto novice_level = scoring::synthesize_trajectory(expert(), "expert", scene(), {SynthCohort::Novice, kSeed, 1.0});
  ASSERT_GT(novice_level.errors.roll_deg, 25.0);
  EXPECT_LE(expert_level.errors.roll_deg, 0.1 * novice_level.errors.roll_deg + 1e-9);
  std::optional<sim::FireEvent> fe, fn;
  std::thread t([&] { fe = fire_of(expert_level.json); });
  fn = fire_of(novice_level.json);
  t.join();
  ASSERT_TRUE(fe.has_value()) << "expert-level session: no fire";
  ASSERT_TRUE(fn.has_value()) << "novice-level session: no fire";
  const double err_e = std::max(std::abs(fe->dj_a), std::abs(fe->dj_b));
  const double err_n = std::max(std::abs(fn->dj_a), std::abs(fn->dj_b));
  std::printf("expert level (roll %.2f deg): j_c %lld / %lld, dj %.1f / %.1f links; novice level (roll %.2f deg): j_c %lld / %lld, dj %.1f / %.1f links\n",
              expert_level.errors.roll_deg, static_cast<long long>(fe->jc_a), static_cast<long long>(fe->jc_b), fe->dj_a, fe->dj_b,
              novice_level.errors.roll_deg, static_cast<long long>(fn->jc_a), static_cast<long long>(fn->jc_b), fn->dj_a, fn->dj_b);
  EXPECT_LE(err_e, 0.5);  // 9 deg: on both borders
  EXPECT_GE(err_n, 1.5);  // >= 27 deg: off the border
}
