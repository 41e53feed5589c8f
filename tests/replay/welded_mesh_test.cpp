// Format 3 (issue 11): a session stores the welded limb meshes the simulator used (limb_meshes,
// exact doubles) and a replay builds its world from them, never through the mesh importer: the
// session verifies when the mesh files on disk are gone, and even when the embedded file copies are
// replaced by another valid mesh (which the importer would have turned into another grid).
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <unistd.h>

#include "record/checkpoint_codec.hpp"
#include "record/fingerprint.hpp"
#include "record/mesh_data.hpp"
#include "record/session_reader.hpp"
#include "sim/error.hpp"
#include "replay/session_replay.hpp"
#include "sim/mesh_io.hpp"
#include "sim/scene_embedded.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"

namespace {

namespace fs = std::filesystem;
using clitest::kSrc;

// Replaces every embedded mesh file with `bytes` (size and digest updated, so the reader accepts it).
void replace_embedded_files(const std::string& db, const std::string& bytes) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(h, "UPDATE meshes SET size = ?1, digest = ?2, bytes = ?3", -1, &st, nullptr), SQLITE_OK);
  sqlite3_bind_int64(st, 1, static_cast<sqlite3_int64>(bytes.size()));
  sqlite3_bind_int64(st, 2, static_cast<sqlite3_int64>(record::bytes_digest(bytes)));
  sqlite3_bind_blob(st, 3, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
  EXPECT_EQ(sqlite3_step(st), SQLITE_DONE);
  sqlite3_finalize(st);
  EXPECT_GT(sqlite3_changes(h), 0);
  sqlite3_close(h);
}

bool same_bits(const sim::TriMesh& a, const sim::TriMesh& b) {
  return record::encode_welded_mesh(a) == record::encode_welded_mesh(b);
}

TEST(WeldedMesh, EncodingRoundTripsExactDoublesAndRejectsAWrongSize) {
  sim::TriMesh m;
  m.vertices = {{0.1, -2.5e-300, 1.0 / 3.0}, {-0.0, 1e308, 4.9e-324}, {1, 2, 3}};
  m.triangles = {{0, 1, 2}, {2, 1, 0}};
  const std::string d = record::encode_welded_mesh(m);
  ASSERT_EQ(d.size(), 3u * 24 + 2u * 12);
  EXPECT_EQ(static_cast<unsigned char>(d[3 * 24]), 0u);   // indices little endian: 0, then 1
  EXPECT_EQ(static_cast<unsigned char>(d[3 * 24 + 4]), 1u);
  const sim::TriMesh back = record::decode_welded_mesh(d, 3, 2, "f", "limb_meshes");
  EXPECT_TRUE(same_bits(m, back));
  EXPECT_TRUE(std::signbit(back.vertices[1].x));
  EXPECT_THROW(record::decode_welded_mesh(d, 3, 3, "f", "limb_meshes"), sim::InputError);
  EXPECT_THROW(record::decode_welded_mesh(d.substr(1), 3, 2, "f", "limb_meshes"), sim::InputError);
  EXPECT_THROW(record::decode_welded_mesh(d, -1, 2, "f", "limb_meshes"), sim::InputError);
}

TEST(WeldedMesh, TheSessionHoldsTheArraysTheSimulatorUsed) {
  const std::string db = rrtest::short_session().db;
  const record::SessionReader r(db);
  const sim::Scene disk = sim::load_scene(rrtest::scene_path());
  const std::vector<sim::LimbMesh> welded = r.limb_meshes();
  const std::vector<sim::LimbMesh> expected = sim::file_limb_meshes(disk);
  ASSERT_EQ(welded.size(), expected.size());
  ASSERT_FALSE(welded.empty());
  for (size_t i = 0; i < welded.size(); ++i) {
    EXPECT_EQ(welded[i].limb, expected[i].limb);
    EXPECT_EQ(welded[i].path, expected[i].path);
    EXPECT_GT(welded[i].mesh.triangles.size(), 100u);
    EXPECT_TRUE(same_bits(welded[i].mesh, expected[i].mesh)) << "limb " << welded[i].limb;
  }
  // The shell sees the counts and the sizes agree with them.
  EXPECT_EQ(rrtest::sqlite_count(db, "SELECT count(*) FROM limb_meshes WHERE length(data) = 24 * vertex_count + "
                                     "12 * triangle_count"),
            static_cast<int64_t>(welded.size()));
  // The replayed scene's meshes are those arrays.
  const auto sc = replay::scene_of(r);
  for (const sim::LimbMesh& w : welded) EXPECT_TRUE(same_bits(sc->local_meshes[w.limb], w.mesh));
}

TEST(WeldedMesh, ReplaysWithTheMeshFilesGoneAndTheEmbeddedCopiesChanged) {
  // A scene of its own in a scratch directory, recorded from there; then its mesh files are removed.
  const std::string dir = testing::TempDir() + "/welded_" + std::to_string(getpid());
  fs::remove_all(dir);
  fs::create_directories(dir + "/meshes");
  fs::copy_file(rrtest::scene_path(), dir + "/scene.json");
  for (const char* m : {"limb_a.obj", "limb_b.obj"})
    fs::copy_file(kSrc + "/sessions/meshes/" + m, dir + "/meshes/" + m);
  const std::string db = dir + "/s.db";
  const clitest::Result rec = clitest::run("record --scene " + dir + "/scene.json --input " + rrtest::trajectory_path() +
                                           " --out " + db + " --seconds 1.2 --checkpoint-every 500");
  ASSERT_EQ(rec.code, 0) << rec.err;
  fs::remove_all(dir + "/meshes");
  replay::VerifyOptions o;
  o.jobs = 2;
  EXPECT_TRUE(replay::verify(db, o).ok) << "with the mesh files gone";

  // The embedded copies replaced by another valid mesh (a regular tube): importing them would make
  // another grid and fail the initial-state check; the welded arrays make the same run.
  const std::string tube = clitest::slurp(kSrc + "/sessions/meshes/tube_regular.obj");
  ASSERT_FALSE(tube.empty());
  replace_embedded_files(db, tube);
  const record::SessionReader r(db);
  ASSERT_EQ(r.mesh_blobs().front().bytes, tube);
  const sim::TriMesh imported = sim::load_mesh_from_memory(tube, "tube_regular.obj", 1e-3);
  EXPECT_FALSE(same_bits(imported, r.limb_meshes().front().mesh));
  const replay::VerifyReport rep = replay::verify(db, o);
  EXPECT_TRUE(rep.ok) << rep.divergence;
  EXPECT_EQ(rep.steps_checked, 1200);

  // A damaged welded array is refused with the table and limb named.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "UPDATE limb_meshes SET digest = digest + 1 WHERE limb = 0", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  try {
    (void)record::SessionReader(db).limb_meshes();
    ADD_FAILURE() << "a damaged welded mesh was accepted";
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.field(), "limb_meshes (limb 0)");
    EXPECT_NE(std::string(e.what()).find("digest"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(WeldedMesh, TheFingerprintCarriesTheImporterVersion) {
  const std::string v = record::current_build().importer;
  EXPECT_EQ(v, sim::importer_version());
  EXPECT_TRUE(std::regex_match(v, std::regex(R"(assimp \d+\.\d+\.\d+ \(revision [0-9a-f]+\))"))) << v;
  const record::SessionReader r(rrtest::short_session().db);
  EXPECT_EQ(r.fingerprint().importer, v);
  EXPECT_EQ(rrtest::sqlite_shell(r.path(), "SELECT value FROM meta WHERE key = 'build_importer'", true), v);
}

}  // namespace
