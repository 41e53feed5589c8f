// A writer killed mid-batch (SIGKILL, or _exit without destructors) leaves a valid database that
// holds exactly the committed batches and is marked 'recording'.
#include <gtest/gtest.h>

#include <string>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "record/session_bench.hpp"
#include "record/session_reader.hpp"
#include "record/session_writer.hpp"
#include "sim/error.hpp"
#include "sim/hash.hpp"

namespace {

using namespace record;
namespace fs = std::filesystem;

uint64_t digest_or_zero(const std::string& path) {
  if (!fs::exists(path)) return 0;
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return sim::hash_bytes(ss.str());
}

enum class Death { Sigkill, ExitWithoutDestructors };

// Child: steps 1..1049 complete and half of step 1050, batches of 100 steps, a checkpoint at step
// 1020 (which commits the rows added so far). Committed at death: the rows of steps 1..1020.
void child_writes_then_dies(const std::string& path, Death how) {
  try {
    SessionMeta meta;
    meta.scene_name = "kill";
    meta.scene_json = "{}";
    WriterOptions opt;
    opt.batch_steps = 100;
    SessionWriter w = SessionWriter::create(path, meta, opt);
    for (int64_t s = 1; s <= 1050; ++s) {
      w.add_sample(s, 0, "forceps", synthetic_sample(0, s));
      w.add_sample(s, 1, "stapler", synthetic_sample(1, s));
      if (s == 1050) break;  // mid-step
      w.add_hash(s, static_cast<uint64_t>(s) * 0x9E3779B97F4A7C15ull);
      if (s == 1020) w.add_checkpoint(s, synthetic_state_blob(100, 300, s));
      w.end_step(s);
    }
    if (how == Death::Sigkill) raise(SIGKILL);
    _exit(0);  // no destructors, no finish
  } catch (...) {
    _exit(3);
  }
}

void check_killed_session(Death how) {
  const std::string path = testing::TempDir() + std::to_string(getpid()) + (how == Death::Sigkill ? "_record_killed.db" : "_record_exited.db");
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(path + s);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) child_writes_then_dies(path, how);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  if (how == Death::Sigkill) {
    ASSERT_TRUE(WIFSIGNALED(status));
    EXPECT_EQ(WTERMSIG(status), SIGKILL);
  } else {
    ASSERT_TRUE(WIFEXITED(status));
    ASSERT_EQ(WEXITSTATUS(status), 0);
  }

  // The committed batches live (at least partly) in the -wal file the dead writer left behind.
  ASSERT_TRUE(fs::exists(path + "-wal"));
  EXPECT_GT(fs::file_size(path + "-wal"), 0u);
  const uint64_t db_before = digest_or_zero(path), wal_before = digest_or_zero(path + "-wal");
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2(("file:" + path + "?mode=ro").c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr),
              SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &s, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "ok");
    sqlite3_finalize(s);
    sqlite3_close(db);
  }
  SessionReader r(path);
  EXPECT_EQ(r.status(), "recording");
  EXPECT_FALSE(r.completed());
  EXPECT_EQ(r.steps_recorded(), 1019);  // steps ended when the checkpoint at 1020 committed
  const TableCounts c = r.counts();
  EXPECT_EQ(c.hashes, 1020);
  EXPECT_EQ(c.samples, 2040);
  EXPECT_EQ(c.checkpoints, 1);
  EXPECT_EQ(c.tools, 2);
  const auto h = r.hashes();
  ASSERT_EQ(h.size(), 1020u);
  EXPECT_EQ(h.front().step, 1);
  EXPECT_EQ(h.back().step, 1020);
  EXPECT_EQ(h.back().hash, uint64_t{1020} * 0x9E3779B97F4A7C15ull);
  const auto last = r.samples(1020, 2000);
  ASSERT_EQ(last.size(), 2u);
  EXPECT_EQ(last[1], (SampleRow{1020, 1, "stapler", synthetic_sample(1, 1020), true}));
  EXPECT_EQ(r.load_checkpoint(1020), synthetic_state_blob(100, 300, 1020));
  EXPECT_THROW(r.meta_value("finished_utc"), sim::InputError);
  EXPECT_EQ(digest_or_zero(path), db_before) << "reading modified the database";
  EXPECT_EQ(digest_or_zero(path + "-wal"), wal_before) << "reading modified the WAL";
}

TEST(SessionKilled, SigkillMidBatchKeepsEveryCommittedBatch) { check_killed_session(Death::Sigkill); }

TEST(SessionKilled, ExitWithoutDestructorsKeepsEveryCommittedBatch) {
  check_killed_session(Death::ExitWithoutDestructors);
}

}  // namespace
