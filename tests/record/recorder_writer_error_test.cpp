// A write error on the Recorder's writer thread reaches the simulation thread: the next on_step
// throws with the error's message, later calls keep throwing, and the file keeps every committed
// step (status 'recording'), which replays bit for bit. The error is injected from outside, as
// another writer of the file could: a trigger that makes inserts into samples fail.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "record/recorder.hpp"
#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "sim/input_source.hpp"
#include "sim/world.hpp"

namespace {

namespace fs = std::filesystem;

int64_t committed_steps(const std::string& db) {
  sqlite3* h = nullptr;
  int64_t v = -1;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(h, "SELECT value FROM meta WHERE key = 'steps'", -1, &s, nullptr) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
      v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
  }
  sqlite3_close(h);
  return v;
}

TEST(RecorderWriterError, SurfacesOnTheSimulationThreadAndKeepsCommittedSteps) {
  const std::string db = testing::TempDir() + "/recorder_error_" + std::to_string(getpid()) + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(db + s);
  const auto sc = std::make_shared<const sim::Scene>(
      sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World world(sc);
  auto src = sim::open_trajectory_text(
      R"({"staplesim_trajectory": 1, "scene": "side_to_side", "tools": {"forceps": {"keyframes": [
           {"t_s": 0, "position_mm": [-60, 0, 80]}, {"t_s": 2, "position_mm": [-40, 5, 70]}]}}})",
      "generated", *sc);
  record::RecorderOptions ro;
  ro.checkpoint_interval = 1000;  // batches of 100 steps: 0..99, 100..199, 200..299 committed
  std::string message;
  int64_t failed_at = -1;
  {
    record::Recorder rec(db, world, ro);
    record::RecordingObserver recording(rec, src.get());
    auto step = [&] { sim::run_steps(world, src.get(), {&recording}, {world.step_count() + 1, {}}); };
    for (int k = 0; k < 300; ++k) step();
    // Wait for the writer thread to commit the three batches, then break the file for it.
    const auto t0 = std::chrono::steady_clock::now();
    while (committed_steps(db) < 300 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20))
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_EQ(committed_steps(db), 300);
    {
      sqlite3* h = nullptr;
      ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
      sqlite3_busy_timeout(h, 10000);
      char* err = nullptr;
      ASSERT_EQ(sqlite3_exec(h,
                             "CREATE TRIGGER fail_samples BEFORE INSERT ON samples "
                             "BEGIN SELECT RAISE(ABORT, 'injected write failure'); END;",
                             nullptr, nullptr, &err),
                SQLITE_OK)
          << (err ? err : "");
      sqlite3_close(h);
    }
    try {
      for (int k = 0; k < 2000; ++k) {
        step();
        std::this_thread::sleep_for(std::chrono::microseconds(200));  // give the writer thread time
      }
      rec.finish(world, "completed");
    } catch (const std::runtime_error& e) {
      message = e.what();
      failed_at = world.step_count();
    }
    EXPECT_NE(message.find("injected write failure"), std::string::npos) << message;
    // It stays failed: finish reports the same error instead of completing the file.
    EXPECT_THROW(rec.finish(world, "completed"), std::runtime_error);
  }
  ASSERT_GT(failed_at, 300);
  EXPECT_LT(failed_at, 2300) << "the error never reached on_step";

  const record::SessionReader r(db);
  EXPECT_EQ(r.status(), "recording");
  EXPECT_EQ(r.steps_recorded(), 300);
  EXPECT_EQ(r.counts().hashes, 300);
  EXPECT_EQ(r.samples(300, record::kAllSteps).size(), 0u);
  const replay::VerifyReport v = replay::verify(db, {});
  EXPECT_TRUE(v.ok) << v.divergence;
  EXPECT_EQ(v.steps_checked, 300);
}

}  // namespace
