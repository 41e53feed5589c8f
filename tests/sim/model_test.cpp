// sim::Model (sim/model.hpp): compiled once from a scene, shared read-only by every World; a World
// restored from a checkpoint takes the Model and builds no grid, and steps bit for bit like the
// live world.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "sim/error.hpp"
#include "sim/model.hpp"
#include "sim/serialize.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

std::shared_ptr<const sim::Scene> scene() {
  static auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  return sc;
}

// Steps `w` to state step `to` with empty frames, returning the hash after every step.
std::vector<uint64_t> hashes_until(sim::World& w, int64_t to) {
  std::vector<uint64_t> h;
  sim::CallbackObserver obs([&h](const sim::World& ww, const sim::InputFrame&, const sim::StepResult& r) {
    EXPECT_TRUE(r.stable) << r.stability.reason;
    h.push_back(ww.hash());
  });
  sim::RunLimits lim;
  lim.end_step = to;
  sim::run_steps(w, nullptr, {&obs}, lim);
  return h;
}

TEST(Model, CompilesTheGridsOnceAndHoldsThePerParticleArrays) {
  const uint64_t before = sim::build_limb_calls();
  const auto m = sim::Model::compile(scene());
  EXPECT_EQ(sim::build_limb_calls() - before, scene()->limbs.size());
  ASSERT_EQ(m->limbs().size(), scene()->limbs.size());
  EXPECT_EQ(m->particle_count(), m->initial_state().x.size());
  size_t n = 0;
  for (size_t l = 0; l < m->limbs().size(); ++l) {
    const sim::LimbLayout& lay = m->limbs()[l];
    EXPECT_EQ(lay.first_particle, n);
    for (uint32_t p = 0; p < lay.particle_count(); ++p) {
      EXPECT_EQ(m->particle_limb()[lay.first_particle + p], l);
      EXPECT_EQ(m->particle_radius()[lay.first_particle + p], scene()->limbs[l].particle_radius);
    }
    n += lay.particle_count();
  }
  EXPECT_EQ(n, m->particle_count());
  EXPECT_GT(m->energy_scale(), 0);
  // The tools' view is the Model's arrays, not copies.
  const sim::ToolContext ctx = m->tool_context();
  EXPECT_EQ(&ctx.limbs, &m->limbs());
  EXPECT_EQ(&ctx.particle_radius, &m->particle_radius());
  EXPECT_EQ(&ctx.scene, &m->scene());
}

TEST(Model, WorldsOnOneModelBuildNoGridAndStepLikeAWorldWithItsOwn) {
  const auto m = sim::Model::compile(scene());
  const uint64_t before = sim::build_limb_calls();
  sim::World a(m), b(m);
  EXPECT_EQ(sim::build_limb_calls(), before);
  EXPECT_EQ(&a.model(), &b.model());
  EXPECT_EQ(&a.limbs(), &m->limbs());
  sim::World own(scene());  // compiles a Model of its own
  EXPECT_EQ(sim::build_limb_calls() - before, scene()->limbs.size());
  EXPECT_EQ(a.hash(), own.hash());
  EXPECT_EQ(sim::serialize_state(a.state()), sim::serialize_state(own.state()));
  const std::vector<uint64_t> ha = hashes_until(a, 50), hown = hashes_until(own, 50);
  EXPECT_EQ(ha, hown);
  // b was not touched by a's steps: the Model's initial state is not shared mutable data.
  EXPECT_EQ(b.step_count(), 0);
  EXPECT_EQ(sim::serialize_state(b.state()), sim::serialize_state(m->initial_state()));
}

TEST(Model, ARestoredWorldBuildsNoGridAndMatchesTheLiveWorldBitForBit) {
  const auto m = sim::Model::compile(scene());
  sim::World live(m);
  hashes_until(live, 120);
  const std::string ckpt = sim::serialize_state(live.state());
  const uint64_t before = sim::build_limb_calls();
  sim::World restored(m, sim::deserialize_state(ckpt, "test"));
  EXPECT_EQ(sim::build_limb_calls(), before) << "restoring a checkpoint ran grid construction";
  EXPECT_EQ(restored.hash(), live.hash());
  EXPECT_EQ(restored.step_count(), 120);
  EXPECT_EQ(restored.energy_scale(), live.energy_scale());
  const std::vector<uint64_t> hl = hashes_until(live, 300), hr = hashes_until(restored, 300);
  ASSERT_EQ(hl.size(), 180u);
  EXPECT_EQ(hl, hr);
  EXPECT_EQ(sim::serialize_state(live.state()), sim::serialize_state(restored.state()));
  EXPECT_EQ(sim::build_limb_calls(), before);
}

TEST(Model, ARestoredStateOfAnotherSceneIsRefused) {
  sim::Scene small = *scene();
  small.limbs[0].layers -= 1;  // a coarser grid: fewer particles
  const auto other = sim::Model::compile(std::make_shared<const sim::Scene>(std::move(small)));
  const auto m = sim::Model::compile(scene());
  EXPECT_THROW(sim::World(m, other->initial_state()), sim::InputError);
}

}  // namespace
