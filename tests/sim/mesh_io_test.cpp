#include "sim/mesh_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sim/error.hpp"
#include "sim/tube.hpp"

namespace {

using sim::TriMesh;
using sim::Vec3;

std::string temp(const std::string& name) { return testing::TempDir() + "staplesim_mesh_io_" + name; }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

TriMesh small_tube() {
  sim::TubeParams p;
  p.segments_around = 24;
  p.segments_along = 10;
  p.irregularity = 0.5;
  p.radius_noise = 0.02;
  p.seed = 3;
  return sim::make_tube(p);
}

// Maps every vertex of `got` to the vertex of `want` at the same place (within tol); fails if the
// map is not a bijection. Returns the map and the largest distance.
std::vector<uint32_t> match(const TriMesh& got, const TriMesh& want, double tol, double* max_dist) {
  std::vector<uint32_t> map(got.vertices.size(), UINT32_MAX);
  std::vector<bool> used(want.vertices.size(), false);
  *max_dist = 0;
  for (size_t i = 0; i < got.vertices.size(); ++i) {
    double best = 1e300;
    uint32_t bj = 0;
    for (size_t j = 0; j < want.vertices.size(); ++j) {
      const double d = norm(got.vertices[i] - want.vertices[j]);
      if (d < best) {
        best = d;
        bj = static_cast<uint32_t>(j);
      }
    }
    EXPECT_LE(best, tol) << "vertex " << i;
    EXPECT_FALSE(used[bj]) << "two vertices map to " << bj;
    used[bj] = true;
    map[i] = bj;
    *max_dist = std::max(*max_dist, best);
  }
  return map;
}

// Same triangles with the same orientation (any rotation of the corners), in any order.
void expect_same_triangles(const TriMesh& got, const TriMesh& want, const std::vector<uint32_t>& map) {
  auto canon = [](sim::Tri t) {
    while (t[0] != std::min({t[0], t[1], t[2]})) t = {t[1], t[2], t[0]};
    return t;
  };
  std::vector<sim::Tri> a, b;
  for (const sim::Tri& t : got.triangles) a.push_back(canon({map[t[0]], map[t[1]], map[t[2]]}));
  for (const sim::Tri& t : want.triangles) b.push_back(canon(t));
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
}

// Files are written in mm and stored as floats: 1e-7 relative of 60 mm is 6e-9 m.
constexpr double kFloatTol = 1e-8;

TEST(MeshIo, OnlyObjStlPlyImportersRegistered) {
  const std::vector<std::string> want{"obj", "ply", "stl"};
  EXPECT_EQ(sim::mesh_import_extensions(), want);
}

TEST(MeshIo, ObjRoundTrip) {
  const TriMesh m = small_tube();
  const std::string path = temp("rt.obj");
  sim::save_mesh(path, {{"limb_a", &m}}, 1e3);
  const std::string text = slurp(path);
  EXPECT_NE(text.find("g limb_a"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(temp("rt.mtl")));  // no material file beside it
  const TriMesh r = sim::load_mesh(path, 1e-3);
  ASSERT_EQ(r.vertices.size(), m.vertices.size());
  ASSERT_EQ(r.triangles.size(), m.triangles.size());
  double d;
  expect_same_triangles(r, m, match(r, m, kFloatTol, &d));
  EXPECT_LE(d, kFloatTol);
}

TEST(MeshIo, PlyRoundTrip) {
  const TriMesh m = small_tube();
  const std::string path = temp("rt.ply");
  sim::save_mesh(path, {{"limb_a", &m}}, 1e3);
  EXPECT_EQ(slurp(path).rfind("ply\nformat ascii", 0), 0u);
  const TriMesh r = sim::load_mesh(path, 1e-3);
  ASSERT_EQ(r.vertices.size(), m.vertices.size());
  ASSERT_EQ(r.triangles.size(), m.triangles.size());
  double d;
  expect_same_triangles(r, m, match(r, m, kFloatTol, &d));
}

TEST(MeshIo, AsciiStlIsWelded) {
  // STL repeats every corner of every facet: only the weld brings back the shared vertices.
  const TriMesh m = small_tube();
  std::ostringstream s;
  s.precision(9);
  s << "solid tube\n";
  for (const sim::Tri& t : m.triangles) {
    const Vec3 n = normalized(cross(m.vertices[t[1]] - m.vertices[t[0]], m.vertices[t[2]] - m.vertices[t[0]]));
    s << " facet normal " << n.x << " " << n.y << " " << n.z << "\n  outer loop\n";
    for (uint32_t i : t) s << "   vertex " << m.vertices[i].x * 1e3 << " " << m.vertices[i].y * 1e3 << " " << m.vertices[i].z * 1e3 << "\n";
    s << "  endloop\n endfacet\n";
  }
  s << "endsolid tube\n";
  const std::string path = temp("tube.stl");
  write(path, s.str());
  const TriMesh r = sim::load_mesh(path, 1e-3);
  EXPECT_EQ(r.vertices.size(), m.vertices.size());  // 3 * 480 corners welded back to 264
  ASSERT_EQ(r.triangles.size(), m.triangles.size());
  double d;
  expect_same_triangles(r, m, match(r, m, kFloatTol, &d));
}

TEST(MeshIo, MemoryEqualsFile) {
  const TriMesh m = small_tube();
  const std::string path = temp("mem.obj");
  sim::save_mesh(path, {{"t", &m}}, 1e3);
  const TriMesh a = sim::load_mesh(path, 1e-3);
  const TriMesh b = sim::load_mesh_from_memory(slurp(path), "anything/else.OBJ", 1e-3);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]);
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(MeshIo, ScaleApplied) {
  const std::string obj = "v 0 0 0\nv 10 0 0\nv 0 20 0\nf 1 2 3\n";
  const TriMesh m = sim::load_mesh_from_memory(obj, "t.obj", 1e-3);
  ASSERT_EQ(m.vertices.size(), 3u);
  EXPECT_DOUBLE_EQ(m.vertices[1].x, 0.01);
  EXPECT_DOUBLE_EQ(m.vertices[2].y, 0.02);
  EXPECT_EQ(m.triangles.size(), 1u);
}

TEST(MeshIo, SeveralMeshesMergedAndNamed) {
  const TriMesh a = small_tube();
  sim::TubeParams p;
  p.segments_around = 8;
  p.segments_along = 3;
  TriMesh b = sim::make_tube(p);
  for (Vec3& v : b.vertices) v.x += 0.1;  // apart, so nothing welds across
  const std::string path = temp("two.obj");
  sim::save_mesh(path, {{"limb a", &a}, {"limb_b", &b}}, 1e3);
  const std::string text = slurp(path);
  EXPECT_NE(text.find("g limb_a"), std::string::npos);  // white space replaced
  EXPECT_NE(text.find("g limb_b"), std::string::npos);
  const TriMesh r = sim::load_mesh(path, 1e-3);
  EXPECT_EQ(r.vertices.size(), a.vertices.size() + b.vertices.size());
  EXPECT_EQ(r.triangles.size(), a.triangles.size() + b.triangles.size());
}

void expect_input_error(const std::function<void()>& f, const std::string& file, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << "no InputError for " << file;
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(MeshIo, Errors) {
  const std::string missing = temp("does_not_exist.obj");
  expect_input_error([&] { sim::load_mesh(missing); }, missing, "not found");

  // Other formats are refused by name, whatever their content.
  const std::string dae = temp("scene.dae");
  write(dae, "<?xml version=\"1.0\"?><COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\"></COLLADA>");
  expect_input_error([&] { sim::load_mesh(dae); }, dae, "unsupported mesh format \".dae\"");
  const std::string off = temp("m.off");
  write(off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_input_error([&] { sim::load_mesh(off); }, off, "unsupported mesh format \".off\"");
  expect_input_error([&] { sim::load_mesh_from_memory("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "x.off"); }, "x.off",
                     "expected .obj, .stl or .ply");
  expect_input_error([&] { sim::load_mesh_from_memory("v 0 0 0\n", "noext"); }, "noext", "no extension");

  // A Collada document that claims to be an OBJ is not parsed as Collada (that reader is gone).
  expect_input_error([&] { sim::load_mesh_from_memory(slurp(dae), "fake.obj"); }, "fake.obj", "no triangles");

  const std::string dir = temp("dir.obj");
  std::filesystem::create_directories(dir);
  expect_input_error([&] { sim::load_mesh(dir); }, dir, "directory");

  expect_input_error([&] { sim::load_mesh_from_memory("", "e.obj"); }, "e.obj", "empty");
  expect_input_error([&] { sim::load_mesh_from_memory("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "pts.obj"); }, "pts.obj",
                     "no triangles");
  expect_input_error([&] { sim::load_mesh_from_memory("v 0 0 0\nv 1 0 0\nl 1 2\n", "line.obj"); }, "line.obj", "no triangles");
  expect_input_error([&] { sim::load_mesh_from_memory("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "deg.obj"); },
                     "deg.obj", "degenerate");
  expect_input_error([&] { sim::load_mesh_from_memory("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "nan.obj"); },
                     "nan.obj", "non-finite");
  expect_input_error([&] { sim::load_mesh_from_memory("garbage \x01\x02\x03", "g.stl"); }, "g.stl", "cannot read the file as .stl");
  expect_input_error([&] { sim::load_mesh_from_memory("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "s.obj", 0.0); },
                     "s.obj", "scale");

  // Output formats: only .obj and .ply; nothing is left behind on refusal.
  const TriMesh m = small_tube();
  const std::string stl = temp("out.stl");
  expect_input_error([&] { sim::save_mesh(stl, {{"t", &m}}); }, stl, "expected .obj or .ply");
  EXPECT_FALSE(std::filesystem::exists(stl));
  const std::string dae_out = temp("out.dae");
  expect_input_error([&] { sim::save_mesh(dae_out, {{"t", &m}}); }, dae_out, "unsupported output format");
  const TriMesh empty;
  const std::string e_out = temp("empty.obj");
  expect_input_error([&] { sim::save_mesh(e_out, {{"t", &empty}}); }, e_out, "empty mesh");
  expect_input_error([&] { sim::save_mesh(e_out, {}); }, e_out, "nothing to write");
  const std::string bad_dir = temp("no/such/dir/x.obj");
  expect_input_error([&] { sim::save_mesh(bad_dir, {{"t", &m}}); }, bad_dir, "cannot open");
}

TEST(MeshIo, WeldExactDuplicates) {
  TriMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}, {3, 4, 5}};
  const TriMesh w = sim::weld(m, 0);
  ASSERT_EQ(w.vertices.size(), 4u);
  // Representatives keep their first-occurrence order.
  EXPECT_EQ(w.vertices[0], (Vec3{0, 0, 0}));
  EXPECT_EQ(w.vertices[1], (Vec3{1, 0, 0}));
  EXPECT_EQ(w.vertices[2], (Vec3{0, 1, 0}));
  EXPECT_EQ(w.vertices[3], (Vec3{1, 1, 0}));
  EXPECT_EQ(w.triangles, (std::vector<sim::Tri>{{0, 1, 2}, {1, 3, 2}}));
}

TEST(MeshIo, WeldWithToleranceDropsDegenerate) {
  TriMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1 + 4e-7, 0, 0}, {1, 1, 0}, {0, 1 - 4e-7, 3e-7}, {0.5, 0, 0}};
  m.triangles = {{0, 1, 2}, {3, 4, 5}, {1, 3, 6}};
  // Within 1e-6 the near copies merge; the sliver (1, 3, 6) collapses to two vertices and goes.
  const TriMesh w = sim::weld(m, 1e-6);
  ASSERT_EQ(w.vertices.size(), 5u);
  EXPECT_EQ(w.triangles, (std::vector<sim::Tri>{{0, 1, 2}, {1, 3, 2}}));
  EXPECT_EQ(w.vertices[1], (Vec3{1, 0, 0}));  // the representative keeps its own coordinates
  // Below the distance nothing merges.
  EXPECT_EQ(sim::weld(m, 1e-7).vertices.size(), 7u);
  EXPECT_THROW(sim::weld(m, -1), sim::InputError);
}

TEST(MeshIo, WeldIsIdempotentOnTube) {
  const TriMesh m = small_tube();
  const TriMesh w = sim::weld(m, 1e-9);
  ASSERT_EQ(w.vertices.size(), m.vertices.size());
  for (size_t i = 0; i < m.vertices.size(); ++i) EXPECT_EQ(w.vertices[i], m.vertices[i]);
  EXPECT_EQ(w.triangles, m.triangles);
}

}  // namespace
