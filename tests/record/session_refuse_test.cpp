// Files from outside are untrusted: a non-SQLite file, a foreign SQLite database, a wrong
// application_id, a newer format, missing tables or columns, truncation and corruption are each
// refused with a clear sim::InputError naming the file and the table or field; nothing is modified.
#include <gtest/gtest.h>

#include <string>
#include <unistd.h>
#include <sqlite3.h>

#include <cstring>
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

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void write_bytes(const std::string& path, const std::string& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << b;
}
std::string tmp(const std::string& name) {
  const std::string p = testing::TempDir() + "record_refuse_" + std::to_string(getpid()) + "_" + name;
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
  return p;
}

// A valid finished session: samples and hashes of 2000 steps, two checkpoints.
const std::string& valid_session() {
  static const std::string path = [] {
    const std::string p = tmp("valid.db");
    SessionMeta meta;
    meta.scene_name = "refuse";
    meta.scene_json = "{\"name\":\"refuse\"}";
    SessionWriter w = SessionWriter::create(p, meta);
    for (int64_t s = 1; s <= 2000; ++s) {
      w.add_sample(s, 0, "forceps", synthetic_sample(0, s));
      w.add_sample(s, 1, "stapler", synthetic_sample(1, s));
      w.add_hash(s, static_cast<uint64_t>(s) * 31);
      if (s % 1000 == 0) w.add_checkpoint(s, synthetic_state_blob(200, 600, s));
      w.end_step(s);
    }
    w.finish();
    return p;
  }();
  return path;
}

std::string copy_of_valid(const std::string& name) {
  const std::string p = tmp(name);
  fs::copy_file(valid_session(), p);
  return p;
}

void modify_with_sqlite(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_close(db);
}

// Opening `path` must throw InputError with this file, field and message part, and leave the file's
// bytes as they were, creating no side files.
void expect_refused(const std::string& path, const std::string& field, const std::string& what) {
  const std::string before = read_bytes(path);
  const bool existed = fs::exists(path);
  try {
    SessionReader r(path);
    ADD_FAILURE() << path << " was accepted; expected: " << what;
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
  EXPECT_EQ(fs::exists(path), existed);
  EXPECT_EQ(read_bytes(path), before) << "the reader modified " << path;
  for (const char* s : {"-wal", "-shm", "-journal"}) EXPECT_FALSE(fs::exists(path + s)) << s;
}

TEST(SessionRefuse, ValidSessionOpens) {
  SessionReader r(valid_session());
  EXPECT_EQ(r.counts().samples, 4000);
  EXPECT_EQ(r.load_checkpoint(2000), synthetic_state_blob(200, 600, 2000));
}

TEST(SessionRefuse, MissingEmptyAndNonSqliteFiles) {
  expect_refused(tmp("missing.db"), "", "no such file");
  const std::string empty = tmp("empty.db");
  write_bytes(empty, "");
  expect_refused(empty, "header", "empty file");
  const std::string text = tmp("text.db");
  write_bytes(text, std::string(300, 'x') + "\nthis is a trajectory, not a session\n");
  expect_refused(text, "header", "not an SQLite database (bad header)");
  const std::string tiny = tmp("tiny.db");
  write_bytes(tiny, "SQLite format 3");
  expect_refused(tiny, "header", "not an SQLite database");
  const std::string dir = tmp("dir.db");
  fs::create_directories(dir);
  expect_refused(dir, "", "is a directory");
  fs::remove(dir);
}

TEST(SessionRefuse, ForeignSqliteDatabase) {
  const std::string p = tmp("foreign.db");
  modify_with_sqlite(p, "CREATE TABLE t(x); INSERT INTO t VALUES (1);");
  expect_refused(p, "application_id", "a foreign SQLite database (application_id 0), not a staplesim session");
}

TEST(SessionRefuse, WrongApplicationId) {
  const std::string p = copy_of_valid("appid.db");
  modify_with_sqlite(p, "PRAGMA application_id = 1094861636;");  // 'ABCD'
  expect_refused(p, "application_id", "wrong application_id 0x41424344 ('ABCD'), expected 0x5354504C ('STPL')");
}

TEST(SessionRefuse, NewerFormatVersion) {
  const std::string p = copy_of_valid("newer.db");
  modify_with_sqlite(p, "PRAGMA user_version = 4;");
  expect_refused(p, "user_version", "session format version 4 is newer than this build supports (3)");
  // Format 2 stored only the mesh files (a replay imported them again with the local assimp): the
  // message says which version the file has, which this build reads and what to do.
  modify_with_sqlite(p, "PRAGMA user_version = 2;");
  expect_refused(p, "user_version", "session format version 2 stores only the mesh files");
  expect_refused(p, "user_version", "this build reads version 3");
  expect_refused(p, "user_version", "or record the session again");
  modify_with_sqlite(p, "PRAGMA user_version = 1;");
  expect_refused(p, "user_version", "session format version 1 was written only by pre-release builds");
  modify_with_sqlite(p, "PRAGMA user_version = 0;");
  expect_refused(p, "user_version", "session format version 0 is not valid");
}

TEST(SessionRefuse, MissingTableColumnOrFormat) {
  const std::string t = copy_of_valid("no_table.db");
  modify_with_sqlite(t, "DROP TABLE hash_runs;");
  expect_refused(t, "hash_runs", "missing table");
  const std::string c = copy_of_valid("no_column.db");
  modify_with_sqlite(c, "DROP VIEW samples_full; ALTER TABLE samples DROP COLUMN buttons;");
  expect_refused(c, "samples.buttons", "missing column");
  const std::string f = copy_of_valid("format.db");
  modify_with_sqlite(f, "UPDATE meta SET value = 'other-format' WHERE key = 'format';");
  expect_refused(f, "meta.format", "is 'other-format', expected 'staplesim-session'");
}

TEST(SessionRefuse, TruncatedFile) {
  const std::string p = copy_of_valid("truncated.db");
  const std::string b = read_bytes(p);
  write_bytes(p, b.substr(0, b.size() / 2));
  expect_refused(p, "header", "truncated file");
  write_bytes(p, b.substr(0, b.size() - 100));  // not even whole pages
  expect_refused(p, "header", "truncated file");
}

TEST(SessionRefuse, CorruptedPagesInTheMiddle) {
  const std::string p = copy_of_valid("corrupt.db");
  std::string b = read_bytes(p);
  const size_t page = 4096, mid = (b.size() / 2) / page * page;
  for (size_t i = 0; i < 2 * page; ++i) b[mid + i] = static_cast<char>(0xA5 ^ (i * 7));
  write_bytes(p, b);
  const std::string before = read_bytes(p);
  try {
    SessionReader r(p);
    FAIL() << "a corrupted file was accepted";
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), p);
    // After VACUUM the middle of the file is the samples b-tree: quick_check's report names it.
    EXPECT_EQ(e.field(), "samples") << e.what();
    EXPECT_NE(std::string(e.what()).find("corrupt database (PRAGMA quick_check)"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_bytes(p), before);
}

TEST(SessionRefuse, CorruptedCheckpointIsFoundWhenLoaded) {
  // Blob contents are not covered by quick_check: the zlib stream and the digest catch it.
  const std::string p = copy_of_valid("corrupt_checkpoint.db");
  std::string stored;
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2(p.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT state FROM checkpoints WHERE step = 1000", -1, &s, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
    stored.assign(static_cast<const char*>(sqlite3_column_blob(s, 0)), static_cast<size_t>(sqlite3_column_bytes(s, 0)));
    sqlite3_finalize(s);
    sqlite3_close(db);
  }
  std::string b = read_bytes(p);
  const size_t at = b.find(stored.substr(0, 200));
  ASSERT_NE(at, std::string::npos);
  for (size_t i = 120; i < 140; ++i) b[at + i] = static_cast<char>(b[at + i] ^ 0x3C);
  write_bytes(p, b);
  const std::string before = read_bytes(p);
  SessionReader r(p);  // the database structure is intact
  try {
    r.load_checkpoint(1000);
    FAIL() << "a corrupted checkpoint decoded";
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), p);
    EXPECT_EQ(e.field(), "checkpoints (step 1000)");
    const std::string w = e.what();
    EXPECT_TRUE(w.find("zlib") != std::string::npos || w.find("digest") != std::string::npos) << w;
  }
  // The delta at 2000 is against the keyframe at 1000, so it cannot decode either.
  EXPECT_THROW(r.load_checkpoint(2000), sim::InputError);
  EXPECT_EQ(read_bytes(p), before);
}

TEST(SessionRefuse, BadValuesInRowsNameTheColumn) {
  const std::string p = copy_of_valid("bad_values.db");
  modify_with_sqlite(p, "UPDATE samples SET quat_w = 3000000000 WHERE step = 5 AND seq = 0;"
                        "UPDATE meta SET value = 'x1' WHERE key = 'seed';");
  SessionReader r(p);
  auto expect_field = [&](auto&& f, const std::string& field, const std::string& what) {
    try {
      f();
      ADD_FAILURE() << "accepted: " << field;
    } catch (const sim::InputError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_field([&] { r.samples(); }, "samples.quat_w", "value 3000000000 at step 5 is out of range");
  expect_field([&] { r.session_meta(); }, "meta.seed", "'x1' is not a valid number");
  EXPECT_EQ(r.samples(6, 10).size(), 8u);  // the rest stays readable
  // The hash runs are checked against each other and meta.steps when the file opens (issue 15).
  const std::string h = copy_of_valid("bad_hashes.db");
  modify_with_sqlite(h, "UPDATE hash_runs SET count = 1, hashes = 'abcdefgh' WHERE first_step = 1;");
  expect_field([&] { SessionReader bad(h); }, "hash_runs row first_step=1", "hashes is text, expected a BLOB");
}

}  // namespace
