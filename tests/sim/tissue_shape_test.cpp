// Tissue that keeps its shape (issue 12): shear links and hinges rebuilt across the seam by
// split/join; tissue contact (broadphase equals brute force; a particle does not pass a quad of the
// other limb; the table holds a resting limb); the default limbs stay round for 10 s at rest.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "sim/bending.hpp"
#include "sim/input_source.hpp"
#include "sim/serialize.hpp"
#include "sim/shape_metrics.hpp"
#include "sim/split_join.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

using sim::Vec3;

std::shared_ptr<sim::Scene> default_scene() {
  return std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
}

bool usable(const sim::Quad& q) { return q.alive() && !(q.flags & sim::kQuadPartiallySplit); }

TEST(TissueShape, SplitJoinRebuildsShearLinksAndHingesAcrossTheSeam) {
  auto sc = default_scene();
  sim::World w(sc);
  sim::State s = w.state();
  sim::FireRequest f;
  f.layers_cut = 8;
  f.jc_a = 15;
  f.jc_b = 5;
  const sim::SplitJoinResult r = sim::split_and_join(s, w.limbs(), f);
  EXPECT_GT(r.join.shear_links_removed, 0);
  EXPECT_GT(r.join.shear_links_added, 0);
  EXPECT_GT(r.join.hinges_removed, 0);
  EXPECT_GT(r.join.hinges_added, 0);
  // Every usable quad has both diagonals alive; no alive shear link without its quad.
  std::set<std::pair<uint32_t, uint32_t>> diag;
  for (const sim::Link& l : s.links)
    if (l.alive && l.kind == sim::LinkKind::Shear) EXPECT_TRUE(diag.insert({l.a, l.b}).second) << "duplicate";
  size_t want = 0;
  for (const sim::Quad& q : s.quads) {
    if (!usable(q)) continue;
    want += 2;
    EXPECT_TRUE(diag.count({std::min(q.p[0], q.p[2]), std::max(q.p[0], q.p[2])}));
    EXPECT_TRUE(diag.count({std::min(q.p[1], q.p[3]), std::max(q.p[1], q.p[3])}));
  }
  EXPECT_EQ(diag.size(), want);
  // Hinges only between usable quads, and the seam quads (kQuadSeamTop / Bottom) have them.
  int seam_hinges = 0;
  for (const sim::Hinge& h : s.hinges) {
    if (!h.alive) continue;
    EXPECT_TRUE(usable(s.quads[h.quad[0]]) && usable(s.quads[h.quad[1]]));
    const uint8_t fl = s.quads[h.quad[0]].flags | s.quads[h.quad[1]].flags;
    seam_hinges += (fl & (sim::kQuadSeamTop | sim::kQuadSeamBottom)) != 0;
  }
  EXPECT_GE(seam_hinges, 2 * (f.layers_cut - 1));
  // New hinges are at rest where they were made (stapled as it lies).
  sim::ForceTerms t;
  sim::bending_terms(s, t);
  for (const sim::Stencil& st : t.stencils) EXPECT_NEAR(st.phi, 0.0, 1e-12);
  // The state (hinges included) survives a serialise round trip with the same hash.
  const sim::State back = sim::deserialize_state(sim::serialize_state(s), "test");
  EXPECT_EQ(sim::state_hash(back), sim::state_hash(s));
  EXPECT_EQ(back.hinges.size(), s.hinges.size());
}

TEST(TissueShape, BroadphaseFindsExactlyTheBruteForceContacts) {
  auto sc = default_scene();
  sc->contact.margin = 0.004;  // a thick shell: many contacts to compare
  sim::World w(sc);
  const sim::InputFrame none;
  for (int k = 0; k < 300; ++k) w.step(none);
  sim::TissueContact tc;
  sim::ForceTerms t;
  sim::ContactStats st;
  tc.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), t, &st);
  ASSERT_GT(st.tissue, 50);
  // Brute force: every particle against every quad outside its neighbourhood.
  const sim::State& s = w.state();
  std::set<std::pair<uint32_t, uint32_t>> nb;
  for (const sim::Link& l : s.links)
    if (l.alive && l.ring == 1) { nb.insert({l.a, l.b}); nb.insert({l.b, l.a}); }
  size_t brute = 0;
  for (const sim::Quad& q : s.quads) {
    if (!q.alive()) continue;
    for (uint32_t p = 0; p < s.x.size(); ++p) {
      bool ex = false;
      for (uint32_t c : q.p) ex = ex || c == p || nb.count({p, c});
      if (ex) continue;
      double w3[3];
      const double d2 = std::min(sim::closest_on_triangle(s.x[p], s.x[q.p[0]], s.x[q.p[1]], s.x[q.p[2]], w3),
                                 sim::closest_on_triangle(s.x[p], s.x[q.p[0]], s.x[q.p[2]], s.x[q.p[3]], w3));
      const double rc = w.particle_radius()[p] + sc->contact.margin;
      if (d2 < rc * rc) ++brute;
    }
  }
  EXPECT_EQ(static_cast<size_t>(st.tissue), brute);
  // Fixed order: a second evaluation gives the same list, bit for bit.
  sim::ForceTerms t2;
  tc.terms(*sc, w.state(), w.particle_radius(), w.particle_limb(), t2, nullptr);
  ASSERT_EQ(t2.stencils.size(), t.stencils.size());
  for (size_t k = 0; k < t.stencils.size(); ++k) {
    EXPECT_EQ(t.stencils[k].p, t2.stencils[k].p);
    EXPECT_EQ(t.stencils[k].phi, t2.stencils[k].phi);
  }
}

TEST(TissueShape, DefaultLimbsStayRoundForTenSecondsAtRest) {
  auto sc = default_scene();
  sim::World w(sc);
  std::vector<std::vector<sim::LayerShape>> rest;
  for (const auto& lay : w.limbs()) rest.push_back(sim::layer_shapes(w.state(), lay));
  const double e0 = w.mechanical_energy();
  const sim::InputFrame none;
  double min_ratio = 1e9, max_growth = -1e9, min_corner = 180;
  int inverted = 0;
  sim::SurfaceGaps gaps{1e9, 1e9};
  for (int k = 1; k <= 10000; ++k) {
    const sim::StepResult r = w.step(none);
    ASSERT_TRUE(r.stable) << "step " << k << ": " << r.stability.reason;
    if (k % 500) continue;
    for (size_t l = 0; l < w.limbs().size(); ++l) {
      const auto sh = sim::layer_shapes(w.state(), w.limbs()[l]);
      for (size_t i = 0; i < sh.size(); ++i) min_ratio = std::min(min_ratio, sh[i].area / rest[l][i].area);
    }
    const sim::QuadShape q = sim::quad_shape(w.state(), w.limbs());
    min_corner = std::min(min_corner, q.min_corner_deg);
    inverted = std::max(inverted, q.inverted);
    max_growth = std::max(max_growth, (w.mechanical_energy() - e0) / w.energy_scale());
    const sim::SurfaceGaps g = sim::surface_gaps(w.state(), w.particle_limb());
    gaps.same_limb = std::min(gaps.same_limb, g.same_limb);
    gaps.other_limb = std::min(gaps.other_limb, g.other_limb);
  }
  std::printf("[shape] min lumen area %.3f of rest, min corner %.1f deg, inverted %d, energy growth %.4f mgL, "
              "gaps %.2f / %.2f mm\n", min_ratio, min_corner, inverted, max_growth, gaps.same_limb * 1e3,
              gaps.other_limb * 1e3);
  EXPECT_GE(min_ratio, 0.30);
  EXPECT_GE(min_corner, 30.0);
  EXPECT_EQ(inverted, 0);
  EXPECT_LE(max_growth, 0.01);
  const double rc = sc->limbs[0].particle_radius;
  EXPECT_GE(gaps.same_limb, rc);
  EXPECT_GE(gaps.other_limb, rc);
}

}  // namespace

// The demo's frame at 30 s (the limbs stay round in the expert session) is checked on the recorded
// expert session's checkpoint at 30 s: ExpertSession.DemoFrameAtThirtySecondsShowsTwoRoundLimbs in
// tests/replay/replay_test.cpp (the session recorded once for all suites; stepping 30 s again here
// cost half a CPU-minute per ctest run).
