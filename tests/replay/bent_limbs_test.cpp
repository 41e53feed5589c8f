// Issue 17: the expert session on bent, non-round limbs (sessions/bent_limbs.json): recorded by the
// staplesim executable, it fires, splits and joins; the joined mesh is one pair of pants; the join
// moves no mesh vertex by 1.5 mm or more (the bridged seam); `staplesim replay` verifies it bit for
// bit.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "../cli/cli_helpers.hpp"
#include "replay/session_replay.hpp"
#include "sim/mesh_topology.hpp"
#include "sim/skinning.hpp"
#include "sim/split_join.hpp"
#include "sim/world.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<std::pair<std::string, std::string>> events(const std::string& db) {
  std::vector<std::pair<std::string, std::string>> out;
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return out;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(h, "SELECT kind, payload FROM events ORDER BY step, rowid", -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto* k = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
      const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
      out.emplace_back(k ? k : "", p ? p : "");
    }
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

std::vector<std::pair<int64_t, std::string>> event_steps(const std::string& db) {
  std::vector<std::pair<int64_t, std::string>> out;
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return out;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(h, "SELECT step, kind FROM events ORDER BY step, rowid", -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto* k = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
      out.emplace_back(sqlite3_column_int64(st, 0), k ? k : "");
    }
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

// The two joined meshes as one surface at firing: vertices welded where their bindings are identical
// (the seam vertices the two limbs share, and the bridged seam's copies of B's vertices in A): the
// combinatorial surface, whatever the distances (the bridged seam's two copies of a splitting vertex
// are a kerf, 0.1 mm, apart at firing).
sim::MeshTopology joined_by_binding(const sim::State& s) {
  sim::TriMesh m;
  std::map<std::tuple<int, uint32_t, double, double, double>, uint32_t> first;
  for (const sim::SkinnedMesh& sm : s.meshes) {
    std::vector<sim::Vec3> x;
    sim::skin(s, sm, x);
    std::vector<uint32_t> id(sm.bindings.size());
    for (size_t v = 0; v < sm.bindings.size(); ++v) {
      const sim::Binding& b = sm.bindings[v];
      const auto key = std::make_tuple(static_cast<int>(b.kind), b.element, b.u, b.v, b.h);
      const auto it = first.find(key);
      if (it != first.end()) {
        id[v] = it->second;
      } else {
        id[v] = static_cast<uint32_t>(m.vertices.size());
        first.emplace(key, id[v]);
        m.vertices.push_back(x[v]);
      }
    }
    for (const sim::Tri& f : sm.triangles) m.triangles.push_back({id[f[0]], id[f[1]], id[f[2]]});
  }
  return sim::analyze_topology(m);
}

TEST(BentLimbs, ExpertSessionFiresJoinsAndReplaysBitForBit) {
  const std::string db = testing::TempDir() + "/bent_limbs_" + std::to_string(getpid()) + ".db";
  for (const char* s : {"", "-wal", "-shm"}) fs::remove(db + s);
  // The shipped expert trajectory, addressed to this scene (a trajectory names the scene it was made for).
  json traj = json::parse(clitest::slurp(clitest::kSrc + "/sessions/expert.trajectory.json"));
  traj["scene"] = "bent_limbs";
  const std::string traj_path = testing::TempDir() + "/bent_limbs_expert_" + std::to_string(getpid()) + ".json";
  std::ofstream(traj_path) << traj.dump();
  const auto rec = clitest::run("record --scene " + clitest::kSrc + "/sessions/bent_limbs.json --input " + traj_path +
                                " --out " + db);
  ASSERT_EQ(rec.code, 0) << rec.out << rec.err;
  std::printf("[bent] %s", rec.out.c_str());

  // Events by kind (the trajectory's timing may change).
  int fires = 0, splits = 0, joins = 0;
  json join;
  for (const auto& [kind, payload] : events(db)) {
    fires += kind == "fire";
    splits += kind == "split";
    if (kind == "join") {
      ++joins;
      join = json::parse(payload);
    }
    if (kind == "fire" || kind == "split" || kind == "join" || kind == "fire-refused")
      std::printf("[bent] %-12s %s\n", kind.c_str(), payload.c_str());
  }
  EXPECT_EQ(fires, 1);
  EXPECT_EQ(splits, 1);
  ASSERT_EQ(joins, 1);
  ASSERT_TRUE(join.contains("max_vertex_shift_mm"));
  EXPECT_EQ(join.value("seam", ""), "bridged");  // the default seam, named in the event
  const double shift = join["max_vertex_shift_mm"];
  std::printf("[bent] join: max_vertex_shift_mm %.3f, max_shift_mm %.3f\n", shift, join["max_shift_mm"].get<double>());
  EXPECT_GE(shift, 0.0);
  EXPECT_GE(shift, join["max_shift_mm"].get<double>());
  EXPECT_LT(shift, 1.5);  // issue 17's must-show, on the recorded event

  // Issue 17 asks for < 1.5 mm. The recorded join (the default, bridged seam) moves nothing: it binds
  // every rebound vertex where it is and closes the gap between the two limbs' cut edges with new
  // triangles. The state at the fire step, joined again on copies with each seam: the bridged one
  // reproduces the event; the seams that identify the two limbs' seam points (the paper's, and the
  // one at the cut lines) cannot go below half the distance of the two split end vertices.
  {
    int64_t fire_step = -1;
    for (const auto& [step, kind] : event_steps(db))
      if (kind == "join") fire_step = step;
    ASSERT_GE(fire_step, 0);
    replay::Replayer rp(db);
    auto w = rp.world_at(fire_step);
    const sim::State& s0 = w->state();
    const std::vector<sim::LimbLayout>& L = w->limbs();
    sim::FireRequest f;
    f.limb_a = join["limb_a"];
    f.limb_b = join["limb_b"];
    f.layers_cut = join["layers_cut"];
    f.jc_a = join["jc_a"];
    f.jc_b = join["jc_b"];
    // Distance between the two limbs' cut lines (midpoints of the cut links) per cut layer, and one
    // layer beyond (the split end lies half a row past the last cut layer): the bridge's width.
    for (int i = 0; i <= f.layers_cut && i < L[f.limb_a].layers; ++i) {
      const sim::LimbLayout &A = L[f.limb_a], &B = L[f.limb_b];
      const sim::Vec3 ma = 0.5 * (s0.x[A.particle(i, f.jc_a)] + s0.x[A.particle(i, f.jc_a + 1)]);
      const sim::Vec3 mb = 0.5 * (s0.x[B.particle(i, f.jc_b)] + s0.x[B.particle(i, f.jc_b + 1)]);
      std::printf("[bent] layer %2d: cut lines %.2f mm apart\n", i, 1e3 * sim::norm(ma - mb));
    }
    std::array<std::vector<sim::Vec3>, 2> before;
    for (int l = 0; l < 2; ++l) sim::skin(s0, s0.meshes[l], before[l]);
    struct Placement {
      const char* name;
      bool bridge, at_cut;
    };
    for (const Placement pl : {Placement{"bridged (default)", true, false}, Placement{"merged", false, false},
                               Placement{"merged at the cut lines", false, true}}) {
      sim::SplitJoinOptions opt;
      opt.bridge = pl.bridge;
      opt.seam_at_cut = pl.at_cut;
      sim::State s = s0;
      const sim::SplitJoinResult r = sim::split_and_join(s, L, f, opt);
      EXPECT_EQ(r.bridged, pl.bridge);
      const uint32_t ea = r.seam[0][0].back(), eb = r.seam[1][0].back();
      ASSERT_LT(ea, before[0].size());
      ASSERT_LT(eb, before[1].size());
      const double end_half = 0.5e3 * sim::norm(before[0][ea] - before[1][eb]);
      std::printf("[bent] %-24s max_vertex_shift %.3f mm, max_shift %.3f mm, split end vertices %.2f mm apart at "
                  "firing, inserted %d, triangles added %d, merged %d\n",
                  pl.name, r.join.max_vertex_shift_mm, r.join.max_shift_mm, 2 * end_half, r.join.vertices_inserted[0],
                  r.join.triangles_added[0], r.join.seam_points_merged);
      if (pl.bridge) {
        // The recorded join, to the event's rounding; the must-show: under 1.5 mm (measured 0.050: the half kerf).
        EXPECT_NEAR(r.join.max_vertex_shift_mm, shift, 1e-3);
        EXPECT_NEAR(r.join.max_shift_mm, join["max_shift_mm"].get<double>(), 1e-3);
        EXPECT_LT(r.join.max_vertex_shift_mm, 1.5);
        EXPECT_EQ(r.join.seam_points_merged, 0);
        EXPECT_GT(r.join.triangles_added[0], 0);
        // B's seam vertices in A's mesh are bound exactly as B's own.
        for (int side = 0; side < 2; ++side) {
          ASSERT_EQ(r.bridge_copy[side].size(), r.seam[1][side].size());
          for (size_t k = 0; k < r.seam[1][side].size(); ++k) {
            const sim::Binding& a = s.meshes[0].bindings[r.bridge_copy[side][k]];
            const sim::Binding& b = s.meshes[1].bindings[r.seam[1][side][k]];
            EXPECT_TRUE(a.kind == b.kind && a.element == b.element && a.u == b.u && a.v == b.v && a.h == b.h);
          }
        }
      } else {
        // Identifying the two limbs' seam points moves one split end vertex by half their distance.
        EXPECT_GE(r.join.max_vertex_shift_mm, end_half - 1e-9);
        EXPECT_GT(end_half, 1.5);
      }
      // Every vertex is bound to something alive.
      for (const sim::SkinnedMesh& m : s.meshes)
        for (const sim::Binding& b : m.bindings) {
          if (b.kind == sim::BindKind::Quad) {
            ASSERT_LT(b.element, s.quads.size());
            EXPECT_TRUE(s.quads[b.element].alive());
          } else {
            ASSERT_LT(b.element, s.cubes.size());
          }
        }
      const sim::MeshTopology t = joined_by_binding(s);
      EXPECT_EQ(t.components, 1u) << pl.name;
      EXPECT_EQ(t.euler, -1) << pl.name;
      EXPECT_EQ(t.boundary_loops, 3u) << pl.name;
      EXPECT_TRUE(t.manifold()) << pl.name;
      EXPECT_TRUE(t.consistently_oriented()) << pl.name;
    }
  }

  // The joined mesh at the end of the session: one component, a pair of pants.
  {
    replay::Replayer rp(db);
    auto w = rp.world_at(rp.recorded_steps());
    std::vector<sim::TriMesh> m(2);
    for (size_t l = 0; l < 2; ++l) {
      w->skinned_vertices(l, m[l].vertices);
      m[l].triangles = w->state().meshes[l].triangles;
    }
    const sim::MeshTopology t = sim::analyze_topology(sim::weld_vertices(sim::concatenate({&m[0], &m[1]}), 1e-9));
    std::printf("[bent] joined mesh: chi %ld, %zu boundary loops, %zu components, manifold %d\n", t.euler,
                t.boundary_loops, t.components, t.manifold());
    EXPECT_EQ(t.components, 1u);
    EXPECT_EQ(t.euler, -1);
    EXPECT_EQ(t.boundary_loops, 3u);
    EXPECT_TRUE(t.manifold());
    EXPECT_TRUE(t.consistently_oriented());
  }

  const auto rep = clitest::run("replay " + db);
  EXPECT_EQ(rep.code, 0) << rep.out << rep.err;
  EXPECT_NE(rep.out.find("bit-for-bit"), std::string::npos) << rep.out;
  for (const char* s : {"", "-wal", "-shm"}) fs::remove(db + s);
  fs::remove(traj_path);
}

}  // namespace

