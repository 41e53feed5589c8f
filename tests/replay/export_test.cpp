// `staplesim export DB --time T --out F.obj|.ply [--grid]` (issue 6) on the recorded expert session:
// at t = 0 the exported meshes are the input meshes; after the join the two limbs, welded at their
// coincident seam vertices, are one pair of pants; --grid writes one line element per alive ring-1
// link at the particle positions. The files are read back with a small parser of what assimp writes
// (vertex order and face order as written), not with assimp itself.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "replay/session_replay.hpp"
#include "sim/mesh_io.hpp"
#include "sim/mesh_topology.hpp"
#include "sim/scene.hpp"
#include "sim/world.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"

namespace {

namespace fs = std::filesystem;
using sim::Vec3;
using vistest::expert_session;

// assimp writes float32 coordinates (9 significant digits, so each float exactly); the skinning
// reproduces the rest mesh to ~1e-12 m. |coordinate| <= 150 mm here, where one float ulp is
// 2^-16 mm = 1.5e-5 mm and rounding costs at most half of it: 1e-4 mm leaves a factor 13.
constexpr double kTolMm = 1e-4;

// One named group of a written file: its faces (triangles) and line elements as 0-based indices
// into the file's vertex list (OBJ indices are global to the file).
struct Group {
  std::vector<sim::Tri> tris;
  std::vector<std::array<uint32_t, 2>> lines;
};
struct MeshFile {
  std::vector<Vec3> v;  // as written (mm)
  std::vector<std::string> order;  // group names in file order
  std::map<std::string, Group> groups;
};

uint32_t obj_index(const std::string& tok, size_t nv) {
  const long i = std::stol(tok.substr(0, tok.find('/')));  // "12//12" -> 12
  EXPECT_GT(i, 0) << tok;
  EXPECT_LE(static_cast<size_t>(i), nv) << tok;
  return static_cast<uint32_t>(i - 1);
}

MeshFile parse_obj(const std::string& path) {
  MeshFile f;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::string line, cur = "";
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string k;
    ss >> k;
    if (k == "v") {
      Vec3 p;
      ss >> p.x >> p.y >> p.z;
      f.v.push_back(p);
    } else if (k == "g" || k == "o") {
      ss >> cur;
      if (!f.groups.count(cur)) f.order.push_back(cur);
      f.groups[cur];
    } else if (k == "f" || k == "l") {
      std::vector<uint32_t> ix;
      std::string t;
      while (ss >> t) ix.push_back(obj_index(t, f.v.size()));
      if (!f.groups.count(cur)) f.order.push_back(cur);
      if (k == "f" && ix.size() == 3) f.groups[cur].tris.push_back({ix[0], ix[1], ix[2]});
      else if (k == "l" && ix.size() == 2) f.groups[cur].lines.push_back({ix[0], ix[1]});
      else ADD_FAILURE() << path << ": unexpected element '" << line << "'";
    }
  }
  return f;
}

// ASCII PLY as assimp writes it: "element vertex N" (x y z ...), "element face M" (list of
// indices: 3 for triangles, 2 for line elements). One group "" holding everything.
MeshFile parse_ply(const std::string& path) {
  MeshFile f;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::string line;
  size_t nv = 0, nf = 0;
  int vprops = 0;
  bool in_vertex = false;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream ss(line);
    std::string a, b;
    ss >> a >> b;
    if (a == "element") {
      in_vertex = b == "vertex";
      if (b == "vertex") ss >> nv;
      if (b == "face") ss >> nf;
    } else if (a == "property" && in_vertex) {
      ++vprops;
    }
  }
  EXPECT_GE(vprops, 3);
  for (size_t i = 0; i < nv && std::getline(in, line); ++i) {
    std::istringstream ss(line);
    Vec3 p;
    ss >> p.x >> p.y >> p.z;
    f.v.push_back(p);
  }
  Group& g = f.groups[""];
  f.order.push_back("");
  for (size_t i = 0; i < nf && std::getline(in, line); ++i) {
    std::istringstream ss(line);
    int n = 0;
    ss >> n;
    std::vector<uint32_t> ix(n);
    for (int k = 0; k < n; ++k) ss >> ix[k];
    if (n == 3) g.tris.push_back({ix[0], ix[1], ix[2]});
    else if (n == 2) g.lines.push_back({ix[0], ix[1]});
    else ADD_FAILURE() << path << ": face with " << n << " indices";
  }
  EXPECT_EQ(f.v.size(), nv);
  return f;
}

// A group as a mesh of its own (only the vertices it uses, first use first), in metres.
sim::TriMesh group_mesh(const MeshFile& f, const Group& g) {
  sim::TriMesh m;
  std::map<uint32_t, uint32_t> re;
  for (const sim::Tri& t : g.tris) {
    sim::Tri u{};
    for (int k = 0; k < 3; ++k) {
      auto it = re.find(t[k]);
      if (it == re.end()) {
        it = re.emplace(t[k], static_cast<uint32_t>(m.vertices.size())).first;
        m.vertices.push_back(f.v[t[k]] * 1e-3);
      }
      u[k] = it->second;
    }
    m.triangles.push_back(u);
  }
  return m;
}

// Largest distance (mm) between corresponding corners of the written triangles and the expected
// mesh (positions in metres), triangle by triangle in order; -1 if the counts differ.
double max_corner_error_mm(const MeshFile& f, const std::vector<sim::Tri>& written, size_t first,
                           const std::vector<Vec3>& pos, const std::vector<sim::Tri>& tris) {
  if (written.size() < first + tris.size()) return -1;
  double e = 0;
  for (size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) e = std::max(e, sim::norm(f.v[written[first + t][k]] - pos[tris[t][k]] * 1e3));
  return e;
}

std::string out_file(const std::string& name) {
  const std::string p = testing::TempDir() + "/vis_export_" + std::to_string(getpid()) + "_" + name;
  fs::remove(p);
  return p;
}

std::string time_arg(int64_t step, double dt) {
  char b[64];
  std::snprintf(b, sizeof b, " --time %.6f", step * dt);
  return b;
}

// The input mesh files themselves, read as written (mm, the limb's own frame), placed as the scene
// places them: world = position + rotate(orientation, local).
std::vector<Vec3> placed_input_vertices(const sim::LimbSpec& spec, const MeshFile& local) {
  std::vector<Vec3> v;
  for (const Vec3& p : local.v) v.push_back(spec.position + sim::rotate(spec.orientation, p * spec.mesh_scale));
  return v;
}

// Per-corner error (mm) of the written triangles against the expected positions, less an allowed
// extra per expected vertex (mm); returns the largest excess over kTolMm (<= 0: all within) and
// counts the corners whose plain error exceeds kTolMm.
struct CornerCheck {
  double max_err = 0, max_excess = -1e300;
  size_t over_tol = 0;  // corners with error > kTolMm (allowed only where extra > 0)
  bool count_ok = false;
};
CornerCheck check_corners(const MeshFile& f, const std::vector<sim::Tri>& written, size_t first, const std::vector<Vec3>& pos,
                          const std::vector<sim::Tri>& tris, const std::vector<double>& extra_mm) {
  CornerCheck c;
  c.count_ok = written.size() >= first + tris.size();
  if (!c.count_ok) return c;
  for (size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const double e = sim::norm(f.v[written[first + t][k]] - pos[tris[t][k]] * 1e3);
      c.max_err = std::max(c.max_err, e);
      c.max_excess = std::max(c.max_excess, e - kTolMm - extra_mm[tris[t][k]]);
      c.over_tol += e > kTolMm;
    }
  return c;
}

// t = 0: both limbs as in the input files (sessions/meshes/limb_a.obj, limb_b.obj), triangles in the
// same order and orientation, through OBJ and PLY. Two comparisons:
//  - the file against the skinned mesh at t = 0 (what export is responsible for): every corner
//    within kTolMm;
//  - the file against the input meshes: within kTolMm plus the skinning's documented bound for a
//    vertex that bulges past the particle circle by e (tests/sim/skinning_test.cpp: it may fall in
//    the wedge outside a convex quad edge that no (u, v) in [0, 1]^2 reaches, and then misses by at
//    most e sin(pi / C)); inside the circle the skinning is exact to rounding (~1e-12 m). At most
//    1 % of the vertices may use that allowance.
TEST(ExportCli, RestExportReproducesTheInputMeshes) {
  const vistest::ExpertSession& s = expert_session();
  const auto scene = vistest::default_scene();
  ASSERT_EQ(scene->limbs.size(), 2u);
  const sim::World w(scene);  // the rest state, for the skinned positions and the limb layouts
  const std::string obj = out_file("rest.obj"), ply = out_file("rest.ply");
  const clitest::Result r1 = clitest::run("export " + s.full + " --time 0 --out " + obj);
  const clitest::Result r2 = clitest::run("export " + s.full + " --time 0 --out " + ply);
  ASSERT_EQ(r1.code, 0) << r1.out << r1.err;
  ASSERT_EQ(r2.code, 0) << r2.out << r2.err;
  EXPECT_NE(r1.out.find("exported 2 meshes at t = 0.000 s (step 0)"), std::string::npos) << r1.out;
  const MeshFile f = parse_obj(obj), p = parse_ply(ply);
  ASSERT_EQ(f.order, (std::vector<std::string>{"A", "B"}));
  size_t ply_first = 0;
  double worst_skinned = 0;
  for (size_t l = 0; l < 2; ++l) {
    const sim::LimbSpec& spec = scene->limbs[l];
    const sim::LimbLayout& lay = w.limbs()[l];
    const MeshFile in = parse_obj((fs::path(vistest::scene_path()).parent_path() / spec.mesh_file).string());
    ASSERT_EQ(in.groups.size(), 1u) << spec.mesh_file;
    const std::vector<sim::Tri>& in_tris = in.groups.begin()->second.tris;
    const std::vector<Vec3> in_pos = placed_input_vertices(spec, in);
    const Group& g = f.groups.at(spec.name);
    ASSERT_EQ(g.tris.size(), in_tris.size()) << spec.name;
    EXPECT_TRUE(g.lines.empty());
    ASSERT_EQ(w.state().meshes[l].triangles, in_tris) << spec.name << ": triangles not as in the input file";
    std::vector<Vec3> skinned;
    w.skinned_vertices(l, skinned);
    ASSERT_EQ(skinned.size(), in_pos.size());
    // The skinning's allowance per input vertex (mm), and how many vertices lie outside the circle.
    const double sin_half = std::sin(std::numbers::pi / lay.per_layer);
    std::vector<double> extra(in_pos.size(), 0.0), none(in_pos.size(), 0.0);
    size_t outside = 0, allowed = 0;
    for (size_t i = 0; i < in_pos.size(); ++i) {
      const Vec3 d = in_pos[i] - lay.origin;
      const double e = std::max(0.0, sim::norm(d - sim::dot(d, lay.axis) * lay.axis) - lay.radius);
      extra[i] = 1e3 * e * sin_half * (1 + 1e-9);
      outside += e > 0;
      allowed += sim::norm(skinned[i] - in_pos[i]) * 1e3 > kTolMm;
    }
    const CornerCheck sk_obj = check_corners(f, g.tris, 0, skinned, in_tris, none);
    const CornerCheck sk_ply = check_corners(p, p.groups.at("").tris, ply_first, skinned, in_tris, none);
    const CornerCheck in_obj = check_corners(f, g.tris, 0, in_pos, in_tris, extra);
    const CornerCheck in_ply = check_corners(p, p.groups.at("").tris, ply_first, in_pos, in_tris, extra);
    ply_first += in_tris.size();
    std::printf("[ numbers ] limb %s: %zu triangles, %zu input vertices (%zu outside the particle circle); file vs "
                "skinned t = 0: max %.3g mm (OBJ), %.3g mm (PLY); file vs input mesh: max %.3g mm (OBJ), %.3g mm (PLY), "
                "%zu vertices beyond %.0e mm (skinning wedge allowance)\n",
                spec.name.c_str(), in_tris.size(), in.v.size(), outside, sk_obj.max_err, sk_ply.max_err, in_obj.max_err,
                in_ply.max_err, allowed, kTolMm);
    for (const CornerCheck* c : {&sk_obj, &sk_ply, &in_obj, &in_ply}) ASSERT_TRUE(c->count_ok);
    EXPECT_LE(sk_obj.max_err, kTolMm);
    EXPECT_LE(sk_ply.max_err, kTolMm);
    EXPECT_LE(in_obj.max_excess, 0.0);
    EXPECT_LE(in_ply.max_excess, 0.0);
    EXPECT_LE(allowed, in_pos.size() / 100);
    worst_skinned = std::max({worst_skinned, sk_obj.max_err, sk_ply.max_err});
    // Each limb alone is an open tube: an annulus (chi 0, two boundary loops).
    const sim::MeshTopology t = sim::analyze_topology(group_mesh(f, g));
    EXPECT_EQ(t.euler, 0) << spec.name;
    EXPECT_EQ(t.boundary_loops, 2u) << spec.name;
    EXPECT_EQ(t.components, 1u) << spec.name;
  }
  EXPECT_EQ(p.groups.at("").tris.size(), ply_first);
  EXPECT_TRUE(p.groups.at("").lines.empty());
  EXPECT_GT(worst_skinned, 0);  // float32 in the file: not bit-exact, so the comparison is not vacuous
}

// After the join (the state one step after the fire): A and B, each indexed on its own and welded
// at vertices closer than 1e-4 mm (the seam vertices of the two limbs are the same positions, bound
// identically), are one connected, orientable, manifold surface with chi = -1 and three boundary
// loops: a pair of pants (the two far ends and the joined opening; see the split/join tests). The
// written positions are the replayed world's skinned vertices within kTolMm.
TEST(ExportCli, JoinedExportIsOnePairOfPants) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  const int64_t step = s.join_step + 1;
  const std::string obj = out_file("joined.obj");
  const clitest::Result r = clitest::run("export " + s.full + time_arg(step, s.dt) + " --out " + obj);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("(step " + std::to_string(step) + ")"), std::string::npos) << r.out;
  const MeshFile f = parse_obj(obj);
  ASSERT_EQ(f.order, (std::vector<std::string>{"A", "B"}));
  const sim::TriMesh a = group_mesh(f, f.groups.at("A")), b = group_mesh(f, f.groups.at("B"));

  replay::Replayer rp(s.full);
  const std::unique_ptr<sim::World> w = rp.world_at(step);
  double err = 0;
  for (size_t l = 0; l < 2; ++l) {
    std::vector<Vec3> pos;
    w->skinned_vertices(l, pos);
    const std::vector<sim::Tri>& tris = w->state().meshes[l].triangles;
    const Group& g = f.groups.at(w->scene().limbs[l].name);
    ASSERT_EQ(g.tris.size(), tris.size());
    err = std::max(err, max_corner_error_mm(f, g.tris, 0, pos, tris));
  }
  const int added = s.join["triangles_added"][0].get<int>() + s.join["triangles_added"][1].get<int>();
  const size_t rest_tris = vistest::default_scene()->rest_meshes[0].triangles.size() + vistest::default_scene()->rest_meshes[1].triangles.size();

  const sim::TriMesh both = sim::concatenate({&a, &b});
  const sim::MeshTopology apart = sim::analyze_topology(both);
  const sim::TriMesh welded = sim::weld_vertices(both, kTolMm * 1e-3);
  const sim::MeshTopology t = sim::analyze_topology(welded);
  const size_t merged = apart.vertices - t.vertices;
  std::printf("[ numbers ] joined export at step %" PRId64 ": %zu + %zu triangles (rest %zu, added %d by the conforming "
              "seam), max error vs the replayed skinning %.3g mm; apart: %zu components; welded: %zu vertices merged, "
              "chi %ld, %zu boundary loops, %zu components, manifold %d, oriented %d, genus %d\n",
              step, a.triangles.size(), b.triangles.size(), rest_tris, added, err, apart.components, merged, t.euler,
              t.boundary_loops, t.components, t.manifold(), t.consistently_oriented(), t.genus());
  EXPECT_LE(err, kTolMm);
  EXPECT_EQ(a.triangles.size() + b.triangles.size(), rest_tris + static_cast<size_t>(added));
  EXPECT_EQ(apart.components, 2u);
  EXPECT_GT(merged, 0u);
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.euler, -1);
  EXPECT_EQ(t.boundary_loops, 3u);
  EXPECT_TRUE(t.manifold());
  EXPECT_TRUE(t.consistently_oriented());
  EXPECT_EQ(t.genus(), 0);
  EXPECT_EQ(t.degenerate_triangles, 0u);

  // Before the fire, the same weld joins nothing: two separate annuli.
  const std::string obj0 = out_file("before.obj");
  ASSERT_EQ(clitest::run("export " + s.full + time_arg(s.join_step, s.dt) + " --out " + obj0).code, 0);
  const MeshFile f0 = parse_obj(obj0);
  const sim::TriMesh a0 = group_mesh(f0, f0.groups.at("A")), b0 = group_mesh(f0, f0.groups.at("B"));
  const sim::MeshTopology t0 = sim::analyze_topology(sim::weld_vertices(sim::concatenate({&a0, &b0}), kTolMm * 1e-3));
  EXPECT_EQ(t0.components, 2u);
  EXPECT_EQ(t0.euler, 0);
  EXPECT_EQ(t0.boundary_loops, 4u);
}

// --grid: one line element per alive ring-1 link, between the particles' positions. Expected count
// from the grids and the events alone: per limb L x C in-layer (closed rings) + (L - 1) x C
// cross-layer links; the split removes links_removed_by_ring[0] of them and the join adds
// seam_links_added. Checked at rest and after the join, through OBJ and PLY.
TEST(ExportCli, GridIsOneLinePerAliveStretchLink) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  const auto scene = vistest::default_scene();
  int64_t at_rest = 0;
  for (const sim::LimbSpec& l : scene->limbs) at_rest += l.layers * l.per_layer + (l.layers - 1) * l.per_layer;
  const int64_t after = at_rest - s.split["links_removed_by_ring"][0].get<int64_t>() + s.join["seam_links_added"].get<int64_t>();
  replay::Replayer rp(s.full);
  for (const int64_t step : {int64_t{0}, s.join_step + 1}) {
    const std::unique_ptr<sim::World> w = rp.world_at(step);
    const std::string obj = out_file("grid.obj"), ply = out_file("grid.ply");
    const clitest::Result r1 = clitest::run("export " + s.full + time_arg(step, s.dt) + " --grid --out " + obj);
    const clitest::Result r2 = clitest::run("export " + s.full + time_arg(step, s.dt) + " --grid --out " + ply);
    ASSERT_EQ(r1.code, 0) << r1.out << r1.err;
    ASSERT_EQ(r2.code, 0) << r2.out << r2.err;
    EXPECT_NE(r1.out.find("exported 3 meshes"), std::string::npos) << r1.out;
    const MeshFile f = parse_obj(obj), p = parse_ply(ply);
    ASSERT_EQ(f.order, (std::vector<std::string>{"A", "B", "particle_grid"}));
    const Group& g = f.groups.at("particle_grid");
    EXPECT_TRUE(g.tris.empty());
    const int64_t expected = step == 0 ? at_rest : after;
    // The alive ring-1 links of the replayed state, in creation order (the order written).
    std::vector<const sim::Link*> links;
    for (const sim::Link& lk : w->state().links)
      if (lk.alive && lk.ring == 1 && lk.kind != sim::LinkKind::Shear) links.push_back(&lk);
    std::printf("[ numbers ] step %" PRId64 ": %zu line elements in OBJ, %zu in PLY; expected %" PRId64
                " (alive ring-1 links in the state: %zu)\n",
                step, g.lines.size(), p.groups.at("").lines.size(), expected, links.size());
    EXPECT_EQ(static_cast<int64_t>(g.lines.size()), expected);
    EXPECT_EQ(static_cast<int64_t>(p.groups.at("").lines.size()), expected);
    ASSERT_EQ(links.size(), g.lines.size());
    const std::vector<Vec3>& x = w->state().x;
    double err = 0;
    std::set<std::pair<uint32_t, uint32_t>> seen;
    for (size_t k = 0; k < links.size(); ++k) {
      const Vec3 pa = f.v[g.lines[k][0]], pb = f.v[g.lines[k][1]];
      err = std::max({err, sim::norm(pa - x[links[k]->a] * 1e3), sim::norm(pb - x[links[k]->b] * 1e3)});
      seen.insert(std::minmax(g.lines[k][0], g.lines[k][1]));
    }
    EXPECT_LE(err, kTolMm);
    EXPECT_EQ(seen.size(), links.size());  // no line written twice
    if (step > 0) {  // the seam links are among them: lines between the two limbs
      int between = 0;
      for (const sim::Link* lk : links) between += w->particle_limb()[lk->a] != w->particle_limb()[lk->b];
      EXPECT_EQ(between, s.join["seam_links_added"].get<int>());
    }
  }
}

// A time after the end of the session is a usage error; nothing is written.
TEST(ExportCli, TimeAfterTheEndIsAUsageError) {
  const vistest::ExpertSession& s = expert_session();
  const std::string obj = out_file("late.obj");
  const clitest::Result r = clitest::run("export " + s.excerpt + " --time 1000 --out " + obj);
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("after the end of the session"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(obj));
}

}  // namespace
