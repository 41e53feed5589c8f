// World::step on the default scene and small scenes: determinism of the hash sequence, sensitivity
// to a one-ulp change of an input, static equilibrium of a hanging limb, instability detection.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "sim/forces.hpp"
#include "sim/serialize.hpp"
#include "sim/world.hpp"

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

// Symplectic Euler on the default wall (E 60 kPa, Rayleigh beta 1 ms) is stable only for
// dt < 2 / (beta omega_max^2) ~ 0.09 ms (explicit stiffness-proportional damping), so it runs at
// 0.05 ms here; the implicit integrators keep the scene's 1 ms.
std::shared_ptr<const sim::Scene> default_scene(sim::IntegratorKind k) {
  sim::Scene sc = sim::load_scene(kSrc + "/sessions/side_to_side.json");
  sc.integrator.kind = k;
  if (k == sim::IntegratorKind::SymplecticEuler) sc.dt = 5e-5;
  return std::make_shared<const sim::Scene>(std::move(sc));
}

std::vector<uint64_t> hash_sequence(std::shared_ptr<const sim::Scene> sc, int steps) {
  sim::World w(sc);
  std::vector<uint64_t> h;
  const sim::InputFrame none;
  for (int i = 0; i < steps; ++i) {
    const sim::StepResult r = w.step(none);
    EXPECT_TRUE(r.stable) << r.stability.reason;
    h.push_back(w.hash());
  }
  return h;
}

class WorldPerIntegrator : public testing::TestWithParam<sim::IntegratorKind> {};

TEST_P(WorldPerIntegrator, SameRunTwiceSameHashEveryStep) {
  const auto sc = default_scene(GetParam());
  const auto a = hash_sequence(sc, 300), b = hash_sequence(sc, 300);
  ASSERT_EQ(a.size(), 300u);
  EXPECT_EQ(a, b);
  // The state does change every step (the limbs settle under gravity on the table).
  for (size_t i = 1; i < a.size(); ++i) EXPECT_NE(a[i], a[i - 1]) << "step " << i;
}

TEST_P(WorldPerIntegrator, OneUlpOfOneInputChangesTheHash) {
  const auto base = default_scene(GetParam());
  const auto ref = hash_sequence(base, 5);
  {
    sim::Scene sc = *base;
    sc.limbs[1].wall.youngs_modulus = std::nextafter(sc.limbs[1].wall.youngs_modulus, 1e9);
    const auto h = hash_sequence(std::make_shared<const sim::Scene>(sc), 5);
    EXPECT_NE(h[4], ref[4]);
  }
  // (Not gravity: with XPBD's h = dt / substeps, h * g for g and g one ulp off can round to the same
  // double, and then nothing downstream differs - no value changes, so no hash can.)
  {  // placement of a limb: changes particle positions, so the very first hash
    sim::Scene sc = *base;
    sc.limbs[0].position.y = std::nextafter(sc.limbs[0].position.y, 1.0);
    const auto h = hash_sequence(std::make_shared<const sim::Scene>(sc), 1);
    EXPECT_NE(h[0], ref[0]);
  }
}

TEST_P(WorldPerIntegrator, DefaultSceneStaysStableForTwoSeconds) {
  sim::World w(default_scene(GetParam()));
  const sim::InputFrame none;
  const int steps = static_cast<int>(2.0 / w.scene().dt + 0.5);
  for (int i = 0; i < steps; ++i) ASSERT_TRUE(w.step(none).stable) << "step " << i;
  // Resting on the table, nothing falls through it (pinned particles are held off it).
  const sim::Scene& sc = w.scene();
  for (size_t p = 0; p < w.state().x.size(); ++p)
    if (w.state().inv_mass[p] > 0) EXPECT_GE(w.state().x[p].z, sc.table.height + w.particle_radius()[p] - 1e-12);
  // Settling: kinetic energy after 2 s is small against the potential energy released.
  EXPECT_LT(sim::kinetic_energy(w.state()), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(All, WorldPerIntegrator,
                         testing::Values(sim::IntegratorKind::SymplecticEuler, sim::IntegratorKind::ImplicitEuler,
                                         sim::IntegratorKind::Xpbd),
                         [](const auto& info) { return std::string(sim::integrator_name(info.param)); });

// A limb hanging from its pinned top layer settles where the reaction of the pinned layer balances
// the weight of the free particles.
TEST(World, HangingLimbReachesStaticEquilibrium) {
  const std::string text = R"({
    "staplesim_scene": 1, "name": "hanging", "dt_s": 0.001,
    "integrator": {"type": "implicit_euler", "cg_tolerance": 1e-10, "cg_max_iterations": 500},
    "limbs": [{"name": "A", "mesh": {"tube": {"length_mm": 100, "diameter_mm": 30, "around": 24, "along": 20}},
      "position_mm": [0, 0, 0], "orientation_wxyz": [0, 1, 0, 0],
      "grid": {"layers": 12, "particles_per_layer": 12, "rings": 2}, "mass_g": 20,
      "stretch": {"stiffness_N_per_m": 20, "damping_N_s_per_m": 0.2},
      "bend": {"stiffness_N_per_m": 4, "damping_N_s_per_m": 0.05}, "pinned_layers": [0]}]})";
  auto sc = std::make_shared<const sim::Scene>(sim::parse_scene(text, "hanging.json", "."));
  sim::World w(sc);
  const sim::InputFrame none;
  for (int i = 0; i < 6000; ++i) ASSERT_TRUE(w.step(none).stable);
  const sim::State& s = w.state();
  // Reaction on the pinned particles = minus the spring forces the free particles exert on them.
  std::vector<sim::Vec3> f;
  sim::accumulate_forces(*sc, s, s.x, s.v, f);
  sim::Vec3 reaction;
  double weight = 0, worst_free = 0;
  for (size_t p = 0; p < s.x.size(); ++p) {
    if (s.inv_mass[p] == 0) reaction -= f[p];  // f excludes gravity for pinned particles
    else {
      weight += s.mass[p] * 9.81;
      worst_free = std::max(worst_free, sim::norm(f[p]));
    }
  }
  // Stated tolerances: reaction within 0.1 % of the weight; residual force on any free particle below
  // 0.1 % of that particle's weight (static equilibrium).
  EXPECT_NEAR(reaction.z, weight, 1e-3 * weight);
  EXPECT_NEAR(reaction.x, 0, 1e-3 * weight);
  EXPECT_NEAR(reaction.y, 0, 1e-3 * weight);
  EXPECT_LT(worst_free, 1e-3 * s.mass[s.x.size() - 1] * 9.81);
  // The limb hangs below its pin and has stretched.
  EXPECT_LT(s.x.back().z, -0.1);
}

TEST(World, ExplicitBlowUpIsStoppedWithParticlesAndStep) {
  sim::Scene sc = sim::load_scene(kSrc + "/sessions/side_to_side.json");
  sc.integrator.kind = sim::IntegratorKind::SymplecticEuler;
  for (auto& l : sc.limbs) l.stretch.stiffness = 5000;  // omega dt ~ 28 >> 2
  sim::World w(std::make_shared<const sim::Scene>(sc));
  const sim::InputFrame none;
  int64_t stopped_at = -1;
  sim::StepResult last;
  for (int i = 0; i < 2000 && stopped_at < 0; ++i) {
    last = w.step(none);
    if (!last.stable) stopped_at = w.step_count() - 1;
  }
  ASSERT_GE(stopped_at, 0) << "the explicit integrator should have been stopped";
  EXPECT_FALSE(last.stability.particles.empty());
  ASSERT_FALSE(last.events.empty());
  EXPECT_EQ(last.events.back().kind(), "instability");
  EXPECT_EQ(last.events.back().step, stopped_at);
  // No NaN ever made it into a state the world reports: every position is still finite or the
  // detector named it; and stepping again is refused.
  EXPECT_FALSE(w.step(none).stable);
  EXPECT_EQ(w.step_count(), stopped_at + 1);
}

TEST(World, StepEndTimesFollowTheIntegerRule) {
  EXPECT_EQ(sim::step_end_time_us(1e-3, 0), 1000);
  EXPECT_EQ(sim::step_end_time_us(1e-3, 999), 1000000);
  EXPECT_EQ(sim::step_end_time_us(1e-3, 59999), 60000000);
  EXPECT_EQ(sim::step_end_time_us(5e-4, 1), 1000);
  EXPECT_EQ(sim::step_end_time_us(1.0 / 60, 0), 16666);
  EXPECT_EQ(sim::step_end_time_us(1.0 / 60, 2), 50000);
}

TEST(World, CheckpointRestoreContinuesBitForBit) {
  const auto sc = default_scene(sim::IntegratorKind::ImplicitEuler);
  sim::World a(sc);
  const sim::InputFrame none;
  for (int i = 0; i < 100; ++i) a.step(none);
  sim::World b(a.model_ptr(), sim::deserialize_state(sim::serialize_state(a.state())));
  EXPECT_EQ(a.hash(), b.hash());
  for (int i = 0; i < 100; ++i) {
    a.step(none);
    b.step(none);
    ASSERT_EQ(a.hash(), b.hash()) << "step " << a.step_count();
  }
}

}  // namespace
