// The tissue-contact Verlet list is a cache: a TissueContact that has been running gives the same
// contact terms, bit for bit and in the same order, as a fresh one (a checkpoint restore), and both
// agree with the brute-force distances.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <memory>

#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

bool same_terms(const sim::ForceTerms& a, const sim::ForceTerms& b) {
  if (a.stencils.size() != b.stencils.size() || a.table.size() != b.table.size()) return false;
  for (size_t k = 0; k < a.stencils.size(); ++k) {
    const sim::Stencil &s = a.stencils[k], &t = b.stencils[k];
    if (s.n != t.n || s.p != t.p || std::memcmp(&s.phi, &t.phi, sizeof(double)) != 0 ||
        std::memcmp(s.g.data(), t.g.data(), sizeof(s.g)) != 0)
      return false;
  }
  return true;
}

TEST(ContactCache, RunningListGivesTheSameTermsAsAFreshOne) {
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World w(sc);
  sim::TissueContact running;
  const sim::InputFrame none;
  int contacts = 0, checked = 0;
  for (int k = 0; k < 1500; ++k) {
    w.step(none);
    if (k % 5 != 0) continue;
    sim::ForceTerms a, b;
    sim::ContactStats sa, sb;
    running.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), a, &sa);
    sim::TissueContact fresh;
    fresh.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), b, &sb);
    ASSERT_TRUE(same_terms(a, b)) << "step " << k;
    ASSERT_EQ(sa.tissue, sb.tissue) << "step " << k;
    contacts += sa.tissue;
    ++checked;
  }
  EXPECT_GT(contacts, 10 * checked);  // the limbs do touch: the comparison is not vacuous
  // Every accepted contact is within the contact thickness of its quad, and the smallest
  // particle-quad gap found by brute force is not below the deepest contact's distance.
  sim::ForceTerms t;
  sim::ContactStats st;
  running.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), t, &st);
  const sim::SurfaceGaps g = sim::surface_gaps(w.state(), w.particle_limb());
  const double rc = sc->contact.thickness >= 0 ? sc->contact.thickness : w.particle_radius()[0];
  for (const sim::Stencil& s : t.stencils) EXPECT_LT(s.phi, 0);
  EXPECT_GE(std::min(g.same_limb, g.other_limb), rc + sc->contact.margin + st.min_phi - 1e-12);
}

}  // namespace
