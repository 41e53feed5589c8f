// XPBD's two-part step (sim/integrator_xpbd.cpp, sim/parallel.hpp): the constraints of each limb
// (links, anchors, hinges and contacts with all particles in one limb) run as part 0 and part 1, the
// constraints across the limbs (contacts between them, the join's seam) on the caller after both,
// so 1 and 2 threads give the same bits; the order is a pure function of the state (a fresh
// integrator, as after a checkpoint restore, gives the bits of a long-running one), and a change
// of the link set or of the limb partition recomputes it.
//
// Why these tests can fail: a part that touched a particle of the other part (a data race, or a
// cross constraint sorted into a part), a cross pass run before a part's, an order cached across a
// topology change (a stale colour or segment), or a thread-count-dependent path.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "threads_env_unset.hpp"
#include "sim/bending.hpp"
#include "sim/integrator.hpp"
#include "sim/parallel.hpp"
#include "sim/step_loop.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

bool same_bits(const std::vector<sim::Vec3>& a, const std::vector<sim::Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(sim::Vec3)) == 0;
}

// STAPLESIM_THREADS unset for the test (tests/sim/threads_env_unset.hpp).
class XpbdParallel : public ThreadsEnvUnset {};

// The default scene (two limbs side by side, contacts between them from the first steps) with XPBD.
std::shared_ptr<const sim::Scene> xpbd_scene(int threads, int iterations = 1, int substeps = 5) {
  sim::Scene sc = sim::load_scene(kSrc + "/sessions/side_to_side.json");
  sc.integrator.kind = sim::IntegratorKind::Xpbd;
  sc.integrator.threads = threads;
  sc.integrator.iterations = iterations;
  sc.integrator.substeps = substeps;
  return std::make_shared<const sim::Scene>(std::move(sc));
}

// This step's hinges and contacts at s (as World computes them), with `par` for the hinges.
void terms_at(const sim::Scene& sc, const sim::World& w, const sim::State& s, sim::TissueContact& contact,
              sim::Parallel* par, sim::ForceTerms& t) {
  sim::bending_terms(s, t, par);
  contact.terms(sc, s, w.particle_radius(), w.particle_limb(), t, nullptr);
}

// The first particle of limb 1 (the default scene's second limb starts after the first's particles).
uint32_t second_limb_start(const sim::World& w) {
  const auto& limb = w.particle_limb();
  for (uint32_t p = 0; p < limb.size(); ++p)
    if (limb[p] != 0) return p;
  return static_cast<uint32_t>(limb.size());
}

// The integrator alone: 1 and 2 threads on the same states, with hinges, contacts between the
// limbs (the cross segment) and, from step 150, links across the limbs added without a topology
// version bump (as the join's seam): the same bits every step; the two-thread one really forks.
TEST_F(XpbdParallel, IntegratorSameBitsWithOneAndTwoThreads) {
  auto sc = xpbd_scene(0);
  sim::World w(sc);
  sim::State s1 = w.state();
  // A grasp-like anchor on each limb.
  const uint32_t b0 = second_limb_start(w);
  ASSERT_LT(b0, s1.x.size());
  for (uint32_t p : {3u, b0 + 7}) {
    sim::AnchorSpring an;
    an.particle = p;
    an.tool = 0;
    an.local = {0.001, -0.002, 0.0005};
    an.stiffness = 20;
    an.damping = 0.02;
    s1.anchors.push_back(an);
  }
  s1.tools[0].position = s1.x[3] + sim::Vec3{0.004, 0.001, 0.01};
  s1.tools[0].velocity = {0.05, 0, 0.02};
  sim::State s2 = s1;
  sim::IntegratorParams p1 = sc->integrator, p2 = sc->integrator;
  p1.threads = 1;
  p2.threads = 2;
  auto one = sim::make_xpbd(p1);
  auto two = sim::make_xpbd(p2);
  sim::TissueContact c1, c2;
  size_t contacts = 0;
  for (int k = 0; k < 300; ++k) {
    if (k == 150)
      for (sim::State* s : {&s1, &s2})
        for (uint32_t i = 0; i < 5; ++i) {
          sim::Link l = s->links[0];
          l.a = 40 + i;
          l.b = b0 + 40 + i;
          l.rest = sim::norm(s->x[l.b] - s->x[l.a]);
          s->links.push_back(l);
        }
    sim::IntegratorStats a, b;
    sim::ForceTerms t1, t2;
    terms_at(*sc, w, s1, c1, one->parallel(), t1);
    terms_at(*sc, w, s2, c2, two->parallel(), t2);
    contacts += t1.stencils.size() - t1.bending;
    one->advance(*sc, s1, &a, &t1);
    two->advance(*sc, s2, &b, &t2);
    ASSERT_EQ(a.threads, 1);
    ASSERT_EQ(b.threads, 2);
    ASSERT_TRUE(same_bits(s1.x, s2.x)) << "step " << k;
    ASSERT_TRUE(same_bits(s1.v, s2.v)) << "step " << k;
  }
  EXPECT_GT(contacts, 0u);  // the cross segment was exercised
  EXPECT_EQ(one->threads(), 1);
  EXPECT_EQ(two->threads(), 2);
  EXPECT_GT(two->parallel()->worker_runs(), 0u);
}

// A fresh integrator (checkpoint restore) from a long-running one's state gives its bits, before
// and after a change of the link set without a version bump (links across the limbs appended, a
// link killed) that moves links into the cross segment and recolours.
TEST_F(XpbdParallel, FreshIntegratorGivesTheRunningOnesBits) {
  auto sc = xpbd_scene(2);
  sim::World w(sc);
  const uint32_t b0 = second_limb_start(w);
  sim::State s = w.state();
  auto running = sim::make_xpbd(sc->integrator);
  sim::TissueContact contact;
  auto step = [&](sim::Integrator& in, sim::State& st, sim::TissueContact& c) {
    sim::ForceTerms t;
    terms_at(*sc, w, st, c, in.parallel(), t);
    in.advance(*sc, st, nullptr, &t);
  };
  for (int k = 0; k < 200; ++k) step(*running, s, contact);
  for (int round = 0; round < 2; ++round) {
    if (round == 1) {
      for (uint32_t i = 0; i < 4; ++i) {
        sim::Link l = s.links[1];
        l.a = 60 + i;
        l.b = b0 + 60 + i;
        l.rest = sim::norm(s.x[l.b] - s.x[l.a]);
        s.links.push_back(l);
      }
      s.links[5].alive = false;
    }
    sim::State t = s;
    auto fresh = sim::make_xpbd(sc->integrator);
    sim::TissueContact c2;
    for (int k = 0; k < 100; ++k) {
      step(*running, s, contact);
      step(*fresh, t, c2);
      ASSERT_TRUE(same_bits(s.x, t.x)) << "round " << round << " step " << k;
      ASSERT_TRUE(same_bits(s.v, t.v)) << "round " << round << " step " << k;
    }
  }
}

// World with XPBD: 1 and 2 threads (the integrator's Parallel also runs the hinges, contacts and
// stability check), the same hash after every one of 400 steps.
TEST_F(XpbdParallel, WorldSameHashWithOneAndTwoThreads) {
  sim::World w1(xpbd_scene(1)), w2(xpbd_scene(2));
  for (int64_t k = 1; k <= 400; ++k) {
    sim::RunLimits lim;
    lim.end_step = k;
    sim::run_steps(w1, nullptr, {}, lim);
    sim::run_steps(w2, nullptr, {}, lim);
    ASSERT_EQ(w1.step_count(), k);
    ASSERT_EQ(w1.hash(), w2.hash()) << "step " << k;
  }
}

// Several Gauss-Seidel iterations per substep (the multipliers' path: one fork per iteration).
TEST_F(XpbdParallel, WorldSameHashWithOneAndTwoThreadsThreeIterations) {
  sim::World w1(xpbd_scene(1, 3, 2)), w2(xpbd_scene(2, 3, 2));
  for (int64_t k = 1; k <= 200; ++k) {
    sim::RunLimits lim;
    lim.end_step = k;
    sim::run_steps(w1, nullptr, {}, lim);
    sim::run_steps(w2, nullptr, {}, lim);
    ASSERT_EQ(w1.hash(), w2.hash()) << "step " << k;
  }
}

}  // namespace
