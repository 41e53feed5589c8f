#include "sim/split_join.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>

#include "sim/detmath.hpp"
#include "sim/grid.hpp"
#include "sim/mesh_io.hpp"
#include "sim/mesh_topology.hpp"
#include "sim/scene.hpp"
#include "sim/serialize.hpp"
#include "sim/skinning.hpp"
#include "sim/tube.hpp"
#include "sim/world.hpp"

namespace {

using sim::Vec3;

// Seam vertices of the two limbs must coincide: within 1e-6 mm (they are in fact bit-identical).
constexpr double kSeamTol = 1e-9;  // m
// "Zero area": below this fraction of the median triangle area (the default mesh: ~1.8 mm^2).
constexpr double kMinAreaFraction = 1e-4;

// The seam that identifies the two limbs' seam points (the paper's, made conforming): the default
// before the bridged seam (issue 17), still an option.
sim::SplitJoinOptions merged() {
  sim::SplitJoinOptions o;
  o.bridge = false;
  return o;
}

// Two limbs side by side as in sessions/side_to_side.json: axes along +x, A at y = +17 mm, B at
// y = -17 mm, both at z = 17 mm; 120 x 30 mm tubes of 48 x 64 segments (~6K triangles).
struct PairSpec {
  int L = 20, C = 20, K = 2, Lc = 10;
  bool capped = false;
  bool wrap = false;  // roll both limbs so that the cut is the wrap-around link (C - 1, 0)
  double irregularity = 0.6;
  sim::GridConstruction construction = sim::GridConstruction::Straight;
};

struct Pair {
  sim::State s;
  std::vector<sim::LimbLayout> limbs;
  sim::FireRequest fire;
};

sim::Quat roll(double deg) {  // about the local z axis
  double sn, cs;
  sim::det::sincos(sim::det::deg2rad(0.5 * deg), &sn, &cs);
  return {cs, 0, 0, sn};
}

Vec3 link_mid(const sim::State& s, const sim::LimbLayout& lay, int j) {
  return 0.5 * (s.x[lay.particle(0, j)] + s.x[lay.particle(0, j + 1)]);
}

// The cut link (j, j + 1) of `lay` whose layer-0 midpoint faces the other limb best.
int facing_link(const sim::State& s, const sim::LimbLayout& lay, const sim::LimbLayout& other) {
  Vec3 dir = other.origin - lay.origin;
  dir = dir - dot(dir, lay.axis) * lay.axis;
  int best = 0;
  double score = -1e300;
  for (int j = 0; j < lay.per_layer; ++j) {
    const Vec3 mid = 0.5 * (s.x[lay.particle(0, j)] + s.x[lay.particle(0, j + 1)]) - lay.origin;
    if (dot(mid, dir) > score + 1e-12) {
      score = dot(mid, dir);
      best = j;
    }
  }
  return best;
}

// The link of `lay` crossed by the same cutting plane as link ja of the other limb: the one whose
// midpoint is nearest (the mirror image in a side-by-side pair). Two links cut by different planes
// would join crosswise into a cusp.
int matching_link(const sim::State& s, const sim::LimbLayout& lay, const sim::LimbLayout& other, int ja) {
  const Vec3 ma = link_mid(s, other, ja);
  int best = 0;
  double d = 1e300;
  for (int j = 0; j < lay.per_layer; ++j)
    if (norm(link_mid(s, lay, j) - ma) < d - 1e-12) {
      d = norm(link_mid(s, lay, j) - ma);
      best = j;
    }
  return best;
}

Pair make_pair(const PairSpec& ps) {
  Pair p;
  const sim::Quat base{0.5, 0.5, 0.5, 0.5};  // local z -> world x, local x -> world y
  for (int l = 0; l < 2; ++l) {
    sim::LimbSpec spec;
    spec.name = l == 0 ? "A" : "B";
    spec.layers = ps.L;
    spec.per_layer = ps.C;
    spec.rings = ps.K;
    spec.mass = 0.025;
    spec.stretch = {10, 0.01};
    spec.bend = {2, 0.002};
    spec.position = {0, l == 0 ? 0.017 : -0.017, 0.017};
    // The scene files' default grid unless the case says otherwise (on the medial-axis grid the
    // merged seam turns some triangles near the staple line over, the bridged one does not:
    // BridgedSeamOnTheMedialAxisGrid).
    spec.construction = ps.construction;
    // Wrap: link (C-1, 0) has its midpoint at -180/C degrees; turn it to face the other limb
    // (A faces -y at 270 degrees, B faces +y at 90 degrees).
    spec.orientation = ps.wrap ? base * roll((l == 0 ? 270.0 : 90.0) + 180.0 / ps.C) : base;
    sim::TubeParams tp;
    tp.irregularity = ps.irregularity;
    tp.radius_noise = ps.irregularity > 0 ? 0.02 : 0;
    tp.seed = l == 0 ? 101 : 202;
    tp.capped = ps.capped;
    const sim::TriMesh local = sim::make_tube(tp);
    p.limbs.push_back(sim::build_limb(spec, local, static_cast<uint16_t>(l), p.s));
    sim::TriMesh world = local;
    for (Vec3& v : world.vertices) v = spec.position + rotate(spec.orientation, v);
    p.s.meshes.push_back(sim::bind_mesh(world, p.s, p.limbs.back()));
  }
  p.s.warm_dv.assign(p.s.x.size(), Vec3{});
  p.fire.limb_a = 0;
  p.fire.limb_b = 1;
  p.fire.layers_cut = ps.Lc;
  p.fire.jc_a = facing_link(p.s, p.limbs[0], p.limbs[1]);
  p.fire.jc_b = matching_link(p.s, p.limbs[1], p.limbs[0], p.fire.jc_a);
  return p;
}

sim::TriMesh skinned(const sim::State& s, size_t limb) {
  sim::TriMesh m;
  sim::skin(s, s.meshes[limb], m.vertices);
  m.triangles = s.meshes[limb].triangles;
  return m;
}

sim::MeshTopology joined_topology(const sim::State& s) {
  const sim::TriMesh a = skinned(s, 0), b = skinned(s, 1);
  return sim::analyze_topology(sim::weld_vertices(sim::concatenate({&a, &b}), kSeamTol));
}

double tri_area(const sim::TriMesh& m, const sim::Tri& f) {
  return 0.5 * norm(cross(m.vertices[f[1]] - m.vertices[f[0]], m.vertices[f[2]] - m.vertices[f[0]]));
}

// Smallest cosine between the unit normals of two triangles sharing an edge of the welded joined
// surface (1 = flat; < 0 = folded over by more than 90 degrees).
double min_dihedral_cos(const sim::State& s) {
  const sim::TriMesh a = skinned(s, 0), b = skinned(s, 1);
  const sim::TriMesh w = sim::weld_vertices(sim::concatenate({&a, &b}), kSeamTol);
  std::map<std::pair<uint32_t, uint32_t>, std::vector<Vec3>> normals;
  for (const sim::Tri& f : w.triangles) {
    const Vec3 n = sim::normalized(cross(w.vertices[f[1]] - w.vertices[f[0]], w.vertices[f[2]] - w.vertices[f[0]]));
    for (int c = 0; c < 3; ++c)
      normals[{std::min(f[c], f[(c + 1) % 3]), std::max(f[c], f[(c + 1) % 3])}].push_back(n);
  }
  double worst = 1;
  for (const auto& [e, ns] : normals)
    if (ns.size() == 2) worst = std::min(worst, dot(ns[0], ns[1]));
  return worst;
}

// Smallest cosine between a triangle's normal and the mean normal of the quads its vertices are
// bound to (vertices on the cube are skipped): -1 would be a triangle turned inside out.
double min_normal_agreement(const sim::State& s) {
  double worst = 1;
  for (size_t l = 0; l < s.meshes.size(); ++l) {
    const sim::TriMesh m = skinned(s, l);
    for (const sim::Tri& f : m.triangles) {
      Vec3 ref;
      for (uint32_t v : f) {
        const sim::Binding& b = s.meshes[l].bindings[v];
        if (b.kind == sim::BindKind::Quad) ref += sim::normalized(sim::quad_normal(s, s.quads[b.element]));
      }
      if (!(norm(ref) > 0)) continue;
      const Vec3 n = cross(m.vertices[f[1]] - m.vertices[f[0]], m.vertices[f[2]] - m.vertices[f[0]]);
      worst = std::min(worst, dot(sim::normalized(n), sim::normalized(ref)));
    }
  }
  return worst;
}

// Smallest triangle area over the median area, both meshes.
double min_area_ratio(const sim::State& s) {
  std::vector<double> areas;
  for (size_t l = 0; l < s.meshes.size(); ++l) {
    const sim::TriMesh m = skinned(s, l);
    for (const sim::Tri& f : m.triangles) areas.push_back(tri_area(m, f));
  }
  std::vector<double> sorted = areas;
  std::sort(sorted.begin(), sorted.end());
  return sorted.front() / sorted[sorted.size() / 2];
}

double point_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double dd = dot(d, d);
  const double w = dd > 0 ? std::clamp(dot(p - a, d) / dd, 0.0, 1.0) : 0.0;
  return norm(p - (a + w * d));
}

// Largest distance of a seam vertex of one limb to the other limb's seam polyline (same side),
// over both sides and both directions.
double max_seam_gap(const sim::State& s, const sim::SplitJoinResult& r) {
  double gap = 0;
  for (int side = 0; side < 2; ++side)
    for (int l = 0; l < 2; ++l) {
      const auto& mine = r.seam[l][side];
      const auto& theirs = r.seam[1 - l][side];
      for (uint32_t v : mine) {
        const Vec3 p = sim::skin_vertex(s, s.meshes[l].bindings[v]);
        double d = 1e300;
        for (size_t k = 0; k + 1 < theirs.size(); ++k)
          d = std::min(d, point_segment(p, sim::skin_vertex(s, s.meshes[1 - l].bindings[theirs[k]]),
                                        sim::skin_vertex(s, s.meshes[1 - l].bindings[theirs[k + 1]])));
        gap = std::max(gap, d);
      }
    }
  return gap;
}

// Follows the ring-1 in-layer and seam links from `start` (successor = the link's b). Returns the
// loop, empty if some particle has no unique successor or the walk does not come back.
std::vector<uint32_t> follow_loop(const sim::State& s, uint32_t start, const std::set<uint32_t>& layer) {
  std::map<uint32_t, uint32_t> succ;
  for (const sim::Link& l : s.links) {
    if (!l.alive || l.ring != 1 || l.kind == sim::LinkKind::CrossLayer) continue;
    if (!layer.count(l.a)) continue;
    if (succ.count(l.a)) return {};
    succ[l.a] = l.b;
  }
  std::vector<uint32_t> loop{start};
  for (size_t guard = 0; guard <= layer.size(); ++guard) {
    const auto it = succ.find(loop.back());
    if (it == succ.end()) return {};
    if (it->second == start) return loop;
    loop.push_back(it->second);
  }
  return {};
}

// Winding number of the loop (projected along `axis`) around point q.
int winding(const sim::State& s, const std::vector<uint32_t>& loop, const Vec3& axis, const Vec3& q) {
  const Vec3 e1 = sim::normalized(cross(axis, std::fabs(axis.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0}));
  const Vec3 e2 = cross(axis, e1);
  double turn = 0;
  for (size_t k = 0; k < loop.size(); ++k) {
    const Vec3 a = s.x[loop[k]] - q, b = s.x[loop[(k + 1) % loop.size()]] - q;
    turn += sim::det::atan2(dot(a, e1) * dot(b, e2) - dot(a, e2) * dot(b, e1), dot(a, e1) * dot(b, e1) + dot(a, e2) * dot(b, e2));
  }
  return static_cast<int>(std::lround(turn / (2 * sim::det::kPi)));
}

std::set<uint32_t> layer_particles(const Pair& p, int i) {
  std::set<uint32_t> out;
  for (const sim::LimbLayout& lay : p.limbs)
    for (int j = 0; j < lay.per_layer; ++j) out.insert(lay.particle(i, j));
  return out;
}

// Particle invariants of 4.1 after split and join.
void expect_particle_invariants(const Pair& p, const sim::SplitJoinResult& r, const PairSpec& ps) {
  const sim::State& s = p.s;
  const sim::LimbLayout &A = p.limbs[0], &B = p.limbs[1];
  const int C = ps.C, Lc = ps.Lc;
  // Counts: a cut layer loses r links of ring r per limb (2r < C) and gets 2r back across the seam.
  int per_layer = 0;
  for (int rr = 1; rr <= ps.K; ++rr)
    if (2 * rr < C) per_layer += 2 * rr;
  EXPECT_EQ(r.split.links_removed, Lc * per_layer);
  EXPECT_EQ(r.join.links_added, Lc * per_layer);
  EXPECT_EQ(r.join.seam_links_added, 2 * Lc);
  EXPECT_EQ(r.split.quads_removed, 2 * (Lc - 1));
  EXPECT_EQ(r.join.quads_added, 2 * (Lc - 1));
  EXPECT_EQ(r.split.quads_partially_split, 2);
  for (int l = 0; l < 2; ++l) {
    const sim::LimbLayout& lay = p.limbs[l];
    const int jc = l == 0 ? p.fire.jc_a : p.fire.jc_b;
    for (int i = 0; i + 1 < lay.layers; ++i) {
      const sim::Quad& q = s.quads[lay.quad(i, jc)];
      EXPECT_EQ(q.alive(), i >= Lc - 1) << "limb " << l << " row " << i;
      EXPECT_EQ(static_cast<bool>(q.flags & sim::kQuadPartiallySplit), i == Lc - 1);
    }
  }
  // Every cut layer: one counter-clockwise loop of 2C particles through both limbs, seam links
  // exactly A(jc) -> B(jc+1) and B(jc) -> A(jc+1). Other layers: two loops of C.
  for (int i = 0; i < ps.L; ++i) {
    const std::set<uint32_t> layer = layer_particles(p, i);
    const std::vector<uint32_t> loop = follow_loop(s, A.particle(i, 0), layer);
    if (i < Lc) {
      ASSERT_EQ(loop.size(), static_cast<size_t>(2 * C)) << "layer " << i;
      Vec3 c;
      for (uint32_t q : loop) c += s.x[q];
      c = c / static_cast<double>(loop.size());
      double turn = 0;
      for (size_t k = 0; k < loop.size(); ++k)
        turn += dot(cross(s.x[loop[k]] - c, s.x[loop[(k + 1) % loop.size()]] - c), A.axis);
      EXPECT_GT(turn, 0) << "layer " << i << " is not counter-clockwise about the axis";
      const auto pos = [&](uint32_t q) { return std::find(loop.begin(), loop.end(), q) - loop.begin(); };
      EXPECT_EQ((pos(A.particle(i, p.fire.jc_a)) + 1) % (2 * C), pos(B.particle(i, p.fire.jc_b + 1)));
      EXPECT_EQ((pos(B.particle(i, p.fire.jc_b)) + 1) % (2 * C), pos(A.particle(i, p.fire.jc_a + 1)));
    } else {
      EXPECT_EQ(loop.size(), static_cast<size_t>(C)) << "layer " << i;
    }
  }
  // Every particle outside the first and last layer is shared by four alive quads.
  const std::vector<std::vector<uint32_t>> pq = sim::particle_quads(s);
  for (const sim::LimbLayout& lay : p.limbs)
    for (int i = 1; i + 1 < lay.layers; ++i)
      for (int j = 0; j < lay.per_layer; ++j)
        EXPECT_EQ(pq[lay.particle(i, j)].size(), 4u) << "particle (" << i << ", " << j << ")";
  // Seam quads face out of the joined channel: a step from the middle of the seam link along the
  // quad normal leaves the joined cross-section of that layer, a step against it enters it.
  ASSERT_EQ(r.top_quads.size(), static_cast<size_t>(Lc - 1));
  ASSERT_EQ(r.bottom_quads.size(), static_cast<size_t>(Lc - 1));
  for (int i = 0; i + 1 < Lc; ++i) {
    const std::vector<uint32_t> loop = follow_loop(s, A.particle(i, 0), layer_particles(p, i));
    for (uint32_t qi : {r.top_quads[i], r.bottom_quads[i]}) {
      const sim::Quad& q = s.quads[qi];
      EXPECT_TRUE(q.alive());
      const Vec3 mid = 0.5 * (s.x[q.p[0]] + s.x[q.p[1]]);
      const Vec3 step = 0.1 * norm(s.x[q.p[1]] - s.x[q.p[0]]) * sim::normalized(sim::quad_normal(s, q));
      EXPECT_EQ(winding(s, loop, A.axis, mid + step), 0) << "seam quad of row " << i << " faces inwards";
      EXPECT_EQ(winding(s, loop, A.axis, mid - step), 1) << "seam quad of row " << i;
    }
  }
  // The cube: A's partially split quad, then B's with v reversed.
  ASSERT_LT(r.end_cube, s.cubes.size());
  const sim::Cube& cube = s.cubes[r.end_cube];
  EXPECT_EQ(cube.p[0], A.particle(Lc - 1, p.fire.jc_a));
  EXPECT_EQ(cube.p[1], A.particle(Lc - 1, p.fire.jc_a + 1));
  EXPECT_EQ(cube.p[4], B.particle(Lc - 1, p.fire.jc_b + 1));
  EXPECT_EQ(cube.p[5], B.particle(Lc - 1, p.fire.jc_b));
  EXPECT_EQ(cube.p[7], B.particle(Lc, p.fire.jc_b + 1));
}

// Mesh invariants of 4.2: bindings valid, no zero area, the seams coincide, and the topology.
struct MeshNumbers {
  sim::MeshTopology topo;
  double min_cos = 0;
  double min_agree = 0;
  double min_area_ratio = 0;
  double seam_gap = 0;
};

void expect_mesh_invariants(const Pair& p, const sim::SplitJoinResult& r, MeshNumbers& n) {
  const sim::State& s = p.s;
  for (size_t l = 0; l < 2; ++l) {
    const sim::SkinnedMesh& m = s.meshes[l];
    for (size_t v = 0; v < m.bindings.size(); ++v) {
      const sim::Binding& b = m.bindings[v];
      if (b.kind == sim::BindKind::Quad) {
        ASSERT_LT(b.element, s.quads.size());
        EXPECT_TRUE(s.quads[b.element].alive()) << "limb " << l << " vertex " << v << " on removed quad";
      } else {
        ASSERT_LT(b.element, s.cubes.size());
      }
      EXPECT_GE(b.u, 0.0);
      EXPECT_LE(b.u, 1.0);
      EXPECT_GE(b.v, 0.0);
      EXPECT_LE(b.v, 1.0);
    }
    const sim::MeshTopology own = sim::analyze_topology(skinned(s, l));
    EXPECT_EQ(own.unreferenced_vertices, 0u);
    EXPECT_TRUE(own.manifold()) << "limb " << l;
    EXPECT_TRUE(own.consistently_oriented()) << "limb " << l;
    EXPECT_EQ(r.split.label_fallbacks[l], 0);
    EXPECT_TRUE(r.split.reached_end[l]);
    // Both seams of each limb end at its split end vertex, which is bound to the cube's end point.
    for (int side = 0; side < 2; ++side) {
      ASSERT_GE(r.seam[l][side].size(), 2u);
      const sim::Binding& e = m.bindings[r.seam[l][side].back()];
      EXPECT_EQ(e.kind, sim::BindKind::CubeEnd);
      EXPECT_EQ(e.element, r.end_cube);
    }
  }
  n.min_area_ratio = min_area_ratio(s);
  EXPECT_GT(n.min_area_ratio, kMinAreaFraction);
  n.seam_gap = max_seam_gap(s, r);
  EXPECT_LE(n.seam_gap, kSeamTol);
  // Conforming: the two limbs' seams are the same sequence of bindings.
  for (int side = 0; side < 2; ++side) {
    ASSERT_EQ(r.seam[0][side].size(), r.seam[1][side].size()) << "side " << side;
    for (size_t k = 0; k < r.seam[0][side].size(); ++k) {
      const sim::Binding& a = s.meshes[0].bindings[r.seam[0][side][k]];
      const sim::Binding& b = s.meshes[1].bindings[r.seam[1][side][k]];
      EXPECT_TRUE(a.kind == b.kind && a.element == b.element && a.u == b.u && a.v == b.v && a.h == b.h)
          << "side " << side << " seam point " << k;
    }
  }
  n.topo = joined_topology(s);
  n.min_cos = min_dihedral_cos(s);
  n.min_agree = min_normal_agreement(s);
  // At rest the seam quads bridge the 4 mm between the limbs at right angles to the walls, and in
  // the partially split quads the walls meet the seams in webs across that gap: creases of 90
  // degrees and more there, but no triangle turned over (the tubes alone: cos > 0.98).
  EXPECT_GT(n.min_agree, -0.5);
  EXPECT_GT(n.min_cos, -0.9);
  EXPECT_TRUE(n.topo.manifold());
  EXPECT_TRUE(n.topo.consistently_oriented());
  EXPECT_EQ(n.topo.components, 1u);
}

struct Case {
  int L, C, K, Lc;
  bool wrap;
};

class SplitJoinGrid : public ::testing::TestWithParam<Case> {};

// Open tubes: two annuli, cut from the open end (layer 0) to a point inside the partially split
// quad and glued crosswise along the two cut edges (an arc through the split end). chi = 0 + 0 - 1 =
// -1 and three boundary loops: the two far ends and the joined opening at layer 0 (A's ring and B's
// ring run into each other across the seams). Orientable, genus 0: a pair of pants, whatever L_c
// is in [1, L - 1] (the split end stays inside the last cut quad, so the far ends never merge).
TEST_P(SplitJoinGrid, OpenTubesJoinIntoAPairOfPants) {
  const Case c = GetParam();
  PairSpec ps;
  ps.L = c.L;
  ps.C = c.C;
  ps.K = c.K;
  ps.Lc = c.Lc;
  ps.wrap = c.wrap;
  Pair p = make_pair(ps);
  if (c.wrap) {
    ASSERT_EQ(p.fire.jc_a, c.C - 1);
    ASSERT_EQ(p.fire.jc_b, c.C - 1);
  }
  const uint64_t version = p.s.topology_version;
  const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire, merged());
  EXPECT_GT(p.s.topology_version, version);
  EXPECT_EQ(sim::topology_hash(p.s), sim::topology_hash_uncached(p.s));
  expect_particle_invariants(p, r, ps);
  MeshNumbers n;
  expect_mesh_invariants(p, r, n);
  EXPECT_EQ(n.topo.euler, -1);
  EXPECT_EQ(n.topo.boundary_loops, 3u);
  EXPECT_EQ(n.topo.genus(), 0);
  EXPECT_TRUE(r.split.open_start[0]);
  EXPECT_TRUE(r.split.open_start[1]);
  EXPECT_EQ(r.start_cube, -1);
  std::printf("[ numbers  ] %dx%d K=%d Lc=%d%s: chi %ld, loops %zu, splitting %d/%d, inserted %d/%d, "
              "min area/median %.3g, seam gap %.3g mm, max shift %.3f mm, min dihedral cos %.3f, min normal agreement %.3f\n",
              c.L, c.C, c.K, c.Lc, c.wrap ? " wrap" : "", n.topo.euler, n.topo.boundary_loops,
              r.split.splitting_vertices[0], r.split.splitting_vertices[1], r.join.vertices_inserted[0],
              r.join.vertices_inserted[1], n.min_area_ratio, n.seam_gap * 1e3, r.join.max_shift_mm, n.min_cos, n.min_agree);
}

INSTANTIATE_TEST_SUITE_P(Grids, SplitJoinGrid,
                         ::testing::Values(Case{20, 20, 2, 1, false}, Case{20, 20, 2, 10, false},
                                           Case{20, 20, 2, 19, false}, Case{20, 20, 2, 10, true},
                                           Case{20, 20, 2, 1, true}, Case{11, 7, 2, 1, false},
                                           Case{11, 7, 2, 5, false}, Case{11, 7, 2, 10, false},
                                           Case{11, 7, 2, 10, true}, Case{26, 27, 2, 13, false},
                                           Case{25, 24, 3, 24, false}, Case{15, 9, 4, 7, true}));

// The joined surface welded where the bindings are identical: the combinatorial surface, whatever
// the distances (the bridged seam's two copies of a splitting vertex are only a kerf apart at firing).
sim::TriMesh joined_by_binding(const sim::State& s) {
  sim::TriMesh m;
  std::map<std::tuple<int, uint32_t, double, double, double>, uint32_t> first;
  for (const sim::SkinnedMesh& sm : s.meshes) {
    std::vector<Vec3> x;
    sim::skin(s, sm, x);
    std::vector<uint32_t> id(sm.bindings.size());
    for (size_t v = 0; v < sm.bindings.size(); ++v) {
      const sim::Binding& b = sm.bindings[v];
      const auto key = std::make_tuple(static_cast<int>(b.kind), b.element, b.u, b.v, b.h);
      const auto it = first.find(key);
      id[v] = it != first.end() ? it->second : static_cast<uint32_t>(m.vertices.size());
      if (it == first.end()) {
        first.emplace(key, id[v]);
        m.vertices.push_back(x[v]);
      }
    }
    for (const sim::Tri& f : sm.triangles) m.triangles.push_back({id[f[0]], id[f[1]], id[f[2]]});
  }
  return m;
}

// Mesh invariants of the bridged seam: bindings valid (u, v may lie outside [0, 1]: walls bound to
// the seam quads where they are), B's seam vertices copied into A's mesh with B's bindings, nothing
// moved, no zero area, one oriented manifold surface.
void expect_bridge_invariants(const Pair& p, const sim::SplitJoinResult& r, MeshNumbers& n) {
  const sim::State& s = p.s;
  ASSERT_TRUE(r.bridged);
  for (size_t l = 0; l < 2; ++l) {
    const sim::SkinnedMesh& m = s.meshes[l];
    for (size_t v = 0; v < m.bindings.size(); ++v) {
      const sim::Binding& b = m.bindings[v];
      if (b.kind == sim::BindKind::Quad) {
        ASSERT_LT(b.element, s.quads.size());
        EXPECT_TRUE(s.quads[b.element].alive()) << "limb " << l << " vertex " << v << " on removed quad";
      } else {
        ASSERT_LT(b.element, s.cubes.size());
      }
      EXPECT_TRUE(std::isfinite(b.u) && std::isfinite(b.v) && std::isfinite(b.h));
    }
    const sim::MeshTopology own = sim::analyze_topology(skinned(s, l));
    EXPECT_EQ(own.unreferenced_vertices, 0u);
    EXPECT_TRUE(own.manifold()) << "limb " << l;
    EXPECT_TRUE(own.consistently_oriented()) << "limb " << l;
    EXPECT_EQ(r.split.label_fallbacks[l], 0);
    EXPECT_TRUE(r.split.reached_end[l]);
  }
  for (int side = 0; side < 2; ++side) {
    ASSERT_EQ(r.bridge_copy[side].size(), r.seam[1][side].size());
    for (size_t k = 0; k < r.seam[1][side].size(); ++k) {
      const sim::Binding& a = s.meshes[0].bindings[r.bridge_copy[side][k]];
      const sim::Binding& b = s.meshes[1].bindings[r.seam[1][side][k]];
      EXPECT_TRUE(a.kind == b.kind && a.element == b.element && a.u == b.u && a.v == b.v && a.h == b.h)
          << "side " << side << " seam point " << k;
    }
  }
  EXPECT_EQ(r.join.seam_points_merged, 0);
  EXPECT_GT(r.join.triangles_added[0], 0);
  n.min_area_ratio = min_area_ratio(s);
  EXPECT_GT(n.min_area_ratio, kMinAreaFraction);
  n.topo = sim::analyze_topology(joined_by_binding(s));
  EXPECT_TRUE(n.topo.manifold());
  EXPECT_TRUE(n.topo.consistently_oriented());
  EXPECT_EQ(n.topo.components, 1u);
}

// The default, bridged seam on the same grids: the same pair of pants, and the join moves nothing
// but the cut's two edges, each by half the kerf (every other rebound vertex is bound where it is). L_c = 1 has no seam quads: the seam through the cube, as merged.
TEST_P(SplitJoinGrid, BridgedSeamJoinsIntoAPairOfPantsMovingNothing) {
  const Case c = GetParam();
  PairSpec ps;
  ps.L = c.L;
  ps.C = c.C;
  ps.K = c.K;
  ps.Lc = c.Lc;
  ps.wrap = c.wrap;
  Pair p = make_pair(ps);
  const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire);
  expect_particle_invariants(p, r, ps);
  if (c.Lc < 2) {
    EXPECT_FALSE(r.bridged);
    return;
  }
  MeshNumbers n;
  expect_bridge_invariants(p, r, n);
  EXPECT_EQ(n.topo.euler, -1);
  EXPECT_EQ(n.topo.boundary_loops, 3u);
  EXPECT_EQ(n.topo.genus(), 0);
  // Half the kerf (0.05 mm) for the splitting vertices' copies, to rounding for everything else.
  EXPECT_LT(r.join.max_vertex_shift_mm, 0.05 + 1e-6)
      << "refit " << r.join.vertices_refit[0] << "/" << r.join.vertices_refit[1];
  EXPECT_GT(r.join.max_vertex_shift_mm, 0.05 - 1e-6);
  // A weld by position (the kerf keeps the slit open) gives the same surface as the weld by binding.
  const sim::MeshTopology byp = joined_topology(p.s);
  EXPECT_EQ(byp.euler, n.topo.euler);
  EXPECT_EQ(byp.boundary_loops, n.topo.boundary_loops);
  EXPECT_TRUE(byp.manifold());
  // No triangle turned over; the dihedral is not bounded: at firing the two strips lie on each other
  // (a kerf apart) and fold back at the edge between the split ends (cos -1), the passage between the
  // two lumens still closed, and open as the walls part (BridgedSeamStaysClosedInMotion).
  n.min_cos = min_dihedral_cos(p.s);
  n.min_agree = min_normal_agreement(p.s);
  EXPECT_GT(n.min_agree, -0.5);
  std::printf("[ numbers  ] bridged %dx%d K=%d Lc=%d%s: chi %ld, loops %zu, copies %d, strip triangles %d, "
              "min area/median %.3g, max vertex shift %.3g mm, min dihedral cos %.3f, min normal agreement %.3f\n",
              c.L, c.C, c.K, c.Lc, c.wrap ? " wrap" : "", n.topo.euler, n.topo.boundary_loops,
              r.join.vertices_inserted[0], r.join.triangles_added[0], n.min_area_ratio, r.join.max_vertex_shift_mm,
              n.min_cos, n.min_agree);
}

// Capped tubes: two spheres, each with a slit from a point on the layer-0 rim (interior now, not
// duplicated) to the split end; gluing the slits crosswise with both ends shared closes them up:
// chi = 1 + 1 - 0 = 2 (two disks glued along their boundary circles), no boundary: one closed sac.
TEST(SplitJoin, CappedTubesJoinIntoOneClosedSurface) {
  for (int Lc : {1, 8, 19}) {
    PairSpec ps;
    ps.capped = true;
    ps.Lc = Lc;
    Pair p = make_pair(ps);
    {
      const sim::TriMesh a = skinned(p.s, 0);
      EXPECT_EQ(sim::analyze_topology(a).euler, 2);
    }
    const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire, merged());
    expect_particle_invariants(p, r, ps);
    MeshNumbers n;
    expect_mesh_invariants(p, r, n);
    EXPECT_FALSE(r.split.open_start[0]);
    EXPECT_FALSE(r.split.open_start[1]);
    EXPECT_EQ(r.start_cube >= 0, Lc >= 2);
    EXPECT_EQ(n.topo.euler, 2) << "Lc " << Lc;
    EXPECT_EQ(n.topo.boundary_loops, 0u) << "Lc " << Lc;
    EXPECT_EQ(n.topo.genus(), 0);
    std::printf("[ numbers  ] capped Lc=%d: chi %ld, loops %zu, refit %d/%d, min area/median %.3g, seam gap %.3g mm\n",
                Lc, n.topo.euler, n.topo.boundary_loops, r.join.vertices_refit[0], r.join.vertices_refit[1],
                n.min_area_ratio, n.seam_gap * 1e3);
  }
}

// The medial-axis grid (opt-in because the merged seam turns triangles near the staple line over on
// it): the bridged seam turns none over there either, and the merged one's worst is reported beside.
TEST(SplitJoin, BridgedSeamOnTheMedialAxisGrid) {
  for (int Lc : {5, 10, 19}) {
    PairSpec ps;
    ps.Lc = Lc;
    ps.construction = sim::GridConstruction::MedialAxis;
    Pair p = make_pair(ps);
    Pair q = make_pair(ps);
    const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire);
    const sim::SplitJoinResult rq = sim::split_and_join(q.s, q.limbs, q.fire, merged());
    MeshNumbers n;
    expect_bridge_invariants(p, r, n);
    EXPECT_EQ(n.topo.euler, -1);
    EXPECT_EQ(n.topo.boundary_loops, 3u);
    n.min_agree = min_normal_agreement(p.s);
    EXPECT_GT(n.min_agree, -0.5) << "Lc " << Lc;
    EXPECT_LT(r.join.max_vertex_shift_mm, 0.05 + 1e-6);
    std::printf("[ numbers  ] medial axis Lc=%d: bridged min normal agreement %.3f, shift %.3f mm; merged %.3f, %.3f mm\n",
                Lc, n.min_agree, r.join.max_vertex_shift_mm, min_normal_agreement(q.s), rq.join.max_vertex_shift_mm);
  }
}

// Capped tubes with the bridged seam: one closed sac (the closed starts are one shared point, as
// merged, so the shift there is half the distance of the two limbs' starts).
TEST(SplitJoin, CappedTubesBridgedIntoOneClosedSurface) {
  for (int Lc : {8, 19}) {
    PairSpec ps;
    ps.capped = true;
    ps.Lc = Lc;
    Pair p = make_pair(ps);
    const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire);
    expect_particle_invariants(p, r, ps);
    MeshNumbers n;
    expect_bridge_invariants(p, r, n);
    EXPECT_EQ(n.topo.euler, 2) << "Lc " << Lc;
    EXPECT_EQ(n.topo.boundary_loops, 0u) << "Lc " << Lc;
    std::printf("[ numbers  ] bridged capped Lc=%d: chi %ld, loops %zu, min area/median %.3g, max vertex shift %.3f mm\n",
                Lc, n.topo.euler, n.topo.boundary_loops, n.min_area_ratio, r.join.max_vertex_shift_mm);
  }
}

// The paper's seam (no conforming step) has the same seam lines but different points on them:
// T-junctions, so welding by position does not close it.
TEST(SplitJoin, PaperSeamHasTJunctions) {
  PairSpec ps;
  Pair p = make_pair(ps);
  sim::SplitJoinOptions opt = merged();
  opt.conforming_seam = false;
  const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire, opt);
  EXPECT_EQ(r.join.vertices_inserted[0] + r.join.vertices_inserted[1], 0);
  const sim::MeshTopology t = joined_topology(p.s);
  Pair q = make_pair(ps);
  sim::split_and_join(q.s, q.limbs, q.fire, merged());
  const sim::MeshTopology conforming = joined_topology(q.s);
  // The seams stay open between the T-junctions: extra boundary edges along them, chi off -1.
  EXPECT_GT(t.boundary_edges, conforming.boundary_edges + 20);
  EXPECT_NE(t.euler, -1);
  // Every seam point still lies on the other limb's seam line (the paper's claim), up to the
  // piecewise-linear bend of Algorithm 1, but not at a shared vertex.
  const double gap = max_seam_gap(p.s, r);
  std::printf("[ numbers  ] paper seam: chi %ld, loops %zu, boundary edges %zu (conforming %zu), max gap to the "
              "other seam polyline %.3g mm\n",
              t.euler, t.boundary_loops, t.boundary_edges, conforming.boundary_edges, gap * 1e3);
  EXPECT_GT(gap, kSeamTol);
  EXPECT_LT(gap, 0.95e-3);  // within half a ring spacing of the mesh (1.9 mm)
}

TEST(SplitJoin, BendingLinksAndRestLengthOptions) {
  PairSpec ps;
  ps.K = 3;
  ps.Lc = 6;
  for (bool bending : {true, false})
    for (auto rest : {sim::SplitJoinOptions::RestLength::Current, sim::SplitJoinOptions::RestLength::RemovedAverage}) {
      Pair p = make_pair(ps);
      const size_t before = p.s.links.size();
      std::vector<double> removed_rest(ps.Lc * ps.K, 0);
      std::vector<int> removed_n(ps.Lc * ps.K, 0);
      sim::SplitJoinOptions opt;
      opt.rebuild_bending = bending;
      opt.rest_length = rest;
      const sim::State s0 = p.s;
      const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire, opt);
      for (size_t i = 0; i < before; ++i)
        if (s0.links[i].alive && !p.s.links[i].alive) {
          const sim::Link& l = s0.links[i];
          const int layer = static_cast<int>((l.a % (ps.L * ps.C)) / ps.C);
          removed_rest[layer * ps.K + l.ring - 1] += l.rest;
          removed_n[layer * ps.K + l.ring - 1] += 1;
        }
      EXPECT_EQ(r.split.links_removed, ps.Lc * 2 * (1 + 2 + 3));
      EXPECT_EQ(r.join.seam_links_added, 2 * ps.Lc);
      EXPECT_EQ(r.join.bending_links_added, bending ? ps.Lc * 2 * (2 + 3) : 0);
      ASSERT_EQ(p.s.links.size(), before + r.join.links_added);
      for (size_t i = before; i < p.s.links.size(); ++i) {
        const sim::Link& l = p.s.links[i];
        EXPECT_EQ(l.kind, sim::LinkKind::Seam);
        EXPECT_TRUE(l.alive);
        EXPECT_EQ(l.stiffness, l.ring == 1 ? 10.0 : 2.0);
        EXPECT_EQ(l.damping, l.ring == 1 ? 0.01 : 0.002);
        // One endpoint in each limb (rings > 1 may also span the seam from inside one limb? no:
        // a pair r apart across the seam has r - 1 particles between, so it always spans both).
        EXPECT_NE(l.a < p.limbs[1].first_particle, l.b < p.limbs[1].first_particle);
        const int layer = static_cast<int>((l.a % (ps.L * ps.C)) / ps.C);
        if (rest == sim::SplitJoinOptions::RestLength::Current)
          EXPECT_EQ(l.rest, norm(p.s.x[l.b] - p.s.x[l.a]));
        else
          EXPECT_NEAR(l.rest, removed_rest[layer * ps.K + l.ring - 1] / removed_n[layer * ps.K + l.ring - 1], 1e-15);
      }
    }
}

TEST(SplitJoin, BitIdenticalOnACheckpointedCopy) {
  for (bool capped : {false, true}) {
    PairSpec ps;
    ps.capped = capped;
    ps.Lc = 12;
    Pair p = make_pair(ps);
    sim::State copy = sim::deserialize_state(sim::serialize_state(p.s));
    ASSERT_EQ(sim::state_hash(copy), sim::state_hash(p.s));
    sim::split_and_join(p.s, p.limbs, p.fire);
    sim::split_and_join(copy, p.limbs, p.fire);
    EXPECT_EQ(sim::state_hash(copy), sim::state_hash(p.s));
    EXPECT_EQ(sim::serialize_state(copy), sim::serialize_state(p.s));
    // And the joined state itself survives a checkpoint round trip.
    const sim::State again = sim::deserialize_state(sim::serialize_state(p.s));
    EXPECT_EQ(sim::state_hash(again), sim::state_hash(p.s));
  }
}

TEST(SplitJoin, RejectsWhatCannotBeCutAndLeavesTheStateAlone) {
  PairSpec ps;
  Pair p = make_pair(ps);
  const uint64_t h = sim::state_hash(p.s);
  auto rejects = [&](sim::FireRequest f, const std::string& what) {
    EXPECT_THROW(sim::split_and_join(p.s, p.limbs, f), std::invalid_argument) << what;
    EXPECT_FALSE(sim::check_fire_request(p.s, p.limbs, f).empty()) << what;
    EXPECT_EQ(sim::state_hash(p.s), h) << what;
  };
  sim::FireRequest f = p.fire;
  f.layers_cut = 0;
  rejects(f, "no layer");
  f.layers_cut = ps.L;
  rejects(f, "all layers: no partially split quad");
  f = p.fire;
  f.limb_b = 0;
  rejects(f, "same limb");
  f = p.fire;
  f.jc_a = ps.C;
  rejects(f, "j_c out of range");
  EXPECT_TRUE(sim::check_fire_request(p.s, p.limbs, p.fire).empty());
  sim::split_and_join(p.s, p.limbs, p.fire);
  const uint64_t h2 = sim::state_hash(p.s);
  EXPECT_THROW(sim::split_and_join(p.s, p.limbs, p.fire), std::invalid_argument);
  EXPECT_EQ(sim::state_hash(p.s), h2);
}

TEST(SplitJoin, EventsCarryCountsAndNoTiming) {
  PairSpec ps;
  Pair p = make_pair(ps);
  const sim::SplitJoinOptions opt;
  const sim::SplitJoinResult r = sim::split_and_join(p.s, p.limbs, p.fire, opt);
  const sim::Events ev = sim::split_join_events(42, p.fire, r, opt);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind(), "split");
  EXPECT_EQ(ev[1].kind(), "join");
  const sim::SplitEvent& sp = *ev[0].as<sim::SplitEvent>();
  const sim::JoinEvent& jp = *ev[1].as<sim::JoinEvent>();
  EXPECT_EQ(ev[0].step, 42);
  EXPECT_EQ(sp.cut.layers_cut, ps.Lc);
  EXPECT_EQ(sp.cut.jc_a, p.fire.jc_a);
  EXPECT_EQ(sp.cut.jc_b, p.fire.jc_b);
  EXPECT_EQ(sp.stats.links_removed, r.split.links_removed);
  EXPECT_EQ(sp.stats.quads_removed, 2 * (ps.Lc - 1));
  EXPECT_EQ(sp.stats.vertices_duplicated[0], r.split.vertices_duplicated[0]);
  EXPECT_EQ(jp.stats.quads_added, 2 * (ps.Lc - 1));
  EXPECT_EQ(jp.stats.cubes_added, 1);
  EXPECT_EQ(jp.stats.links_added, r.join.links_added);
  EXPECT_EQ(jp.stats.vertices_remapped[1], r.join.vertices_remapped[1]);
  // Shifts rounded to 1 um; the wall-clock times are in the result only.
  EXPECT_EQ(jp.stats.max_shift_mm, sim::event_round(r.join.max_shift_mm, sim::kEventMmSteps));
  EXPECT_NEAR(jp.stats.max_shift_mm, r.join.max_shift_mm, 0.0005);
  EXPECT_GE(r.split_us, 0);
  EXPECT_GE(r.join_us, 0);
  // The events are deterministic.
  Pair q = make_pair(ps);
  const sim::SplitJoinResult r2 = sim::split_and_join(q.s, q.limbs, q.fire, opt);
  EXPECT_EQ(sim::split_join_events(42, q.fire, r2, opt), ev);
}

// The joined meshes go through the OBJ writer and back with their topology intact (what
// `staplesim run --export` writes after a join).
TEST(SplitJoin, ExportedJoinedMeshKeepsItsTopology) {
  // Both seams; the bridged one's slit is a kerf (0.1 mm) wide from the instant of firing, so a weld
  // at 1e-7 m does not close it.
  for (const sim::SplitJoinOptions& opt : {merged(), sim::SplitJoinOptions{}}) {
    PairSpec ps;
    Pair p = make_pair(ps);
    sim::split_and_join(p.s, p.limbs, p.fire, opt);
    const sim::TriMesh a = skinned(p.s, 0), b = skinned(p.s, 1);
    const std::string path = std::string(STAPLESIM_BINARY_DIR) + "/split_join_export_test.obj";
    sim::save_mesh(path, {{"A", &a}, {"B", &b}}, 1e3);
    const sim::TriMesh back = sim::load_mesh(path, 1e-3);  // welded on load
    std::remove(path.c_str());
    const sim::MeshTopology t = sim::analyze_topology(sim::weld_vertices(back, 1e-7));
    EXPECT_EQ(back.triangles.size(), a.triangles.size() + b.triangles.size());
    EXPECT_EQ(t.euler, -1) << "bridge " << opt.bridge;
    EXPECT_EQ(t.boundary_loops, 3u) << "bridge " << opt.bridge;
    EXPECT_TRUE(t.manifold()) << "bridge " << opt.bridge;
  }
}

// The seam stays closed while the tissue moves: the default scene, joined at firing, then 2 s with
// the pinned far end of limb A swept 20 mm up and 15 mm sideways (and gravity, the table).
void seam_in_motion(const sim::SplitJoinOptions& opt) {
  // The drive is kinematic and strains the stiffer default wall (issue 12) past its 140 % failure
  // strain at the crotch; this test is about the seam mesh, so the failure check is off.
  sim::Scene sc0 = sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json");
  sc0.stability.max_strain = 0;
  const auto scene = std::make_shared<const sim::Scene>(std::move(sc0));
  sim::World world(scene);
  const std::vector<sim::LimbLayout>& limbs = world.limbs();
  sim::FireRequest f;
  f.limb_a = 0;
  f.limb_b = 1;
  f.layers_cut = 10;
  f.jc_a = facing_link(world.state(), limbs[0], limbs[1]);
  f.jc_b = matching_link(world.state(), limbs[1], limbs[0], f.jc_a);
  const sim::SplitJoinResult r = sim::split_and_join(world.mutable_state(), limbs, f, opt);
  ASSERT_EQ(r.bridged, opt.bridge);
  const sim::TriMesh a0 = [&] {
    sim::TriMesh m;
    world.skinned_vertices(0, m.vertices);
    return m;
  }();
  // Merged: the two limbs' seams are one polyline. Bridged: B's seam vertices and their copies in A
  // are one point (bit-identical: the same bindings).
  auto seam_gap = [&] {
    if (!r.bridged) return max_seam_gap(world.state(), r);
    double g = 0;
    for (int side = 0; side < 2; ++side)
      for (size_t k = 0; k < r.seam[1][side].size(); ++k)
        g = std::max(g, norm(sim::skin_vertex(world.state(), world.state().meshes[0].bindings[r.bridge_copy[side][k]]) -
                             sim::skin_vertex(world.state(), world.state().meshes[1].bindings[r.seam[1][side][k]])));
    return g;
  };
  const double gap_rest = seam_gap();
  EXPECT_LE(gap_rest, r.bridged ? 0.0 : kSeamTol);

  const sim::LimbLayout& A = limbs[0];
  const int far = A.layers - 1;
  std::vector<Vec3> x0;
  for (int j = 0; j < A.per_layer; ++j) x0.push_back(world.state().x[A.particle(far, j)]);
  const double dt = scene->dt;
  double moved = 0;
  for (int k = 0; k < 2000; ++k) {
    const double t = (k + 1) * dt;
    double sn, cs;
    sim::det::sincos(sim::det::kPi * t, &sn, &cs);
    const Vec3 off{0, 0.015 * (1 - cs), 0.020 * sn};
    const Vec3 vel{0, 0.015 * sim::det::kPi * sn, 0.020 * sim::det::kPi * cs};
    sim::State& s = world.mutable_state();
    for (int j = 0; j < A.per_layer; ++j) {
      s.x[A.particle(far, j)] = x0[j] + off;
      s.v[A.particle(far, j)] = vel;
    }
    const sim::StepResult sr = world.step(sim::InputFrame{});
    ASSERT_TRUE(sr.stable) << "step " << k << ": " << sr.stability.reason << " " << sr.stability.value;
  }
  std::vector<Vec3> a1;
  world.skinned_vertices(0, a1);
  for (uint32_t v : r.seam[0][0]) moved = std::max(moved, norm(a1[v] - a0.vertices[v]));
  const double gap_moved = seam_gap();
  EXPECT_LE(gap_moved, r.bridged ? 0.0 : kSeamTol);
  EXPECT_GT(moved, 0.002);  // the seam itself moved by millimetres
  // By position: in motion the bridged seam's slit has opened, so its two copies of every splitting
  // vertex are apart and only the shared points weld.
  const sim::MeshTopology t = joined_topology(world.state());
  EXPECT_EQ(t.euler, -1);
  EXPECT_EQ(t.boundary_loops, 3u);
  EXPECT_TRUE(t.manifold());
  EXPECT_TRUE(t.consistently_oriented());
  EXPECT_EQ(t.components, 1u);
  std::printf("[ numbers  ] motion (%s): seam gap at rest %.3g mm, after 2 s %.3g mm, seam moved up to %.2f mm, "
              "join vertex shift %.3g mm; after 2 s min normal agreement %.3f, min dihedral cos %.3f\n",
              r.bridged ? "bridged" : "merged", gap_rest * 1e3, gap_moved * 1e3, moved * 1e3, r.join.max_vertex_shift_mm,
              min_normal_agreement(world.state()), min_dihedral_cos(world.state()));
}

TEST(SplitJoin, SeamStaysClosedInMotion) { seam_in_motion(merged()); }
TEST(SplitJoin, BridgedSeamStaysClosedInMotion) { seam_in_motion(sim::SplitJoinOptions{}); }

}  // namespace
