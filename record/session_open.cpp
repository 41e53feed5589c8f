// The checks a session file passes before any table is read (it is untrusted input): a regular,
// non-empty SQLite file of the size its header declares, staplesim's application_id and a format
// version this build reads, PRAGMA quick_check clean (naming the damaged table), every table and
// column of schemas/session.sql present, meta.format. The consistency of the tables with each other
// is checked next, by record/session_checks.cpp; the table readers are record/session_reader.cpp.
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <vector>

#include "record/schema.hpp"
#include "record/session_checks.hpp"
#include "record/sqlite_db.hpp"
#include "sim/error.hpp"

namespace record::detail {

using sim::InputError;

namespace {

namespace fs = std::filesystem;

struct ExpectedTable {
  std::string name;
  std::vector<std::string> columns;
};

// The tables and columns a valid file has, learnt by applying the embedded schema to an in-memory
// database: schemas/session.sql stays the only place that lists them.
const std::vector<ExpectedTable>& expected_tables() {
  static const std::vector<ExpectedTable> tables = [] {
    Db mem(":memory:", SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, ErrorKind::Runtime, "schemas/session.sql");
    mem.exec(std::string(session_schema_sql()));
    std::vector<ExpectedTable> out;
    Stmt names = mem.prepare("SELECT name FROM sqlite_schema WHERE type = 'table' ORDER BY rowid");
    while (names.step()) out.push_back({names.text(0), {}});
    for (ExpectedTable& t : out) {
      Stmt cols = mem.prepare("SELECT name FROM pragma_table_info(?1) ORDER BY cid");
      cols.bind_text(1, t.name);
      while (cols.step()) t.columns.push_back(cols.text(0));
    }
    return out;
  }();
  return tables;
}

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08X", v);
  std::string s = buf;
  std::string ascii;
  for (int sh = 24; sh >= 0; sh -= 8) {
    const char c = static_cast<char>((v >> sh) & 0xff);
    if (c < 0x20 || c > 0x7e) return s;
    ascii += c;
  }
  return s + " ('" + ascii + "')";
}

std::string table_of_quick_check_message(const Db& db, const std::string& msg) {
  // quick_check names b-trees by root page ("Tree 7 page 12 ..."): map that back to a table.
  const size_t at = msg.find("Tree ");
  if (at == std::string::npos) return "database";
  int64_t root = 0;
  const char* b = msg.c_str() + at + 5;
  if (std::from_chars(b, msg.c_str() + msg.size(), root).ec != std::errc()) return "database";
  try {
    Stmt s = db.prepare("SELECT tbl_name FROM sqlite_schema WHERE rootpage = ?1");
    s.bind(1, root);
    if (s.step()) return s.text(0);
  } catch (const std::exception&) {
  }
  return "database";
}

// PRAGMA quick_check (of one table when `table` is not empty). False when it reports a problem
// (rows other than "ok", in `problems`) or fails outright (the SQLite error, in `error`).
bool quick_check(const Db& db, const std::string& table, std::vector<std::string>& problems, std::string& error) {
  const std::string sql = table.empty() ? "PRAGMA quick_check(5)" : "PRAGMA quick_check(" + detail::sql_quote(table) + ")";
  sqlite3_stmt* st = nullptr;
  int rc = sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &st, nullptr);
  if (rc == SQLITE_OK) {
    while ((rc = sqlite3_step(st)) == SQLITE_ROW)
      problems.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
  }
  if (rc != SQLITE_DONE) error = sqlite3_errmsg(db.get());
  sqlite3_finalize(st);
  if (!error.empty()) return false;
  return !problems.empty() && problems.front() == "ok" && problems.size() == 1;
}

void validate(const Db& db, const std::string& path, int* version_out) {
auto fail = [&](const std::string& field, const std::string& what) { throw InputError(path, field, what); };
  // Identification first: it gives the most useful message for a file that is not a session.
  const int64_t app = db.query_i64("PRAGMA application_id", "header");
  if (app != kApplicationId) {
    if (app == 0)
      fail("application_id", "a foreign SQLite database (application_id 0), not a staplesim session (expected " +
                                 hex32(static_cast<uint32_t>(kApplicationId)) + ")");
    fail("application_id", "wrong application_id " + hex32(static_cast<uint32_t>(app)) + ", expected " +
                               hex32(static_cast<uint32_t>(kApplicationId)) + " (a staplesim session)");
  }
  const int version = static_cast<int>(db.query_i64("PRAGMA user_version", "header"));
  *version_out = version;
  if (version > kFormatVersion)
    fail("user_version", "session format version " + std::to_string(version) +
                             " is newer than this build supports (" + std::to_string(kFormatVersion) +
                             "); open it with a newer staplesim");
  if (version == 1)
    fail("user_version", "session format version 1 was written only by pre-release builds of staplesim and is "
                         "not supported (this build reads version " + std::to_string(kFormatVersion) +
                         "); record the session again");
  if (version == 2)
    fail("user_version", "session format version 2 stores only the mesh files, which a replay would import again "
                         "with this machine's assimp; this build reads version " + std::to_string(kFormatVersion) +
                         " (which stores the welded meshes the simulator used). Replay it with a staplesim "
                         "built before format 3 (git log -- record/schema.hpp), or record the session again");
  if (version < 1 || version != kFormatVersion)
    fail("user_version", "session format version " + std::to_string(version) + " is not valid");

  {
    std::vector<std::string> problems;
    std::string error;
    if (!quick_check(db, "", problems, error)) {
      // quick_check may stop at the first unreadable page (SQLITE_CORRUPT) instead of reporting
      // it: then check table by table (PRAGMA quick_check(table)) to name the damaged one.
      std::string table = "database";
      for (const std::string& p : problems)
        if (table == "database") table = table_of_quick_check_message(db, p);
      if (table == "database") {
        for (const ExpectedTable& t : expected_tables()) {
          std::vector<std::string> tp;
          std::string te;
          if (!quick_check(db, t.name, tp, te)) {
            table = t.name;
            break;
          }
        }
      }
      std::string msg = error;
      for (const std::string& p : problems) msg += (msg.empty() ? "" : "; ") + p;
      fail(table, "corrupt database (PRAGMA quick_check): " + msg);
    }
  }

  std::set<std::string> present;
  {
    Stmt s = db.prepare("SELECT name FROM sqlite_schema WHERE type = 'table'", "sqlite_schema");
    while (s.step()) present.insert(s.text(0));
  }
  for (const ExpectedTable& t : expected_tables()) {
    if (!present.count(t.name)) fail(t.name, "missing table: not a complete staplesim session");
    std::set<std::string> cols;
    Stmt s = db.prepare("SELECT name FROM pragma_table_info(?1)", t.name);
    s.bind_text(1, t.name);
    while (s.step()) cols.insert(s.text(0));
    for (const std::string& c : t.columns)
      if (!cols.count(c)) fail(t.name + "." + c, "missing column");
  }
  std::string format;
  {
    Stmt s = db.prepare("SELECT value FROM meta WHERE key = 'format'", "meta");
    if (!s.step()) fail("meta.format", "missing (expected '" + std::string(kFormatName) + "')");
    format = s.text(0);
  }
  if (format != kFormatName) fail("meta.format", "is '" + format + "', expected '" + std::string(kFormatName) + "'");
}

}  // namespace

Db open_session_file(const std::string& path, int* version) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throw InputError(path, "", "no such file");
  if (fs::is_directory(st)) throw InputError(path, "", "is a directory, not a session file");
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(path, "", "cannot read: " + ec.message());
  if (size == 0) throw InputError(path, "header", "empty file, not a staplesim session");
  unsigned char hdr[100] = {};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "", "cannot open for reading");
    in.read(reinterpret_cast<char*>(hdr), sizeof hdr);
    if (in.gcount() < static_cast<std::streamsize>(sizeof hdr) || std::memcmp(hdr, "SQLite format 3", 16) != 0)
      throw InputError(path, "header", "not an SQLite database (bad header), not a staplesim session");
  }
  // Truncation, told plainly (SQLite would only say "malformed"): the header's page size (bytes
  // 16-17, 1 = 65536) and database size in pages (bytes 28-31, valid when the change counter at 24
  // equals the version-valid-for number at 92). A -wal file may legitimately hold further pages.
  auto be32 = [&](int at) {
    return uint32_t{hdr[at]} << 24 | uint32_t{hdr[at + 1]} << 16 | uint32_t{hdr[at + 2]} << 8 | uint32_t{hdr[at + 3]};
  };
  const uint32_t page_size = hdr[16] == 0 && hdr[17] == 1 ? 65536u : (uint32_t{hdr[16]} << 8 | hdr[17]);
  const uint32_t pages = be32(28);
  if (!fs::exists(path + "-wal", ec) && page_size >= 512 && (page_size & (page_size - 1)) == 0 && pages > 0 &&
      be32(24) == be32(92)) {
    const uintmax_t expected = uintmax_t{page_size} * pages;
    if (size < expected || size % page_size != 0)
      throw InputError(path, "header",
                       "truncated file: the header declares " + std::to_string(pages) + " pages of " +
                           std::to_string(page_size) + " bytes (" + std::to_string(expected) + " bytes), the file has " +
                           std::to_string(size) + " bytes");
  }
  // Bytes 18/19 of the header are 2 for a WAL-mode database. Without its -wal file there is nothing
  // beyond the main file, so open it immutable: SQLite then creates no -wal/-shm files, which a
  // read-only open of a WAL database would otherwise do (and fail to do in a read-only directory).
  const bool wal_mode = hdr[18] == 2 || hdr[19] == 2;
  const bool has_wal_file = fs::exists(path + "-wal", ec);
  std::string query = "mode=ro";
  if (wal_mode && !has_wal_file) query += "&immutable=1";
  Db db(detail::file_uri(fs::absolute(path).string(), query), SQLITE_OPEN_READONLY, ErrorKind::Input, path);
  // An untrusted file: no functions from its schema (views, triggers), no writes of any kind.
  sqlite3_db_config(db.get(), SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
  sqlite3_db_config(db.get(), SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, nullptr);
  db.exec("PRAGMA query_only = ON");
  validate(db, path, version);
  return db;
}

}  // namespace record::detail
