// Sessions for the scoring tests, recorded once per build of the executable and cached under the
// build tree (keyed by the executable, the scene and the trajectory): the shipped expert and three
// perturbations of it.
#pragma once
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "../cli/cli_helpers.hpp"
#include "record/session_reader.hpp"
#include "sim/hash.hpp"

namespace scoretest {

namespace fs = std::filesystem;
using clitest::kBin;
using clitest::kSrc;

inline std::string hex16(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

inline std::string cache_dir() {
  const std::string d = std::string(STAPLESIM_BINARY_DIR) + "/test_sessions/scoring";
  fs::create_directories(d);
  return d;
}

// Records `scene` driven by `traj` once (several test processes may ask at once: a file lock per
// name, so that different sessions are recorded side by side: ctest's fixtures sessions.scoring_*).
inline std::string recorded(const std::string& name, const std::string& scene, const std::string& traj,
                            const std::string& extra = "") {
  sim::Hasher h;
  h.bytes(clitest::slurp(kBin));
  h.bytes(clitest::slurp(scene));
  h.bytes(clitest::slurp(traj));
  h.bytes(extra);
  const std::string db = cache_dir() + "/" + name + "_" + hex16(h.digest()) + ".db";
  const int fd = ::open((cache_dir() + "/" + name + ".lock").c_str(), O_CREAT | O_RDWR, 0644);  // one per session
  ::flock(fd, LOCK_EX);
  if (!fs::exists(db)) {
    const std::string tmp = db + ".tmp";
    for (const char* x : {"", "-wal", "-shm"}) fs::remove(tmp + x);
    const clitest::Result r = clitest::run("record --scene " + scene + " --input " + traj + " --out " + tmp + " " + extra);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    if (r.code == 0) fs::rename(tmp, db);
  }
  ::flock(fd, LOCK_UN);
  ::close(fd);
  return db;
}

inline std::string scene() { return kSrc + "/sessions/side_to_side.json"; }

// A trajectory from sessions/make_expert.py with the given options.
inline std::string trajectory(const std::string& name, const std::string& args) {
  if (args.empty()) return kSrc + "/sessions/expert.trajectory.json";
  const std::string out = cache_dir() + "/" + name + ".trajectory.json";
  EXPECT_EQ(clitest::sh("python3 " + kSrc + "/sessions/make_expert.py --out " + out + " " + args), 0);
  return out;
}

// The default scene with the limbs rolled a quarter turn about their axes against the stapler: the
// antimesenteric borders 5 of 20 particles (90 degrees) away from where the scripted stapler cuts.
// (Only the stapler's fire payload reads the index: the physics is the same.)
inline std::string rotated_scene() {
  const std::string dir = cache_dir() + "/rotated";
  fs::create_directories(dir);
  if (!fs::exists(dir + "/meshes")) fs::create_directory_symlink(kSrc + "/sessions/meshes", dir + "/meshes");
  nlohmann::json j = nlohmann::json::parse(clitest::slurp(scene()));
  j["limbs"][0]["antimesenteric_index"] = 10;  // A: 15 -> 10 (top)
  j["limbs"][1]["antimesenteric_index"] = 0;   // B: 5 -> 0 (bottom)
  const std::string p = dir + "/side_to_side_rotated.json";
  std::ofstream(p) << j.dump(2);
  return p;
}

// The expert session: the one recorded once for all suites (tests/tools/expert_session.sh).
inline std::string expert() { return clitest::expert_session().db; }
inline std::string shallow() { return recorded("shallow", scene(), trajectory("shallow", "--tip-depth-mm 30")); }
inline std::string fired_at_lock() { return recorded("fast", scene(), trajectory("fast", "--fire-after-lock 0.3")); }
inline std::string rotated() { return recorded("rotated", rotated_scene(), trajectory("expert", "")); }

// `staplesim score DB --quiet --json F OPTS` once per build for all test processes (cached under the
// build tree next to the sessions, keyed like recorded()): a scoring with the replay is a whole
// replay of the session. Returns the score file's bytes.
inline std::string score_cached(const std::string& db, const std::string& opts = "") {
  sim::Hasher h;
  h.bytes(clitest::slurp(kBin));
  h.bytes(db);
  h.bytes(opts);
  const std::string out = cache_dir() + "/" + fs::path(db).stem().string() + "_" + hex16(h.digest()) + ".score.json";
  const int fd = ::open((cache_dir() + "/score.lock").c_str(), O_CREAT | O_RDWR, 0644);
  ::flock(fd, LOCK_EX);
  if (!fs::exists(out)) {
    const clitest::Result r = clitest::run("score " + db + " --quiet --json " + out + ".tmp " + opts);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    if (r.code == 0) fs::rename(out + ".tmp", out);
  }
  ::flock(fd, LOCK_UN);
  ::close(fd);
  return clitest::slurp(out);
}

// Scores a session through the executable (--json), returns the parsed score.
inline nlohmann::json score_json(const std::string& db, const std::string& opts = "") {
  static int n = 0;
  const std::string out = testing::TempDir() + "/score_" + std::to_string(getpid()) + "_" + std::to_string(n++) + ".json";
  const clitest::Result r = clitest::run("score " + db + " --quiet --json " + out + " " + opts);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  return nlohmann::json::parse(clitest::slurp(out), nullptr, false);
}

inline double component(const nlohmann::json& s, const std::string& id) {
  for (const auto& c : s["leak_risk"]["components"])
    if (c["id"] == id) return c["score"].get<double>();
  ADD_FAILURE() << "no component " << id;
  return NAN;
}

inline nlohmann::json metric(const nlohmann::json& s, const std::string& id, const nlohmann::json& tool = nullptr) {
  for (const auto& m : s["metrics"])
    if (m["id"] == id && m["tool"] == tool) return m["value"];
  ADD_FAILURE() << "no metric " << id << " " << tool;
  return nullptr;
}

}  // namespace scoretest
