// The embedded schema is schemas/session.sql, byte for byte, and it identifies the format.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "record/schema.hpp"

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(SessionSchema, EmbeddedTextEqualsSchemasSessionSql) {
  const std::string file = read_file(STAPLESIM_SOURCE_DIR "/schemas/session.sql");
  ASSERT_FALSE(file.empty());
  EXPECT_EQ(std::string(record::session_schema_sql()), file)
      << "record/session_schema.cpp must embed schemas/session.sql verbatim";
}

TEST(SessionSchema, SetsApplicationIdVersionAndTheTables) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(":memory:", &db), SQLITE_OK);
  char* err = nullptr;
  ASSERT_EQ(sqlite3_exec(db, std::string(record::session_schema_sql()).c_str(), nullptr, nullptr, &err), SQLITE_OK)
      << (err ? err : "");
  auto int_query = [&](const char* sql) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &s, nullptr), SQLITE_OK);
    EXPECT_EQ(sqlite3_step(s), SQLITE_ROW);
    const int64_t v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
  };
  EXPECT_EQ(int_query("PRAGMA application_id"), record::kApplicationId);
  EXPECT_EQ(int_query("PRAGMA application_id"), 0x5354504C);  // 'STPL'
  EXPECT_EQ(int_query("PRAGMA user_version"), record::kFormatVersion);
  std::set<std::string> tables;
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT name FROM sqlite_schema WHERE type = 'table'", -1, &s, nullptr), SQLITE_OK);
  while (sqlite3_step(s) == SQLITE_ROW) tables.insert(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
  sqlite3_finalize(s);
  EXPECT_EQ(tables, (std::set<std::string>{"meta", "meshes", "limb_meshes", "tools", "samples", "rejected_samples",
                                           "events", "hash_runs", "checkpoints", "questionnaire"}));
  std::set<std::string> views;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT name FROM sqlite_schema WHERE type = 'view'", -1, &s, nullptr), SQLITE_OK);
  while (sqlite3_step(s) == SQLITE_ROW) views.insert(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
  sqlite3_finalize(s);
  EXPECT_EQ(views, (std::set<std::string>{"samples_full", "hashes"}));
  sqlite3_close(db);
}

// "Every table and column commented": each CREATE TABLE follows a comment line, and each column
// definition inside it carries a trailing -- comment (or continues one on the next line).
TEST(SessionSchema, EveryTableAndColumnIsCommented) {
  std::istringstream in{std::string(record::session_schema_sql())};
  std::string line, previous;
  bool in_table = false;
  int tables = 0, columns = 0;
  while (std::getline(in, line)) {
    if (line.rfind("CREATE TABLE", 0) == 0) {
      EXPECT_EQ(previous.rfind("--", 0), 0u) << "no comment above: " << line;
      in_table = true;
      ++tables;
    } else if (in_table && line.rfind(")", 0) == 0) {
      in_table = false;
    } else if (in_table) {
      const std::string body = line.substr(line.find_first_not_of(' '));
      const bool constraint =
          body.rfind("PRIMARY KEY", 0) == 0 || body.rfind("CHECK", 0) == 0 || body.rfind("--", 0) == 0;
      if (!constraint) {
        ++columns;
        EXPECT_NE(line.find("--"), std::string::npos) << "column without a comment: " << line;
      }
    }
    previous = line;
  }
  EXPECT_EQ(tables, 10);
  EXPECT_EQ(columns, 50);  // 2 + 4 + 6 + 2 + 13 + 5 + 4 + 3 + 6 + 5
}

}  // namespace
