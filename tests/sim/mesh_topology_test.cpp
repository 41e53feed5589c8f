#include "sim/mesh_topology.hpp"

#include <gtest/gtest.h>

#include "sim/detmath.hpp"
#include "sim/tube.hpp"

namespace {

using sim::Vec3;

sim::TubeParams small_tube(bool capped) {
  sim::TubeParams p;
  p.segments_around = 12;
  p.segments_along = 5;
  p.capped = capped;
  return p;
}

// Torus: n x m grid wrapped both ways.
sim::TriMesh torus(int n, int m) {
  sim::TriMesh t;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) {
      double si, ci, sk, ck;
      sim::det::sincos_turn(i, n, &si, &ci);
      sim::det::sincos_turn(k, m, &sk, &ck);
      t.vertices.push_back({(2 + ck) * ci, (2 + ck) * si, sk});
    }
  auto id = [&](int i, int k) { return static_cast<uint32_t>(((i % n) * m) + (k % m)); };
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) {
      t.triangles.push_back({id(i, k), id(i + 1, k), id(i + 1, k + 1)});
      t.triangles.push_back({id(i, k), id(i + 1, k + 1), id(i, k + 1)});
    }
  return t;
}

TEST(MeshTopology, OpenTubeIsAnAnnulus) {
  const sim::TriMesh m = sim::make_tube(small_tube(false));
  const sim::MeshTopology t = sim::analyze_topology(m);
  EXPECT_EQ(t.vertices, 12u * 6u);
  EXPECT_EQ(t.faces, 2u * 12u * 5u);
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.boundary_loops, 2u);
  EXPECT_EQ(t.boundary_edges, 24u);
  EXPECT_EQ(t.components, 1u);
  EXPECT_TRUE(t.manifold());
  EXPECT_TRUE(t.consistently_oriented());
  EXPECT_TRUE(t.orientable);
  EXPECT_EQ(t.genus(), 0);
}

TEST(MeshTopology, CappedTubeIsASphere) {
  const sim::MeshTopology t = sim::analyze_topology(sim::make_tube(small_tube(true)));
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_TRUE(t.manifold());
  EXPECT_TRUE(t.consistently_oriented());
  EXPECT_EQ(t.genus(), 0);
}

TEST(MeshTopology, TorusHasGenusOne) {
  const sim::MeshTopology t = sim::analyze_topology(torus(8, 6));
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_TRUE(t.consistently_oriented());
  EXPECT_EQ(t.genus(), 1);
}

TEST(MeshTopology, MoebiusStripIsNotOrientable) {
  // A strip of n quads whose ends are glued with a half twist.
  const int n = 6;
  sim::TriMesh m;
  for (int i = 0; i < n; ++i) {
    m.vertices.push_back({static_cast<double>(i), 0, 0});
    m.vertices.push_back({static_cast<double>(i), 1, 0});
  }
  auto lo = [](int i) { return static_cast<uint32_t>(2 * i); };
  auto hi = [](int i) { return static_cast<uint32_t>(2 * i + 1); };
  for (int i = 0; i + 1 < n; ++i) {
    m.triangles.push_back({lo(i), lo(i + 1), hi(i + 1)});
    m.triangles.push_back({lo(i), hi(i + 1), hi(i)});
  }
  // Last quad joins (n-1) to 0 twisted: lo(n-1) meets hi(0), hi(n-1) meets lo(0).
  m.triangles.push_back({lo(n - 1), hi(0), lo(0)});
  m.triangles.push_back({lo(n - 1), lo(0), hi(n - 1)});
  const sim::MeshTopology t = sim::analyze_topology(m);
  EXPECT_TRUE(t.edge_manifold());
  EXPECT_FALSE(t.orientable);
  EXPECT_GT(t.misoriented_edges, 0u);
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.boundary_loops, 1u);  // the Moebius strip has a single boundary circle
}

TEST(MeshTopology, NonManifoldEdgeVertexAndFlippedTriangle) {
  sim::TriMesh fin;  // three triangles on edge (0, 1)
  fin.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  fin.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const sim::MeshTopology a = sim::analyze_topology(fin);
  EXPECT_EQ(a.nonmanifold_edges, 1u);
  EXPECT_FALSE(a.edge_manifold());
  EXPECT_FALSE(a.orientable);

  sim::TriMesh bowtie;  // two triangles sharing vertex 0 only
  bowtie.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  bowtie.triangles = {{0, 1, 2}, {0, 3, 4}};
  const sim::MeshTopology b = sim::analyze_topology(bowtie);
  EXPECT_TRUE(b.edge_manifold());
  EXPECT_EQ(b.nonmanifold_vertices, 1u);
  EXPECT_EQ(b.components, 1u);
  EXPECT_EQ(b.boundary_loops, 1u);  // the boundary-edge graph is connected through the pinch
  EXPECT_EQ(b.euler, 1);

  sim::TriMesh flipped;  // two triangles on one edge, the second one reversed
  flipped.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  flipped.triangles = {{0, 1, 2}, {1, 2, 3}};
  const sim::MeshTopology c = sim::analyze_topology(flipped);
  EXPECT_EQ(c.misoriented_edges, 1u);
  EXPECT_FALSE(c.consistently_oriented());
  EXPECT_TRUE(c.orientable);  // flipping one triangle fixes it

  sim::TriMesh loose = flipped;
  loose.vertices.push_back({5, 5, 5});
  loose.triangles.push_back({0, 0, 1});
  const sim::MeshTopology d = sim::analyze_topology(loose);
  EXPECT_EQ(d.unreferenced_vertices, 1u);
  EXPECT_EQ(d.degenerate_triangles, 1u);
  EXPECT_FALSE(d.edge_manifold());
}

TEST(MeshTopology, WeldJoinsTwoHalvesOfATube) {
  // A tube cut open along one generator into a sheet with duplicated seam vertices.
  const int n = 10, m = 4;
  sim::TriMesh sheet;
  for (int i = 0; i <= m; ++i)
    for (int k = 0; k <= n; ++k) {
      double sn, cs;
      sim::det::sincos_turn(k % n, n, &sn, &cs);
      // Seam copies (k = n) land 1e-13 m from k = 0: welded at 1e-9, kept apart at 1e-15.
      sheet.vertices.push_back({cs + (k == n ? 1e-13 : 0), sn, static_cast<double>(i)});
    }
  auto id = [&](int i, int k) { return static_cast<uint32_t>(i * (n + 1) + k); };
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < n; ++k) {
      sheet.triangles.push_back({id(i, k), id(i, k + 1), id(i + 1, k + 1)});
      sheet.triangles.push_back({id(i, k), id(i + 1, k + 1), id(i + 1, k)});
    }
  const sim::MeshTopology open = sim::analyze_topology(sheet);
  EXPECT_EQ(open.euler, 1);
  EXPECT_EQ(open.boundary_loops, 1u);
  const sim::MeshTopology apart = sim::analyze_topology(sim::weld_vertices(sheet, 1e-15));
  EXPECT_EQ(apart.euler, 1);
  const sim::MeshTopology welded = sim::analyze_topology(sim::weld_vertices(sheet, 1e-9));
  EXPECT_EQ(welded.euler, 0);
  EXPECT_EQ(welded.boundary_loops, 2u);
  EXPECT_EQ(welded.unreferenced_vertices, static_cast<size_t>(m + 1));
  EXPECT_TRUE(welded.manifold());
  EXPECT_TRUE(welded.consistently_oriented());

  const std::vector<uint32_t> map = sim::weld_map(sheet.vertices, 1e-9);
  for (int i = 0; i <= m; ++i) EXPECT_EQ(map[id(i, n)], id(i, 0));  // smallest index represents

  const sim::TriMesh two = sim::concatenate({&sheet, &sheet});
  EXPECT_EQ(two.vertices.size(), 2 * sheet.vertices.size());
  EXPECT_EQ(sim::analyze_topology(two).components, 2u);
}

}  // namespace
