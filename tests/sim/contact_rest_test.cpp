// Tissue contact with the rest shape: a particle and a quad of the same limb that are within the
// contact distance at rest are the same stretch of wall, never a contact pair. On the default grid
// that changes nothing (ring-1 neighbours are already left out); on a fine grid it removes the
// self-contact at rest that stopped an 80 x 80 scene in its first step.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>

#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

std::shared_ptr<sim::Scene> scene(int n) {
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  if (n > 0)
    for (auto& l : sc->limbs) {
      const int c0 = l.per_layer;
      l.layers = n;
      l.per_layer = n;
      l.pinned_layers = {n - 1};
      l.antimesenteric = l.antimesenteric * n / c0;
    }
  return sc;
}

TEST(ContactRest, FineGridIsNotInSelfContactAtRest) {
  auto sc = scene(80);
  sim::World w(sc);
  const std::vector<sim::Vec3>& rest = w.model().initial_state().x;
  sim::ForceTerms with, without;
  sim::ContactStats sw, so;
  sim::TissueContact a, b;
  a.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), with, &sw, &rest);
  b.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), without, &so);
  // 1.2 mm around the ring against a 2.5 mm contact distance: without the rest shape thousands of
  // pairs two rings apart touch; with it none of the rest shape's pairs do.
  EXPECT_GT(so.tissue, 1000);
  EXPECT_EQ(sw.tissue, 0);
  // The world (which passes the rest shape) gets through its first steps: the energy check stopped
  // it in step 0 when the rest shape was in self-contact.
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(w.step(sim::InputFrame{}).stable) << "step " << k;
}

TEST(ContactRest, DefaultGridGetsTheSameTermsWithAndWithoutTheRestShape) {
  auto sc = scene(0);
  sim::World w(sc);
  const std::vector<sim::Vec3>& rest = w.model().initial_state().x;
  sim::TissueContact a, b;
  int contacts = 0;
  for (int k = 0; k < 600; ++k) {
    w.step(sim::InputFrame{});
    if (k % 20 != 0) continue;
    sim::ForceTerms ta, tb;
    sim::ContactStats sa, sb;
    a.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), ta, &sa, &rest);
    b.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), tb, &sb);
    ASSERT_EQ(ta.stencils.size(), tb.stencils.size()) << "step " << k;
    for (size_t i = 0; i < ta.stencils.size(); ++i) {
      ASSERT_EQ(ta.stencils[i].p, tb.stencils[i].p) << "step " << k;
      ASSERT_EQ(std::memcmp(&ta.stencils[i].phi, &tb.stencils[i].phi, sizeof(double)), 0) << "step " << k;
    }
    contacts += sa.tissue;
  }
  EXPECT_GT(contacts, 100);  // the limbs touch the table and each other: not a vacuous comparison
}

}  // namespace
