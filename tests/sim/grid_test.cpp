// Grid-linked particles construction (paper 3.1-3.2): counts, ownership, quads, orientation.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "sim/detmath.hpp"
#include "sim/grid.hpp"

namespace {

// Only the bounding box of the mesh matters for the grid: a box of the tube's extent.
sim::TriMesh box_mesh(double r, double len) {
  sim::TriMesh m;
  for (double x : {-r, r})
    for (double y : {-r, r})
      for (double z : {0.0, len}) m.vertices.push_back({x, y, z});
  m.triangles.push_back({0, 1, 2});
  return m;
}

sim::LimbSpec spec(int L, int C, int K) {
  sim::LimbSpec s;
  s.name = "t";
  s.construction = sim::GridConstruction::Straight;  // the paper's bounding-box construction (3.2.1)
  s.layers = L;
  s.per_layer = C;
  s.rings = K;
  s.mass = 0.01;
  s.stretch = {10, 0.01};
  s.bend = {2, 0.001};
  s.pinned_layers = {L - 1};
  return s;
}

struct Case {
  int L, C, K;
};

class GridCounts : public testing::TestWithParam<Case> {};

TEST_P(GridCounts, LinksQuadsAndSharing) {
  const auto [L, C, K] = GetParam();
  sim::State s;
  sim::LimbSpec sp = spec(L, C, K);
  sp.position = {0.01, -0.02, 0.03};
  sp.orientation = sim::qnormalized({0.9, 0.1, -0.3, 0.2});
  const sim::LimbLayout lay = sim::build_limb(sp, box_mesh(0.015, 0.12), 0, s);
  ASSERT_EQ(s.x.size(), static_cast<size_t>(L * C));

  // Counts against the closed forms, and by kind and ring.
  std::map<std::pair<int, int>, int> by_kind_ring;
  for (const sim::Link& l : s.links) ++by_kind_ring[{static_cast<int>(l.kind), l.ring}];
  int in_layer = 0, cross = 0;
  for (auto [k, n] : by_kind_ring) (k.first == 0 ? in_layer : cross) += n;
  EXPECT_EQ(static_cast<uint32_t>(in_layer), sim::expected_in_layer_links(L, C, K));
  EXPECT_EQ(static_cast<uint32_t>(cross), sim::expected_cross_layer_links(L, C, K));
  for (int r = 1; r <= K; ++r) {
    EXPECT_EQ(by_kind_ring[std::make_pair(1, r)], C * (L - r)) << "cross-layer ring " << r;
    const int per_layer = 2 * r < C ? C : (2 * r == C ? C / 2 : 0);
    EXPECT_EQ(by_kind_ring[std::make_pair(0, r)], L * per_layer) << "in-layer ring " << r;
  }
  // No link built twice; each owned by its smaller-index particle within the layer ordering.
  std::set<std::pair<uint32_t, uint32_t>> seen;
  for (const sim::Link& l : s.links) {
    EXPECT_TRUE(seen.insert({std::min(l.a, l.b), std::max(l.a, l.b)}).second) << l.a << "-" << l.b;
    EXPECT_GT(l.rest, 0);
    EXPECT_EQ(l.stiffness, l.ring == 1 ? 10.0 : 2.0);
  }

  // Quads: (L-1) C, each particle of an inner layer shared by exactly four, end layers by two.
  EXPECT_EQ(s.quads.size(), static_cast<size_t>((L - 1) * C));
  const auto pq = sim::particle_quads(s);
  for (int i = 0; i < L; ++i)
    for (int j = 0; j < C; ++j) EXPECT_EQ(pq[lay.particle(i, j)].size(), (i == 0 || i == L - 1) ? 2u : 4u);

  // Every quad normal points out of the tube (away from the axis).
  for (const sim::Quad& q : s.quads) {
    const sim::Vec3 c = (s.x[q.p[0]] + s.x[q.p[1]] + s.x[q.p[2]] + s.x[q.p[3]]) * 0.25;
    const sim::Vec3 radial = c - lay.origin - lay.axis * sim::dot(c - lay.origin, lay.axis);
    EXPECT_GT(sim::dot(sim::quad_normal(s, q), radial), 0);
  }
  // Particle j = 0 at the bottom, j increasing counter-clockwise about the axis.
  const sim::Vec3 d0 = s.x[lay.particle(0, 0)] - lay.origin, d1 = s.x[lay.particle(0, 1)] - lay.origin;
  EXPECT_NEAR(sim::dot(sim::normalized(d0), lay.bottom), 1.0, 1e-12);
  EXPECT_GT(sim::dot(sim::cross(d0, d1), lay.axis), 0);
  // Pinned last layer.
  for (int j = 0; j < C; ++j) {
    EXPECT_EQ(s.inv_mass[lay.particle(L - 1, j)], 0.0);
    EXPECT_GT(s.inv_mass[lay.particle(0, j)], 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, GridCounts,
                         testing::Values(Case{20, 20, 2}, Case{11, 10, 2}, Case{7, 9, 3}, Case{5, 7, 1},
                                         Case{35, 35, 2}, Case{6, 6, 3}, Case{4, 5, 2}));

TEST(Grid, RadiusAndLayersFollowTheBoundingBox) {
  sim::State s;
  const sim::LimbLayout lay = sim::build_limb(spec(20, 20, 2), box_mesh(0.015, 0.12), 0, s);
  EXPECT_DOUBLE_EQ(lay.radius, 0.015);
  EXPECT_NEAR(lay.layer_spacing, 0.12 / 19, 1e-15);
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      const sim::Vec3 p = s.x[lay.particle(i, j)];
      EXPECT_NEAR(std::sqrt(p.x * p.x + p.y * p.y), 0.015, 1e-15);
      EXPECT_NEAR(p.z, i * 0.12 / 19, 1e-15);
    }
}

}  // namespace
