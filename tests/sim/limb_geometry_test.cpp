// Real limb geometry (issue 17): medial-axis grids on bent, elliptic and lobed tubes, skinning on
// them, and split/join on such limbs, next to the paper's straight-axis construction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "sim/grid.hpp"
#include "sim/medial_axis.hpp"
#include "sim/mesh_topology.hpp"
#include "sim/skinning.hpp"
#include "sim/split_join.hpp"
#include "sim/tube.hpp"

namespace {

using sim::Vec3;

struct Shape {
  const char* name;
  sim::TubeParams tube;
};

std::vector<Shape> shapes() {
  std::vector<Shape> v;
  sim::TubeParams arc;
  arc.bend = sim::TubeParams::Bend::Arc;
  arc.bend_offset = 0.012;
  v.push_back({"arc 12 mm", arc});
  sim::TubeParams s;
  s.bend = sim::TubeParams::Bend::S;
  s.bend_offset = 0.014;
  s.irregularity = 0.6;
  s.radius_noise = 0.02;
  s.seed = 7;
  v.push_back({"S 14 mm, irregular", s});
  sim::TubeParams e;
  e.section = sim::TubeParams::Section::Ellipse;
  e.aspect = 0.7;
  v.push_back({"ellipse 0.7", e});
  sim::TubeParams l;
  l.section = sim::TubeParams::Section::Lobed;
  l.lobes = 3;
  l.lobe_depth = 0.12;
  v.push_back({"lobed 3 x 12 %", l});
  sim::TubeParams all;
  all.bend = sim::TubeParams::Bend::Arc;
  all.bend_offset = -0.015;
  all.section = sim::TubeParams::Section::Ellipse;
  all.aspect = 0.8;
  all.capped_far = true;
  v.push_back({"arc -15 mm, ellipse 0.8, capped far end", all});
  return v;
}

sim::LimbSpec spec(sim::GridConstruction c, int L = 20, int C = 20) {
  sim::LimbSpec l;
  l.name = "a";
  l.layers = L;
  l.per_layer = C;
  l.rings = 2;
  l.construction = c;
  l.position = {0.01, -0.02, 0.03};
  l.orientation = sim::qnormalized({0.9396926207859084, 0.2, -0.15, 0.2});
  l.stretch = {10, 0.01};
  l.bend = {2, 0.002};
  return l;
}

struct Built {
  sim::State s;
  sim::LimbLayout lay;
  sim::TriMesh world;
};

Built build(const sim::LimbSpec& sp, const sim::TriMesh& local) {
  Built b;
  b.lay = sim::build_limb(sp, local, 0, b.s);
  b.world = local;
  for (Vec3& v : b.world.vertices) v = sp.position + sim::rotate(sp.orientation, v);
  return b;
}

double skin_error_mm(const Built& b) {
  const sim::SkinnedMesh m = sim::bind_mesh(b.world, b.s, b.lay);
  std::vector<Vec3> out;
  sim::skin(b.s, m, out);
  double e = 0;
  size_t worst = 0;
  for (size_t i = 0; i < out.size(); ++i)
    if (norm(out[i] - b.world.vertices[i]) > e) {
      e = norm(out[i] - b.world.vertices[i]);
      worst = i;
    }
  if (e > 1e-4) {
    const sim::Binding& w = m.bindings[worst];
    std::printf("[ worst    ] vertex %zu of %zu: quad %u (row %u) u %.3f v %.3f h %.3f mm, error %.3f mm\n", worst,
                out.size(), w.element, (w.element - b.lay.first_quad) / b.lay.per_layer, w.u, w.v, w.h * 1e3, e * 1e3);
  }
  return 1e3 * e;
}

// Every particle within 1 mm of the mesh surface, skinning at rest within 0.1 mm; the straight-axis
// construction's fit printed beside (it is what the paper builds, and it misses bent and non-round
// limbs by millimetres).
TEST(LimbGeometry, MedialAxisGridFitsBentEllipticAndLobedTubes) {
  for (const Shape& sh : shapes()) {
    const sim::TriMesh local = sim::make_tube(sh.tube);
    const Built med = build(spec(sim::GridConstruction::MedialAxis), local);
    const Built str = build(spec(sim::GridConstruction::Straight), local);
    const sim::GridFit fm = sim::grid_fit(med.s, med.lay, med.world);
    const sim::GridFit fs = sim::grid_fit(str.s, str.lay, str.world);
    const double em = skin_error_mm(med), es = skin_error_mm(str);
    std::printf("[ numbers  ] %-40s particle-surface distance max / rms (mm): medial axis %.3f / %.3f, straight %.3f / "
                "%.3f; skinning at rest max error (mm): medial %.2e, straight %.2e\n",
                sh.name, fm.max_mm, fm.rms_mm, fs.max_mm, fs.rms_mm, em, es);
    if (fm.max_mm >= 1.0)
      for (int i = 0; i < med.lay.layers; ++i) {
        double d = 0;
        for (int j = 0; j < med.lay.per_layer; ++j)
          d = std::max(d, sim::distance_to_mesh(med.world, med.s.x[med.lay.particle(i, j)]));
        const Vec3 c = med.lay.layer_centre[i], t = med.lay.layer_tangent[i];
        std::printf("[ layer    ] %2d centre %.2f %.2f %.2f tangent %.3f %.3f %.3f worst %.3f mm\n", i, c.x * 1e3, c.y * 1e3,
                    c.z * 1e3, t.x, t.y, t.z, d * 1e3);
      }
    EXPECT_LT(fm.max_mm, 1.0) << sh.name;
    EXPECT_LT(em, 0.1) << sh.name;
    EXPECT_LT(fm.max_mm, fs.max_mm) << sh.name;
    // Per-layer frames: orthonormal, consecutive layers about one spacing apart along the centreline.
    for (int i = 0; i < med.lay.layers; ++i) {
      EXPECT_NEAR(norm(med.lay.layer_tangent[i]), 1, 1e-12);
      EXPECT_NEAR(norm(med.lay.layer_bottom[i]), 1, 1e-12);
      EXPECT_NEAR(dot(med.lay.layer_tangent[i], med.lay.layer_bottom[i]), 0, 1e-12);
      if (i > 0) {
        EXPECT_NEAR(norm(med.lay.layer_centre[i] - med.lay.layer_centre[i - 1]), med.lay.layer_spacing, 0.05 * med.lay.layer_spacing);
      }
    }
  }
}

// The bent axis is what the generator asked for: the fitted centre of the middle layer is the arc's
// sagitta off the chord; a bend in the tube's x-z plane keeps every layer's bottom on local -y (the
// rotation-minimising frame does not twist), so the antimesenteric index means one side all along.
TEST(LimbGeometry, CentrelineFollowsTheBendAndTheFrameDoesNotTwist) {
  sim::TubeParams arc;
  arc.bend = sim::TubeParams::Bend::Arc;
  arc.bend_offset = 0.012;
  sim::LimbSpec sp = spec(sim::GridConstruction::MedialAxis, 21, 20);
  sp.position = {};
  sp.orientation = {};
  const Built b = build(sp, sim::make_tube(arc));
  EXPECT_NEAR(b.lay.layer_centre[10].x, 0.012, 1e-4);
  // The ends: the rim's centre, give or take the extrapolation of the last direction over the
  // last (shorter) step.
  EXPECT_NEAR(b.lay.layer_centre[0].x, 0.0, 1e-4);
  EXPECT_NEAR(b.lay.layer_centre[20].x, 0.0, 1e-4);
  for (int i = 0; i < 21; ++i) {
    EXPECT_NEAR(b.lay.layer_bottom[i].y, -1.0, 1e-9) << i;
    // Particle j = 0 lies below its layer centre, j = C / 4 towards side = tangent x bottom.
    const Vec3 d0 = b.s.x[b.lay.particle(i, 0)] - b.lay.layer_centre[i];
    const Vec3 d5 = b.s.x[b.lay.particle(i, 5)] - b.lay.layer_centre[i];
    EXPECT_GT(dot(d0, b.lay.layer_bottom[i]), 0.0149);
    EXPECT_GT(dot(d5, b.lay.layer_side[i]), 0.0149);
  }
}

// On a straight circular tube the medial-axis grid is the paper's to within the mesh's chord sagitta
// (r (1 - cos(pi / 48)) = 0.032 mm on 48 segments), so the default does not change the shipped limbs.
TEST(LimbGeometry, StraightTubeGivesNearlyThePapersGrid) {
  const sim::TriMesh local = sim::make_tube({});
  const Built med = build(spec(sim::GridConstruction::MedialAxis), local);
  const Built str = build(spec(sim::GridConstruction::Straight), local);
  ASSERT_EQ(med.s.x.size(), str.s.x.size());
  double d = 0;
  for (size_t k = 0; k < med.s.x.size(); ++k) d = std::max(d, norm(med.s.x[k] - str.s.x[k]));
  std::printf("[ numbers  ] straight tube: largest particle difference medial axis vs straight %.4f mm\n", d * 1e3);
  EXPECT_LT(d, 0.035e-3);
  EXPECT_NEAR(med.lay.radius, str.lay.radius, 1e-9);
  EXPECT_NEAR(med.lay.layer_spacing, str.lay.layer_spacing, 1e-9);
  EXPECT_NEAR(dot(med.lay.axis, str.lay.axis), 1.0, 1e-12);
  EXPECT_NEAR(dot(med.lay.bottom, str.lay.bottom), 1.0, 1e-12);
}

// A mesh that is no tube along z gets a clear message instead of a wrong grid.
TEST(LimbGeometry, NonTubeMeshIsRefusedWithAMessage) {
  sim::TriMesh flat;
  flat.vertices = {{0, 0, 0}, {0.01, 0, 0}, {0, 0.01, 0.1}};
  flat.triangles = {{0, 1, 2}};
  sim::State s;
  try {
    sim::build_limb(spec(sim::GridConstruction::MedialAxis), flat, 0, s);
    FAIL() << "expected an InputError";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("straight"), std::string::npos) << e.what();
  }
}

// Split and join on a side-by-side pair of bent, non-round limbs (as sessions/bent_limbs.json): one
// component, a pair of pants with open far ends (chi -1, 3 loops), a disk with capped far ends (chi 1,
// one loop: the joined opening), and no rebound vertex moved far.
TEST(LimbGeometry, SplitJoinOnBentLimbs) {
  for (bool capped_far : {false, true}) {
    sim::State s;
    std::vector<sim::LimbLayout> limbs;
    const sim::Quat base{0.5, 0.5, 0.5, 0.5};  // local z -> world x, local x -> world y
    for (int l = 0; l < 2; ++l) {
      sim::LimbSpec sp = spec(sim::GridConstruction::MedialAxis);
      sp.position = {0, l == 0 ? 0.017 : -0.017, 0.0175};
      sp.orientation = base;
      sim::TubeParams tp;
      tp.bend = sim::TubeParams::Bend::S;
      tp.bend_offset = l == 0 ? 0.014 : -0.014;
      tp.section = l == 0 ? sim::TubeParams::Section::Ellipse : sim::TubeParams::Section::Lobed;
      tp.aspect = 0.85;
      tp.lobe_depth = 0.08;
      tp.irregularity = 0.6;
      tp.seed = 31 + l;
      tp.capped_far = capped_far;
      const sim::TriMesh local = sim::make_tube(tp);
      limbs.push_back(sim::build_limb(sp, local, static_cast<uint16_t>(l), s));
      sim::TriMesh world = local;
      for (Vec3& v : world.vertices) v = sp.position + rotate(sp.orientation, v);
      s.meshes.push_back(sim::bind_mesh(world, s, limbs.back()));
    }
    s.warm_dv.assign(s.x.size(), Vec3{});
    sim::FireRequest f;
    f.limb_a = 0;
    f.limb_b = 1;
    f.layers_cut = 8;
    f.jc_a = 14;  // A faces -y with j = 15 (bottom = -z, side = +y); the cut link (14, 15) and its mirror
    f.jc_b = 5;
    const sim::SplitJoinResult r = sim::split_and_join(s, limbs, f);
    sim::TriMesh a, b;
    sim::skin(s, s.meshes[0], a.vertices);
    a.triangles = s.meshes[0].triangles;
    sim::skin(s, s.meshes[1], b.vertices);
    b.triangles = s.meshes[1].triangles;
    const sim::MeshTopology t = sim::analyze_topology(sim::weld_vertices(sim::concatenate({&a, &b}), 1e-9));
    std::printf("[ numbers  ] bent pair%s: chi %ld, loops %zu, components %zu, inserted %d/%d, merged %d, max shift "
                "(non-seam) %.3f mm, max vertex shift %.3f mm\n",
                capped_far ? " (capped far ends)" : "", t.euler, t.boundary_loops, t.components,
                r.join.vertices_inserted[0], r.join.vertices_inserted[1], r.join.seam_points_merged, r.join.max_shift_mm,
                r.join.max_vertex_shift_mm);
    EXPECT_EQ(t.components, 1u);
    EXPECT_TRUE(t.manifold());
    EXPECT_TRUE(t.consistently_oriented());
    EXPECT_EQ(t.euler, capped_far ? 1 : -1);
    EXPECT_EQ(t.boundary_loops, capped_far ? 1u : 3u);
    EXPECT_GE(r.join.max_vertex_shift_mm, r.join.max_shift_mm);
  }
}

}  // namespace
