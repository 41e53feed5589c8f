#include "sim/tube.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "sim/error.hpp"

namespace {

using sim::TriMesh;
using sim::TubeParams;
using sim::Vec3;

struct Topology {
  size_t edges = 0;
  size_t boundary_edges = 0;
  bool manifold = true;    // every edge in one or two triangles
  bool oriented = true;    // an interior edge is used once in each direction
  int boundary_loops = 0;  // closed chains of boundary edges
  long euler = 0;          // V - E + F
};

Topology topology(const TriMesh& m) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (const sim::Tri& t : m.triangles)
    for (int k = 0; k < 3; ++k) directed[{t[k], t[(k + 1) % 3]}]++;
  Topology r;
  std::map<uint32_t, std::vector<uint32_t>> next;  // boundary edges, a -> b
  std::set<std::pair<uint32_t, uint32_t>> undirected;
  for (const auto& [e, n] : directed) {
    const auto key = std::minmax(e.first, e.second);
    undirected.insert(key);
    if (n > 1) r.oriented = false;
    const auto back = directed.find({e.second, e.first});
    const int other = back == directed.end() ? 0 : back->second;
    if (n + other > 2) r.manifold = false;
    if (other == 0) {
      ++r.boundary_edges;
      next[e.first].push_back(e.second);
    }
  }
  r.edges = undirected.size();
  r.euler = static_cast<long>(m.vertices.size()) - static_cast<long>(r.edges) + static_cast<long>(m.triangles.size());
  // Walk the boundary: each vertex on a simple loop has exactly one outgoing boundary edge.
  std::set<uint32_t> seen;
  for (const auto& [start, outs] : next) {
    if (outs.size() != 1) r.manifold = false;
    if (seen.count(start)) continue;
    uint32_t v = start;
    size_t steps = 0;
    while (!seen.count(v) && next.count(v) && steps <= next.size()) {
      seen.insert(v);
      v = next[v][0];
      ++steps;
    }
    if (v == start) ++r.boundary_loops;
    else r.manifold = false;
  }
  return r;
}

Vec3 tri_normal(const TriMesh& m, const sim::Tri& t) {
  return cross(m.vertices[t[1]] - m.vertices[t[0]], m.vertices[t[2]] - m.vertices[t[0]]);
}

TubeParams irregular() {
  TubeParams p;
  p.irregularity = 0.6;
  p.radius_noise = 0.02;
  p.seed = 7;
  return p;
}

TEST(Tube, CountsOpenAndCapped) {
  TubeParams p;  // 48 around x 64 along
  const TriMesh m = sim::make_tube(p);
  EXPECT_EQ(m.vertices.size(), 48u * 65u);
  EXPECT_EQ(m.triangles.size(), 2u * 48u * 64u);  // 6144
  p.capped = true;
  const TriMesh c = sim::make_tube(p);
  EXPECT_EQ(c.vertices.size(), 48u * 65u + 2u);
  EXPECT_EQ(c.triangles.size(), 2u * 48u * 64u + 2u * 48u);
}

TEST(Tube, RegularGeometry) {
  TubeParams p;
  p.segments_around = 16;
  p.segments_along = 8;
  const TriMesh m = sim::make_tube(p);
  for (int i = 0; i <= 8; ++i)
    for (int k = 0; k < 16; ++k) {
      const Vec3& v = m.vertices[i * 16 + k];
      EXPECT_NEAR(std::sqrt(v.x * v.x + v.y * v.y), 0.015, 1e-15);
      EXPECT_NEAR(v.z, 0.12 * i / 8, 1e-15);
    }
  EXPECT_EQ(m.vertices[0].z, 0.0);
  EXPECT_EQ(m.vertices[8 * 16].z, 0.12);
}

TEST(Tube, NormalsPointOutward) {
  for (const TubeParams& base : {TubeParams{}, irregular()}) {
    for (bool capped : {false, true}) {
      TubeParams p = base;
      p.capped = capped;
      const TriMesh m = sim::make_tube(p);
      const uint32_t rings = static_cast<uint32_t>(p.segments_around * (p.segments_along + 1));
      size_t lateral = 0, caps = 0;
      for (const sim::Tri& t : m.triangles) {
        const Vec3 n = tri_normal(m, t);
        ASSERT_GT(norm(n), 0.0);
        if (t[0] >= rings) {  // cap fan: centre vertex first
          ++caps;
          const bool bottom = t[0] == rings;
          EXPECT_GT(bottom ? -n.z : n.z, 0.0);
          continue;
        }
        ++lateral;
        const Vec3 c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
        const Vec3 radial{c.x, c.y, 0};
        // Well away from zero: the face is within a few degrees of radial.
        EXPECT_GT(dot(normalized(n), normalized(radial)), 0.9);
      }
      EXPECT_EQ(lateral, 2u * 48u * 64u);
      EXPECT_EQ(caps, capped ? 96u : 0u);
    }
  }
}

TEST(Tube, TopologyOpenHasTwoBoundaryLoops) {
  for (const TubeParams& p : {TubeParams{}, irregular()}) {
    const Topology t = topology(sim::make_tube(p));
    EXPECT_TRUE(t.manifold);
    EXPECT_TRUE(t.oriented);
    EXPECT_EQ(t.boundary_loops, 2);
    EXPECT_EQ(t.boundary_edges, 2u * 48u);
    EXPECT_EQ(t.euler, 0);
  }
}

TEST(Tube, TopologyCappedIsClosedSphere) {
  for (TubeParams p : {TubeParams{}, irregular()}) {
    p.capped = true;
    const Topology t = topology(sim::make_tube(p));
    EXPECT_TRUE(t.manifold);
    EXPECT_TRUE(t.oriented);
    EXPECT_EQ(t.boundary_loops, 0);
    EXPECT_EQ(t.boundary_edges, 0u);
    EXPECT_EQ(t.euler, 2);
  }
}

TEST(Tube, IrregularRingsJitteredButOrdered) {
  const TubeParams p = irregular();
  const TriMesh m = sim::make_tube(p);
  const int n = p.segments_around, rings = p.segments_along + 1;
  const double dz = p.length / p.segments_along, cell = 2 * M_PI / n;
  EXPECT_EQ(m.vertices[0].z, 0.0);
  EXPECT_EQ(m.vertices[(rings - 1) * n].z, p.length);
  double max_shift = 0, max_noise = 0, max_twist = 0;
  for (int i = 0; i < rings; ++i) {
    const double z = m.vertices[i * n].z;
    // Angular offset of the ring, in cells: within half a cell times the irregularity.
    const double twist = std::atan2(m.vertices[i * n].y, m.vertices[i * n].x) / cell;
    EXPECT_LE(std::fabs(twist), 0.5 * p.irregularity + 1e-9);
    max_twist = std::max(max_twist, std::fabs(twist));
    for (int k = 0; k < n; ++k) {
      const Vec3& v = m.vertices[i * n + k];
      EXPECT_EQ(v.z, z);  // a ring stays planar
      const double r = std::sqrt(v.x * v.x + v.y * v.y);
      max_noise = std::max(max_noise, std::fabs(r / 0.015 - 1));
    }
    if (i > 0) {
      EXPECT_GT(z, m.vertices[(i - 1) * n].z);
    }
    const double shift = std::fabs(z - i * dz);
    EXPECT_LE(shift, 0.5 * p.irregularity * dz * (1 + 1e-12));
    max_shift = std::max(max_shift, shift);
  }
  // The jitter is really there (rings do not line up with regular layers) and the noise is bounded.
  EXPECT_GT(max_shift, 0.1 * dz);
  EXPECT_GT(max_twist, 0.1);
  EXPECT_LE(max_noise, p.radius_noise * (1 + 1e-12));
  EXPECT_GT(max_noise, 0.25 * p.radius_noise);
}

TEST(Tube, DeterministicPerSeed) {
  const TriMesh a = sim::make_tube(irregular());
  const TriMesh b = sim::make_tube(irregular());
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]);
  TubeParams q = irregular();
  q.seed = 8;
  const TriMesh c = sim::make_tube(q);
  size_t differ = 0;
  for (size_t i = 0; i < a.vertices.size(); ++i) differ += !(a.vertices[i] == c.vertices[i]);
  EXPECT_GT(differ, a.vertices.size() / 2);
}

TEST(Tube, RejectsBadParameters) {
  auto bad = [](auto edit) {
    TubeParams p;
    edit(p);
    EXPECT_THROW(sim::make_tube(p), sim::InputError);
  };
  bad([](TubeParams& p) { p.segments_around = 2; });
  bad([](TubeParams& p) { p.segments_along = 0; });
  bad([](TubeParams& p) { p.length = 0; });
  bad([](TubeParams& p) { p.diameter = -1; });
  bad([](TubeParams& p) { p.irregularity = 1.5; });
  bad([](TubeParams& p) { p.radius_noise = 0.6; });
  bad([](TubeParams& p) { p.length = std::nan(""); });
}

}  // namespace
