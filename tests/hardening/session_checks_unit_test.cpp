// Library-level tests of the session integrity checks (record/session_checks.cpp), without the
// executable, so that they also run in the ASan+UBSan build (scripts/ci_stages/20-sanitizers.sh):
// a small recorded session (tests/fuzz/corpus/session/tiny_live.db, 12 steps of a tube scene) is
// copied, edited with SQL like a hostile editor would, and opened; every finding of issue 15 must
// be an InputError naming the table and row, never an overflow or a read past a blob.
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "record/session_checks.hpp"
#include "record/session_reader.hpp"
#include "sim/error.hpp"

namespace {

const std::string kTiny = std::string(STAPLESIM_SOURCE_DIR) + "/tests/fuzz/corpus/session/tiny_live.db";

std::string tampered(const std::string& name, const std::string& statements) {
  const std::string path = testing::TempDir() + "/checks_" + name + "_" + std::to_string(::getpid()) + ".db";
  std::filesystem::copy_file(kTiny, path, std::filesystem::copy_options::overwrite_existing);
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const std::string all = "PRAGMA ignore_check_constraints = ON; " + statements;
  EXPECT_EQ(sqlite3_exec(db, all.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
  return path;
}

// Opens and reads everything a replay reads; returns the InputError's field ("" when accepted).
std::string refusal(const std::string& path, std::string* what = nullptr) {
  try {
    const record::SessionReader r(path);
    r.hashes();
    r.samples();
    r.events();
    r.hash_at(r.end_step() - 1);
    for (const auto& c : r.checkpoints()) r.load_checkpoint(c.step);
  } catch (const sim::InputError& e) {
    if (what) *what = e.what();
    return e.field();
  }
  return "";
}

TEST(SessionChecks, TheTinySessionIsAccepted) {
  const record::SessionReader r(kTiny);
  EXPECT_EQ(r.steps_recorded(), 12);
  EXPECT_EQ(r.first_step(), 0);
  EXPECT_EQ(r.end_step(), 12);
  EXPECT_EQ(r.hashes().size(), 12u);
  EXPECT_EQ(refusal(kTiny), "");
}

TEST(SessionChecks, HugeHashRunCountWithAnEmptyBlobIsRefusedNamingTheRow) {
  std::string what;
  EXPECT_EQ(refusal(tampered("huge", "UPDATE hash_runs SET count = 4611686018427387904, hashes = x'' WHERE first_step = 0"),
                    &what),
            "hash_runs row first_step=0");
  EXPECT_NE(what.find("count 4611686018427387904"), std::string::npos) << what;
  // count * 8 overflows int64 exactly here (2^61 + 1): refused, not wrapped around.
  EXPECT_EQ(refusal(tampered("wrap", "UPDATE hash_runs SET count = 2305843009213693953 WHERE first_step = 0")),
            "hash_runs row first_step=0");
}

TEST(SessionChecks, FirstStepPlusCountOverflowIsRefused) {
  EXPECT_EQ(refusal(tampered("first", "UPDATE hash_runs SET first_step = 9223372036854775807 WHERE first_step = "
                                      "(SELECT max(first_step) FROM hash_runs)")),
            "hash_runs row first_step=9223372036854775807");
}

TEST(SessionChecks, DeletedHashesAndLyingStepCountsAreRefused) {
  std::string what;
  EXPECT_EQ(refusal(tampered("nohash", "DELETE FROM hash_runs"), &what), "hash_runs");
  EXPECT_NE(what.find("meta.steps says 12"), std::string::npos) << what;
  EXPECT_EQ(refusal(tampered("neg", "UPDATE meta SET value = -5 WHERE key = 'steps'")), "meta.steps");
  EXPECT_EQ(refusal(tampered("max", "UPDATE meta SET value = 9223372036854775807 WHERE key = 'steps'")), "meta.steps");
  EXPECT_EQ(refusal(tampered("abc", "UPDATE meta SET value = 'abc' WHERE key = 'steps'")), "meta.steps");
  EXPECT_EQ(refusal(tampered("more", "UPDATE meta SET value = 13 WHERE key = 'steps'")), "hash_runs");
}

TEST(SessionChecks, StatusRecordingIsAcceptedWithOneHashMoreThanSteps) {
  // A killed writer: the checkpoint after step k (and its hash) committed before step k ended.
  EXPECT_EQ(refusal(tampered("rec", "UPDATE meta SET value = 'recording' WHERE key = 'status'; UPDATE meta SET value = "
                                    "11 WHERE key = 'steps'; DELETE FROM meta WHERE key LIKE 'count_%'")),
            "");
  // Not for a completed file, and never two more.
  EXPECT_EQ(refusal(tampered("comp", "UPDATE meta SET value = 11 WHERE key = 'steps'")), "hash_runs");
  EXPECT_EQ(refusal(tampered("two", "UPDATE meta SET value = 'recording' WHERE key = 'status'; UPDATE meta SET value = "
                                    "10 WHERE key = 'steps'")),
            "hash_runs");
  EXPECT_EQ(refusal(tampered("bogus", "UPDATE meta SET value = 'done' WHERE key = 'status'")), "meta.status");
}

TEST(SessionChecks, DeviceTimeArithmeticCannotOverflow) {
  std::string what;
  const std::string f = refusal(
      tampered("tbe", "UPDATE samples SET time_before_end_us = -9223372036854775808 WHERE step = (SELECT min(step) FROM "
                      "samples)"),
      &what);
  EXPECT_EQ(f.rfind("samples row step=", 0), 0u) << f;
  EXPECT_NE(what.find("time_before_end_us"), std::string::npos) << what;
  EXPECT_EQ(refusal(tampered("tbe2", "UPDATE samples SET time_before_end_us = 9223372036854775807")).rfind("samples row", 0),
            0u);
}

TEST(SessionChecks, RowsOutsideTheRecordedStepsAndBadCheckpointsAreRefused) {
  EXPECT_EQ(refusal(tampered("ev", "INSERT INTO events(step, seq, kind, payload) VALUES (40, 0, 'x', '{}')")),
            "events row step=40");
  EXPECT_EQ(refusal(tampered("cpbase", "UPDATE checkpoints SET base_step = 3 WHERE step = 10")), "checkpoints row step=10");
  EXPECT_EQ(refusal(tampered("cpsize", "UPDATE checkpoints SET size = -1 WHERE step = 0")), "checkpoints row step=0");
  EXPECT_EQ(refusal(tampered("gap", "DELETE FROM hash_runs WHERE first_step = (SELECT first_step FROM hash_runs ORDER "
                                    "BY first_step LIMIT 1 OFFSET 1)")).rfind("hash_runs", 0),
            0u);
  EXPECT_EQ(refusal(tampered("count", "UPDATE meta SET value = 99 WHERE key = 'count_samples'")), "meta.count_samples");
}

TEST(SessionChecks, CheckedArithmeticHelpers) {
  using record::detail::checked_add;
  using record::detail::checked_mul;
  using record::detail::checked_sub;
  EXPECT_EQ(checked_add(2, 3, "f", "x", "a"), 5);
  EXPECT_THROW(checked_add(INT64_MAX, 1, "f", "x", "a"), sim::InputError);
  EXPECT_THROW(checked_sub(INT64_MIN, 1, "f", "x", "a"), sim::InputError);
  EXPECT_THROW(checked_mul(int64_t{1} << 62, 8, "f", "x", "a"), sim::InputError);
}

}  // namespace
