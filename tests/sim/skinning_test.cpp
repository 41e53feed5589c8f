#include "sim/skinning.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/grid.hpp"
#include "sim/mesh_io.hpp"
#include "sim/tube.hpp"

namespace {

using sim::Vec3;

// Reproducing the rest mesh: (u, v, h) are solved in double precision on flat triangles, so the
// only error is rounding, ~1e-17 m on 0.1 m coordinates.
constexpr double kRestTol = 1e-12;

struct Limb {
  sim::State s;
  sim::LimbLayout lay;
  sim::TriMesh world;  // rest mesh in the world frame
  sim::LimbSpec spec;
};

Limb make_limb(const sim::TubeParams& tp, const sim::Quat& q, const Vec3& position, int L = 20, int C = 20) {
  Limb l;
  l.spec.name = "a";
  l.spec.layers = L;
  l.spec.per_layer = C;
  l.spec.rings = 2;
  l.spec.orientation = q;
  l.spec.position = position;
  l.spec.stretch = {100, 0.1};
  l.spec.bend = {10, 0.01};
  // The paper's straight construction: the bounds below are stated against its particle circle
  // (tests/sim/limb_geometry_test.cpp skins the medial-axis grid).
  l.spec.construction = sim::GridConstruction::Straight;
  const sim::TriMesh local = sim::make_tube(tp);
  l.lay = sim::build_limb(l.spec, local, 0, l.s);
  l.world = local;
  for (Vec3& v : l.world.vertices) v = position + sim::rotate(q, v);
  return l;
}

sim::Quat tilted() {
  // 40 degrees about a skew axis, written out (no libm in the numbers that matter).
  return sim::qnormalized({0.9396926207859084, 0.2, -0.15, 0.2});
}

sim::TubeParams irregular() {
  sim::TubeParams p;
  p.irregularity = 0.6;
  p.radius_noise = 0.02;
  p.seed = 11;
  return p;
}

double max_deviation(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, norm(a[i] - b[i]));
  return d;
}

void expect_valid_bindings(const Limb& l, const sim::SkinnedMesh& sk) {
  ASSERT_EQ(sk.bindings.size(), l.world.vertices.size());
  EXPECT_EQ(sk.triangles, l.world.triangles);
  for (const sim::Binding& b : sk.bindings) {
    EXPECT_EQ(b.kind, sim::BindKind::Quad);
    ASSERT_GE(b.element, l.lay.first_quad);
    ASSERT_LT(b.element, l.lay.first_quad + l.lay.quad_count());
    EXPECT_TRUE(l.s.quads[b.element].alive());
    EXPECT_GE(b.u, 0.0);
    EXPECT_LE(b.u, 1.0);
    EXPECT_GE(b.v, 0.0);
    EXPECT_LE(b.v, 1.0);
    EXPECT_TRUE(std::isfinite(b.h));
  }
}

TEST(Skinning, Algorithm1ByHand) {
  // One non-planar quad p0..p3 = (p_ij, p_i,j+1, p_i+1,j+1, p_i+1,j).
  sim::State s;
  s.x = {{0, 0, 0}, {0, 1, 0}, {1, 1, 0.5}, {1, 0, 0}};
  sim::Quad q;
  q.p = {0, 1, 2, 3};
  s.quads.push_back(q);
  const Vec3 p0 = s.x[0], p1 = s.x[1], p2 = s.x[2], p3 = s.x[3];

  sim::Binding b;
  b.element = 0;
  b.u = 0.2;  // u + v <= 1: first triangle
  b.v = 0.3;
  b.h = 0.01;
  const Vec3 n1 = normalized(cross(p1 - p0, p3 - p0));  // (0, 0, -1): outward by the quad convention
  Vec3 want = p0 + 0.2 * (p3 - p0) + 0.3 * (p1 - p0) + 0.01 * n1;
  EXPECT_LE(norm(sim::skin_vertex(s, b) - want), 1e-15);

  b.u = 0.7;  // u + v > 1: second triangle
  b.v = 0.6;
  const Vec3 n2 = normalized(cross(p3 - p2, p1 - p2));
  want = p2 + 0.3 * (p1 - p2) + 0.4 * (p3 - p2) + 0.01 * n2;
  EXPECT_LE(norm(sim::skin_vertex(s, b) - want), 1e-15);
  EXPECT_LT(n2.z, 0.0);          // same side as n1
  EXPECT_GT(norm(n2 - n1), 0.1);  // and really the other triangle's normal

  // Corners: (0,0) -> p0, (0,1) -> p1, (1,1) -> p2, (1,0) -> p3 with h = 0.
  b.h = 0;
  const double uv[4][2] = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  for (int k = 0; k < 4; ++k) {
    b.u = uv[k][0];
    b.v = uv[k][1];
    EXPECT_LE(norm(sim::skin_vertex(s, b) - s.x[k]), 1e-15) << k;
  }
}

TEST(Skinning, CubeEndAveragesBothQuads) {
  sim::State s;
  for (int k = 0; k < 8; ++k) s.x.push_back({0.01 * k, 0.02 * (k % 3), 0.03 * (k / 4) + 0.001 * k * k});
  sim::Cube c;
  c.p = {0, 1, 2, 3, 4, 5, 6, 7};
  s.cubes.push_back(c);
  sim::Binding b;
  b.kind = sim::BindKind::CubeEnd;
  b.element = 0;
  b.h = 0.5;  // ignored for a cube end
  auto alg1 = [&](int o, double u, double v) {
    const Vec3 &p0 = s.x[o], &p1 = s.x[o + 1], &p2 = s.x[o + 2], &p3 = s.x[o + 3];
    return u + v <= 1 ? p0 + u * (p3 - p0) + v * (p1 - p0) : p2 + (1 - u) * (p1 - p2) + (1 - v) * (p3 - p2);
  };
  for (const auto& [u, v] : {std::pair{0.25, 0.5}, std::pair{0.9, 0.5}}) {
    b.u = u;
    b.v = v;
    const Vec3 want = 0.5 * (alg1(0, u, v) + alg1(4, u, v));
    EXPECT_LE(norm(sim::skin_vertex(s, b) - want), 1e-15);
  }
}

TEST(Skinning, RegularTubeReproducesRestMesh) {
  for (bool capped : {false, true}) {
    sim::TubeParams tp;
    tp.capped = capped;
    const Limb l = make_limb(tp, {}, {});
    const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
    expect_valid_bindings(l, sk);
    std::vector<Vec3> out;
    sim::skin(l.s, sk, out);
    EXPECT_LE(max_deviation(out, l.world.vertices), kRestTol) << "capped " << capped;
    // The offset really carries the shape: the tube's vertices sit up to r (1 - cos(pi/C)) off the
    // flat quads (0.18 mm here), the cap centres a full radius inside.
    double max_h = 0;
    for (const sim::Binding& b : sk.bindings) max_h = std::max(max_h, std::fabs(b.h));
    EXPECT_GT(max_h, capped ? 0.014 : 1.5e-4);
  }
}

TEST(Skinning, RotatedPlacementReproducesRestMesh) {
  const Limb l = make_limb(sim::TubeParams{}, tilted(), {0.03, -0.02, 0.05}, 12, 16);
  const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
  expect_valid_bindings(l, sk);
  std::vector<Vec3> out;
  sim::skin(l.s, sk, out);
  EXPECT_LE(max_deviation(out, l.world.vertices), kRestTol);
}

TEST(Skinning, IrregularTube) {
  const Limb l = make_limb(irregular(), tilted(), {0.01, 0.02, -0.03});
  const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
  expect_valid_bindings(l, sk);
  std::vector<Vec3> out;
  sim::skin(l.s, sk, out);
  // A vertex inside the particle circle projects into some quad and is reproduced to rounding.
  // One that bulges past it by e = rho - r may fall in the wedge outside a convex quad edge that
  // no (u, v) in [0, 1]^2 reaches: the best clamped binding then misses by at most e sin(pi / C).
  const double sin_half = std::sin(M_PI / l.lay.per_layer);
  size_t outside = 0, missed = 0;
  double worst = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    const Vec3 d = l.world.vertices[i] - l.lay.origin;
    const Vec3 radial = d - dot(d, l.lay.axis) * l.lay.axis;
    const double e = std::max(0.0, norm(radial) - l.lay.radius);
    const double dev = norm(out[i] - l.world.vertices[i]);
    outside += e > 0;
    missed += dev > kRestTol;
    EXPECT_LE(dev, kRestTol + e * sin_half * (1 + 1e-9)) << "vertex " << i;
    worst = std::max(worst, dev);
  }
  // With 2 % radial noise the bulges stay under 2 % of the radius: 0.3 mm, so misses under 47 um.
  EXPECT_LE(worst, 0.02 * 0.015 * sin_half);
  EXPECT_LT(missed, out.size() / 10);
  EXPECT_GE(outside, missed);
  RecordProperty("vertices_outside_circle", static_cast<int>(outside));
  RecordProperty("vertices_missed", static_cast<int>(missed));
  RecordProperty("worst_deviation_nm", static_cast<int>(worst * 1e9));
}

TEST(Skinning, ShippedMeshes) {
  for (const char* name : {"limb_a.obj", "limb_b.obj", "tube_regular.obj"}) {
    const sim::TriMesh local = sim::load_mesh(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/meshes/" + name, 1e-3);
    ASSERT_EQ(local.vertices.size(), 3120u) << name;
    ASSERT_EQ(local.triangles.size(), 6144u) << name;
    Limb l;
    l.spec.layers = 20;
    l.spec.per_layer = 20;
    l.spec.orientation = tilted();
    l.spec.position = {0.02, -0.01, 0.04};
    l.spec.construction = sim::GridConstruction::Straight;  // bounds against the particle circle
    l.lay = sim::build_limb(l.spec, local, 0, l.s);
    l.world = local;
    for (Vec3& v : l.world.vertices) v = l.spec.position + sim::rotate(l.spec.orientation, v);
    const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
    expect_valid_bindings(l, sk);
    std::vector<Vec3> out;
    sim::skin(l.s, sk, out);
    const double sin_half = std::sin(M_PI / 20);
    size_t missed = 0;
    for (size_t i = 0; i < out.size(); ++i) {
      const Vec3 d = l.world.vertices[i] - l.lay.origin;
      const double e = std::max(0.0, norm(d - dot(d, l.lay.axis) * l.lay.axis) - l.lay.radius);
      const double dev = norm(out[i] - l.world.vertices[i]);
      missed += dev > kRestTol;
      EXPECT_LE(dev, kRestTol + e * sin_half * (1 + 1e-9)) << name << " vertex " << i;
    }
    EXPECT_LE(missed, out.size() / 100) << name;
  }
}

TEST(Skinning, IrregularTubeWithoutNoiseInsideCircle) {
  // Jitter only, scaled into the particle circle: everything projects into a quad.
  sim::TubeParams tp = irregular();
  tp.radius_noise = 0;
  Limb l = make_limb(tp, tilted(), {});
  sim::TriMesh shrunk = l.world;
  for (Vec3& v : shrunk.vertices) {
    const Vec3 d = v - l.lay.origin;
    const Vec3 a = dot(d, l.lay.axis) * l.lay.axis;
    v = l.lay.origin + a + 0.999 * (d - a);
  }
  const sim::SkinnedMesh sk = sim::bind_mesh(shrunk, l.s, l.lay);
  std::vector<Vec3> out;
  sim::skin(l.s, sk, out);
  EXPECT_LE(max_deviation(out, shrunk.vertices), kRestTol);
}

TEST(Skinning, VertexInTheWedgeOutsideAnEdge) {
  // Vertices 5 % outside the particle circle, exactly at the particles' angles: each lies in the
  // wedge outside a convex edge, where no (u, v) in [0, 1]^2 reaches. The best clamped binding
  // sits on the edge with h = e cos(pi / C) and misses by e sin(pi / C), e = 0.05 r.
  Limb l = make_limb(sim::TubeParams{}, {}, {}, 10, 20);
  const double r = l.lay.radius, z = 2.5 * l.lay.layer_spacing;
  sim::TriMesh m;
  for (int j = 0; j < 20; ++j) {
    const Vec3 p = l.s.x[l.lay.particle(0, j)];
    m.vertices.push_back({1.05 * p.x, 1.05 * p.y, z});
  }
  const sim::SkinnedMesh sk = sim::bind_mesh(m, l.s, l.lay);
  std::vector<Vec3> out;
  sim::skin(l.s, sk, out);
  const double e = 0.05 * r, c = std::cos(M_PI / 20), sn = std::sin(M_PI / 20);
  for (int j = 0; j < 20; ++j) {
    const sim::Binding& b = sk.bindings[j];
    EXPECT_NEAR(norm(out[j] - m.vertices[j]), e * sn, 1e-12) << j;
    EXPECT_NEAR(b.h, e * c, 1e-12) << j;
    EXPECT_NEAR(b.u, 0.5, 1e-12) << j;  // halfway between layers 2 and 3
    EXPECT_TRUE(b.v == 0.0 || b.v == 1.0) << j;  // on the quad's edge at angle j
  }
}

TEST(Skinning, BindIsDeterministic) {
  const Limb l = make_limb(irregular(), tilted(), {});
  const sim::SkinnedMesh a = sim::bind_mesh(l.world, l.s, l.lay);
  const sim::SkinnedMesh b = sim::bind_mesh(l.world, l.s, l.lay);
  ASSERT_EQ(a.bindings.size(), b.bindings.size());
  for (size_t i = 0; i < a.bindings.size(); ++i) {
    EXPECT_EQ(a.bindings[i].element, b.bindings[i].element);
    EXPECT_EQ(a.bindings[i].u, b.bindings[i].u);
    EXPECT_EQ(a.bindings[i].v, b.bindings[i].v);
    EXPECT_EQ(a.bindings[i].h, b.bindings[i].h);
  }
}

TEST(Skinning, FollowsRigidMotion) {
  Limb l = make_limb(irregular(), tilted(), {0.01, 0, 0});
  const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
  std::vector<Vec3> rest, moved;
  sim::skin(l.s, sk, rest);

  const Vec3 t{0.0123, -0.0456, 0.0789};
  sim::State s = l.s;
  for (Vec3& x : s.x) x += t;
  sim::skin(s, sk, moved);
  double dev = 0;
  for (size_t i = 0; i < rest.size(); ++i) dev = std::max(dev, norm(moved[i] - (rest[i] + t)));
  EXPECT_LE(dev, 1e-12);

  // A rotation about the origin turns the offsets with the quads.
  const sim::Quat q = sim::qnormalized({0.8, -0.3, 0.4, 0.1});
  s = l.s;
  for (Vec3& x : s.x) x = sim::rotate(q, x);
  sim::skin(s, sk, moved);
  dev = 0;
  for (size_t i = 0; i < rest.size(); ++i) dev = std::max(dev, norm(moved[i] - sim::rotate(q, rest[i])));
  EXPECT_LE(dev, 1e-12);
}

TEST(Skinning, FollowsDeformation) {
  // Stretching the particles along the axis stretches the mesh with them (offsets are radial).
  sim::TubeParams tp;
  Limb l = make_limb(tp, {}, {});
  const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
  for (Vec3& x : l.s.x) x.z *= 1.5;
  std::vector<Vec3> out;
  sim::skin(l.s, sk, out);
  double dev = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    Vec3 want = l.world.vertices[i];
    want.z *= 1.5;
    dev = std::max(dev, norm(out[i] - want));
  }
  EXPECT_LE(dev, 1e-12);
}

TEST(Skinning, VertexBeyondTheEndsFallsBackToNearestQuad) {
  Limb l = make_limb(sim::TubeParams{}, {}, {}, 6, 8);
  sim::TriMesh m;
  const Vec3 p00 = l.s.x[l.lay.particle(0, 0)];
  const Vec3 plast = l.s.x[l.lay.particle(5, 2)];
  m.vertices = {p00 - Vec3{0, 0, 0.005}, plast + Vec3{0, 0, 0.004}};
  const sim::SkinnedMesh sk = sim::bind_mesh(m, l.s, l.lay);
  std::vector<Vec3> out;
  sim::skin(l.s, sk, out);
  // Clamped onto the end ring: the vertex lands on the nearest particle, 5 and 4 mm short.
  EXPECT_LE(norm(out[0] - p00), 1e-12);
  EXPECT_LE(norm(out[1] - plast), 1e-12);
  for (const sim::Binding& b : sk.bindings) {
    EXPECT_GE(b.u, 0.0);
    EXPECT_LE(b.u, 1.0);
    EXPECT_GE(b.v, 0.0);
    EXPECT_LE(b.v, 1.0);
  }
  EXPECT_EQ(sk.bindings[0].u, 0.0);
  EXPECT_EQ(sk.bindings[1].u, 1.0);
}

TEST(Skinning, DeadQuadsAreNotCandidates) {
  Limb l = make_limb(sim::TubeParams{}, {}, {}, 10, 12);
  for (uint32_t k = 0; k < l.lay.quad_count(); k += 2) l.s.quads[l.lay.first_quad + k].flags = 0;
  const sim::SkinnedMesh sk = sim::bind_mesh(l.world, l.s, l.lay);
  for (const sim::Binding& b : sk.bindings) EXPECT_TRUE(l.s.quads[b.element].alive());
}

}  // namespace
