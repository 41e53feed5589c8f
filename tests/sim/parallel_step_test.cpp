// The two-thread step (sim/parallel.hpp, sim/integrator_implicit.cpp) gives the same bits as the
// one-thread step: the work is cut into two parts by limb (a function of the state only) and the
// one-thread path runs exactly the phases of the two-thread path in the same order (part 0, part 1,
// then the cross rows on the caller), so every particle receives the same additions in the same
// order and every reduction combines the same per-part partial sums as part 0 + part 1.
//
// Why these tests can fail: a two-thread path that ran the cross rows before a part, added part 1's
// rows before part 0's to a shared particle, or combined partials as part 1 + part 0 (or a part
// that wrote outside its particle range, a data race) changes the last bits of some particle's
// force or of a CG dot product within a few steps (CG amplifies the rounding: alpha and beta
// depend on every dot product), and World::hash() covers x, v and warm_dv to the bit. The contact
// stencils between the limbs (cross rows) act from the first steps, the seam links and hinges of
// the join cross the limbs after it: the comparison runs through both.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "threads_env_unset.hpp"
#include "sim/bending.hpp"
#include "sim/input_source.hpp"
#include "sim/integrator.hpp"
#include "sim/parallel.hpp"
#include "sim/step_loop.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

// STAPLESIM_THREADS unset for the test (tests/sim/threads_env_unset.hpp).
class ParallelStep : public ThreadsEnvUnset {};

std::shared_ptr<const sim::Scene> scene_with_threads(int threads) {
  sim::Scene sc = sim::load_scene(kSrc + "/sessions/side_to_side.json");
  sc.integrator.threads = threads;
  return std::make_shared<const sim::Scene>(std::move(sc));
}

// One step of `w` with the next frame of `src`.
void step_one(sim::World& w, sim::InputSource& src) {
  sim::RunLimits lim;
  lim.end_step = w.step_count() + 1;
  sim::run_steps(w, &src, {}, lim);
}

TEST_F(ParallelStep, ThreadCountResolution) {
  EXPECT_EQ(sim::resolve_threads(1, true, 100000), 1);
  EXPECT_EQ(sim::resolve_threads(2, false, 1), 2);
  EXPECT_EQ(sim::resolve_threads(0, false, 100000), 1);  // one limb: nothing to run side by side
  EXPECT_EQ(sim::resolve_threads(0, true, 10), 1);       // too small to pay
  if (std::thread::hardware_concurrency() >= 2) {
    EXPECT_EQ(sim::resolve_threads(0, true, 800), 2);
  }
  setenv("STAPLESIM_THREADS", "1", 1);
  EXPECT_EQ(sim::resolve_threads(2, true, 800), 1);
  setenv("STAPLESIM_THREADS", "2", 1);
  EXPECT_EQ(sim::resolve_threads(1, true, 800), 2);
  unsetenv("STAPLESIM_THREADS");
}

// The integrator alone on the same states: 1 and 2 threads, with hinges and contacts, the same
// bits every step; the two-thread integrator really runs two threads.
TEST_F(ParallelStep, IntegratorSameBitsWithOneAndTwoThreads) {
  auto sc = scene_with_threads(0);
  sim::World w(sc);
  sim::State s1 = w.state();
  sim::State s2 = s1;
  sim::IntegratorParams p1 = sc->integrator, p2 = sc->integrator;
  p1.threads = 1;
  p2.threads = 2;
  auto one = sim::make_implicit_euler(p1);
  auto two = sim::make_implicit_euler(p2);
  sim::TissueContact contact;
  for (int k = 0; k < 300; ++k) {
    sim::IntegratorStats a, b;
    sim::ForceTerms t1, t2;
    sim::bending_terms(s1, t1, one->parallel());
    sim::bending_terms(s2, t2, two->parallel());
    contact.terms(*sc, s1, w.particle_radius(), w.particle_limb(), t1, nullptr);
    contact.terms(*sc, s2, w.particle_radius(), w.particle_limb(), t2, nullptr);
    one->advance(*sc, s1, &a, &t1);
    two->advance(*sc, s2, &b, &t2);
    ASSERT_EQ(a.iterations, b.iterations) << "step " << k;
    ASSERT_EQ(a.threads, 1);
    ASSERT_EQ(b.threads, 2);
    ASSERT_EQ(std::memcmp(&a.residual, &b.residual, sizeof(double)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.x.data(), s2.x.data(), s1.x.size() * sizeof(sim::Vec3)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.v.data(), s2.v.data(), s1.v.size() * sizeof(sim::Vec3)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.warm_dv.data(), s2.warm_dv.data(), s1.x.size() * sizeof(sim::Vec3)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.warm_dv_prev.data(), s2.warm_dv_prev.data(), s1.x.size() * sizeof(sim::Vec3)), 0) << "step " << k;
  }
  EXPECT_EQ(one->threads(), 1);
  EXPECT_EQ(two->threads(), 2);
  // The worker really ran parts (~15 fork/joins a step; a part it did not claim in time runs on
  // the caller, the same bits).
  EXPECT_GT(two->parallel()->worker_runs(), 0u);
}

// The expert trajectory through the default scene, one world with 1 thread and one with 2 in
// lock step, World::hash() compared after every step: the first second from the start, then from
// the state 0.5 s before the fire (the fire button at 48 s, sessions/make_expert.py) through the
// fire and join to 1.5 s after the join (the seam's links, hinges and cubes cross the limbs). The
// first 47.5 s run once (one thread) to reach it: ~30 s of CPU in all.
TEST_F(ParallelStep, ExpertTrajectorySameHashEveryStepThroughTheJoin) {
  auto sc1 = scene_with_threads(1), sc2 = scene_with_threads(2);
  auto model1 = sim::Model::compile(sc1);
  auto model2 = sim::Model::compile(sc2);
  const std::string traj = kSrc + "/sessions/expert.trajectory.json";
  // The first second, from the initial state.
  {
    sim::World w1(model1), w2(model2);
    auto src1 = sim::open_trajectory(traj, *sc1), src2 = sim::open_trajectory(traj, *sc2);
    for (int k = 0; k < 1000; ++k) {
      step_one(w1, *src1);
      step_one(w2, *src2);
      ASSERT_EQ(w1.hash(), w2.hash()) << "step " << k;
    }
  }
  // To 47.5 s with one thread, then both from that state through the join.
  const int64_t t0 = 47500;
  sim::World pre(model1);
  {
    auto src = sim::open_trajectory(traj, *sc1);
    sim::RunLimits lim;
    lim.end_step = t0;
    sim::run_steps(pre, src.get(), {}, lim);
  }
  ASSERT_EQ(pre.step_count(), t0);
  ASSERT_FALSE(pre.stopped());
  const uint64_t topo0 = pre.state().topology_version;
  sim::World w1(model1, pre.state()), w2(model2, pre.state());
  auto src1 = sim::open_trajectory(traj, *sc1), src2 = sim::open_trajectory(traj, *sc2);
  for (int64_t k = 0; k < t0; ++k) {  // the sources to step t0 (same frames as `pre` consumed)
    sim::InputFrame f;
    src1->next(k, f);
    f.samples.clear();
    src2->next(k, f);
  }
  int64_t joined_at = -1;
  for (int64_t k = t0; k < 55000; ++k) {
    step_one(w1, *src1);
    step_one(w2, *src2);
    ASSERT_EQ(w1.hash(), w2.hash()) << "step " << k;
    ASSERT_FALSE(w1.stopped()) << "step " << k;
    if (joined_at < 0 && w1.state().topology_version != topo0) joined_at = k;
    if (joined_at >= 0 && k >= joined_at + 1500) break;
  }
  ASSERT_GE(joined_at, 0) << "the expert trajectory fired no staple before 55 s";
  std::printf("joined at step %lld, compared to step %lld\n", static_cast<long long>(joined_at),
              static_cast<long long>(w1.step_count()));
  EXPECT_FALSE(w1.state().cubes.empty());  // the join's particle-cubes are in the compared states
}

// A/B: the two-thread step run twice at once, in two worlds on two caller threads (four threads):
// the worlds share nothing mutable, so both give the single-threaded world's bits.
TEST_F(ParallelStep, TwoWorldsAtOnceShareNothing) {
  auto sc1 = scene_with_threads(1), sc2 = scene_with_threads(2);
  const int steps = 1500;
  sim::World ref(sc1);
  for (int k = 0; k < steps; ++k) ref.step(sim::InputFrame{});
  uint64_t h[2] = {0, 0};
  auto run = [&](int i) {
    sim::World w(sc2);
    for (int k = 0; k < steps; ++k) w.step(sim::InputFrame{});
    h[i] = w.hash();
  };
  std::thread a(run, 0), b(run, 1);
  a.join();
  b.join();
  EXPECT_EQ(h[0], ref.hash());
  EXPECT_EQ(h[1], ref.hash());
}

}  // namespace
