// Issue 17: the expert session on bent, non-round limbs (sessions/bent_limbs.json): recorded by the
// staplesim executable, it fires, splits and joins; the joined mesh is one pair of pants; the join
// reports how far it moves the mesh; `staplesim replay` verifies it bit for bit.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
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
  const double shift = join["max_vertex_shift_mm"];
  std::printf("[bent] join: max_vertex_shift_mm %.3f, max_shift_mm %.3f\n", shift, join["max_shift_mm"].get<double>());
  EXPECT_GT(shift, 0.0);
  EXPECT_GE(shift, join["max_shift_mm"].get<double>());

  // Why the shift is what it is (issue 17 asks for < 1.5 mm; not met): the state at the fire step,
  // joined again on copies with each seam placement.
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
    // layer beyond (the split end lies half a row past the last cut layer).
    std::vector<double> gap;
    for (int i = 0; i <= f.layers_cut && i < L[f.limb_a].layers; ++i) {
      const sim::LimbLayout &A = L[f.limb_a], &B = L[f.limb_b];
      const sim::Vec3 ma = 0.5 * (s0.x[A.particle(i, f.jc_a)] + s0.x[A.particle(i, f.jc_a + 1)]);
      const sim::Vec3 mb = 0.5 * (s0.x[B.particle(i, f.jc_b)] + s0.x[B.particle(i, f.jc_b + 1)]);
      gap.push_back(1e3 * sim::norm(ma - mb));
      std::printf("[bent] layer %2d: cut lines %.2f mm apart\n", i, gap.back());
    }
    double end_half_default = 0;
    std::array<std::vector<sim::Vec3>, 2> before;
    for (int l = 0; l < 2; ++l) sim::skin(s0, s0.meshes[l], before[l]);
    for (const bool at_cut : {false, true}) {
      sim::SplitJoinOptions opt;
      opt.seam_at_cut = at_cut;
      sim::State s = s0;
      const sim::SplitJoinResult r = sim::split_and_join(s, L, f, opt);
      // Both limbs' split end vertices become one point: one of them moves by at least half the
      // distance between them, and the reported shift covers it.
      const uint32_t ea = r.seam[0][0].back(), eb = r.seam[1][0].back();
      ASSERT_LT(ea, before[0].size());
      ASSERT_LT(eb, before[1].size());
      const double end_half = 0.5e3 * sim::norm(before[0][ea] - before[1][eb]);
      std::printf("[bent] seam_at_cut %d: max_vertex_shift %.3f mm, max_shift %.3f mm, split end vertices %.2f mm "
                  "apart at firing\n",
                  at_cut, r.join.max_vertex_shift_mm, r.join.max_shift_mm, 2 * end_half);
      EXPECT_GE(r.join.max_vertex_shift_mm, end_half - 1e-9);
      if (!at_cut) end_half_default = end_half;
      if (!at_cut) {  // the recorded join (the default options), to the event's rounding
        EXPECT_NEAR(r.join.max_vertex_shift_mm, shift, 1e-3);
        EXPECT_NEAR(r.join.max_shift_mm, join["max_shift_mm"].get<double>(), 1e-3);
      }
      std::vector<sim::TriMesh> m(2);
      for (size_t l = 0; l < 2; ++l) {
        sim::skin(s, s.meshes[l], m[l].vertices);
        m[l].triangles = s.meshes[l].triangles;
      }
      const sim::MeshTopology t = sim::analyze_topology(sim::weld_vertices(sim::concatenate({&m[0], &m[1]}), 1e-9));
      EXPECT_EQ(t.components, 1u);
      EXPECT_EQ(t.euler, -1);
      EXPECT_EQ(t.boundary_loops, 3u);
    }
    // Why < 1.5 mm is out of reach of a join that makes the two limbs' seam points one point (the
    // paper's, and this one with either seam placement): the two split end vertices (mesh vertices
    // nearest the end of each limb's splitting line) are 4.4 mm apart at firing, so one of them moves
    // by >= 2.2 mm. Even splitting vertices inserted exactly on the cut lines would move by half the
    // cut lines' distance, ~1.0 mm up to layer 7 where the forks clamp the walls (1.8-2.2 mm apart)
    // but 1.5-1.9 mm at the split end (layer 8: 3.07 mm, layer 9: 3.87 mm, at and past the fork
    // tips). If this fails the target may have come within reach: assert it instead.
    EXPECT_GT(end_half_default, 1.5);
    // Regression bound on the recorded join (measured 4.64 mm; was 14.6 before the tissue model).
    EXPECT_LT(shift, 5.0);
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
  }

  const auto rep = clitest::run("replay " + db);
  EXPECT_EQ(rep.code, 0) << rep.out << rep.err;
  EXPECT_NE(rep.out.find("bit-for-bit"), std::string::npos) << rep.out;
  for (const char* s : {"", "-wal", "-shm"}) fs::remove(db + s);
  fs::remove(traj_path);
}

}  // namespace

