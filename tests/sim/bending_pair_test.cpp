// sim/bending_pair.hpp (two hinges per sim::simd::F2) against the scalar hinge_psi and loops
// (tests/sim/bending_pair_cases.hpp; bending_scalar_test.cpp runs them on the scalar F2), and
// bending_terms / bending_energy / bending_terms with the energy against the scalar reference loop,
// with 1 and 2 threads.
#include "sim/bending_pair.hpp"

#define BENDING_PAIR_SUITE BendingPair
#include "bending_pair_cases.hpp"

#include "sim/parallel.hpp"
#include "sim/step_loop.hpp"

namespace {

TEST(BendingPair, BendingTermsAndEnergySameAsTheScalarLoopWithOneAndTwoThreads) {
  const sim::State s = test_state();
  const size_t nh = s.hinges.size();
  std::vector<sim::Stencil> ref;
  sim::Stencil first;  // an entry already there: bending_terms appends
  first.p = {1, 2, 3, 4, 5, 6};
  first.phi = 0.25;
  ref.push_back(first);
  reference_terms(s, 0, nh / 2, ref);
  reference_terms(s, nh / 2, nh, ref);
  const double e_ref = reference_energy(s, 0, nh / 2) + reference_energy(s, nh / 2, nh);
  sim::Parallel one(1), two(2);
  for (sim::Parallel* par : {static_cast<sim::Parallel*>(nullptr), &one, &two}) {
    for (int rep = 0; rep < 3; ++rep) {  // again: the scratch is reused
      sim::ForceTerms t, te;
      t.stencils.push_back(first);
      te.stencils.push_back(first);
      sim::bending_terms(s, t, par);
      expect_same_stencils(t.stencils, ref);
      EXPECT_EQ(t.bending, ref.size());
      double e = -1;
      sim::bending_terms(s, te, par, &e);
      expect_same_stencils(te.stencils, ref);
      EXPECT_EQ(te.bending, ref.size());
      EXPECT_TRUE(same(e, e_ref));
      EXPECT_TRUE(same(sim::bending_energy(s, par), e_ref));
      sim::ForceTerms tn;
      sim::bending_terms(s, tn, par, nullptr);  // no energy asked: bending_terms itself
      expect_same_stencils(tn.stencils, std::vector<sim::Stencil>(ref.begin() + 1, ref.end()));
    }
  }
  // The worker really ran a part (on a loaded machine the caller may take part 1 itself: again).
  for (int k = 0; k < 2000 && two.worker_runs() < 3; ++k) {
    sim::ForceTerms t;
    double e = -1;
    sim::bending_terms(s, t, &two, &e);
    EXPECT_TRUE(same(e, e_ref));
    ASSERT_EQ(t.stencils.size() + 1, ref.size());
    if (k % 2 == 0) expect_same_stencils(t.stencils, std::vector<sim::Stencil>(ref.begin() + 1, ref.end()));
  }
  EXPECT_GE(two.worker_runs(), 3u);
  EXPECT_GT(e_ref, 0.0);
}

// bending_terms_replace: out.stencils becomes exactly the hinge stencils whatever it held (fewer,
// more, garbage), the same bits as bending_terms into an empty ForceTerms; with the energy too.
TEST(BendingPair, ReplaceSameAsBendingTermsWhateverTheOldStencils) {
  sim::Parallel one(1), two(2);
  sim::Stencil junk;
  junk.p = {9, 9, 9, 9, 9, 9};
  junk.g[5] = {1, 2, 3};
  junk.n = 3;
  junk.phi = junk.k = junk.c = std::numeric_limits<double>::quiet_NaN();
  for (bool defects : {true, false}) {  // without defects the first half skips no hinge: no gap
    const sim::State s = test_state(defects);
    const size_t nh = s.hinges.size();
    std::vector<sim::Stencil> ref;
    reference_terms(s, 0, nh / 2, ref);
    reference_terms(s, nh / 2, nh, ref);
    if (!defects) ASSERT_EQ(ref.size(), nh);
    const double e_ref = reference_energy(s, 0, nh / 2) + reference_energy(s, nh / 2, nh);
    for (sim::Parallel* par : {static_cast<sim::Parallel*>(nullptr), &one, &two})
      for (size_t old : {size_t{0}, size_t{1}, nh / 2, nh - 1, nh, nh + 100}) {
        sim::ForceTerms t;
        t.stencils.assign(old, junk);
        t.bending = 12345;
        double e = -1;
        sim::bending_terms_replace(s, t, par, &e);
        expect_same_stencils(t.stencils, ref);
        EXPECT_EQ(t.bending, ref.size());
        EXPECT_TRUE(same(e, e_ref));
        // Again on its own output (the step-to-step reuse), without the energy.
        sim::bending_terms_replace(s, t, par);
        expect_same_stencils(t.stencils, ref);
        EXPECT_EQ(t.bending, ref.size());
      }
  }
}

// At rest, the default scene: no stencil is skipped, and the energy with the terms is
// bending_energy of the state.
TEST(BendingPair, DefaultSceneEnergyWithTheTerms) {
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World w(sc);
  sim::RunLimits lim;
  lim.end_step = 30;
  sim::run_steps(w, nullptr, {}, lim);
  ASSERT_EQ(w.step_count(), 30);
  sim::Parallel two(2);
  for (sim::Parallel* par : {static_cast<sim::Parallel*>(nullptr), &two}) {
    sim::ForceTerms t, r;
    double e = -1, er = -1;
    sim::bending_terms(w.state(), t, par, &e);
    sim::bending_terms_replace(w.state(), r, par, &er);
    EXPECT_EQ(t.stencils.size(), w.state().hinges.size());
    expect_same_stencils(r.stencils, t.stencils);
    EXPECT_TRUE(same(e, sim::bending_energy(w.state())));
    EXPECT_TRUE(same(er, e));
  }
}

}  // namespace
