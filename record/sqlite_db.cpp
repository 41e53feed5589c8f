#include "record/sqlite_db.hpp"

#include <stdexcept>
#include <utility>

#include "sim/error.hpp"

namespace record::detail {

bool environment_code(int rc) {
  switch (rc & 0xff) {
    case SQLITE_FULL: case SQLITE_IOERR: case SQLITE_NOMEM: case SQLITE_BUSY: case SQLITE_LOCKED:
    case SQLITE_READONLY: case SQLITE_CANTOPEN: case SQLITE_PERM: case SQLITE_NOLFS:
      return true;
    default:
      return false;
  }
}

void throw_sqlite(ErrorKind kind, const std::string& file, const std::string& table, sqlite3* db, int rc,
                  const std::string& doing) {
  std::string msg = doing + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
  const int primary = rc & 0xff;
  if (db && primary != SQLITE_OK && std::string(sqlite3_errmsg(db)) != sqlite3_errstr(rc))
    msg += std::string(" (") + sqlite3_errstr(rc) + ")";
  if (kind == ErrorKind::Input)
    throw sim::InputError(file, table.empty() ? "database" : table, msg);
  // Writing: disk full, I/O errors, a lock are the machine's fault (exit 5), not the input's.
  if (environment_code(rc)) throw sim::EnvironmentError(file + (table.empty() ? "" : ": " + table) + ": " + msg);
  throw std::runtime_error(file + (table.empty() ? "" : ": " + table) + ": " + msg);
}

Stmt::Stmt(sqlite3* db, std::string_view sql, ErrorKind kind, const std::string* file, std::string table)
    : db_(db), kind_(kind), file_(file), table_(std::move(table)) {
  const int rc = sqlite3_prepare_v3(db_, sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT, &s_,
                                    nullptr);
  if (rc != SQLITE_OK) fail(rc, "preparing \"" + std::string(sql.substr(0, 60)) + "\"");
}

Stmt::~Stmt() { sqlite3_finalize(s_); }

Stmt::Stmt(Stmt&& o) noexcept
    : db_(o.db_), s_(std::exchange(o.s_, nullptr)), kind_(o.kind_), file_(o.file_), table_(std::move(o.table_)) {}

Stmt& Stmt::operator=(Stmt&& o) noexcept {
  if (this != &o) {
    sqlite3_finalize(s_);
    db_ = o.db_;
    s_ = std::exchange(o.s_, nullptr);
    kind_ = o.kind_;
    file_ = o.file_;
    table_ = std::move(o.table_);
  }
  return *this;
}

void Stmt::fail(int rc, const std::string& doing) const {
  static const std::string kNone;
  throw_sqlite(kind_, file_ ? *file_ : kNone, table_, db_, rc, doing);
}

Stmt& Stmt::bind(int i, int64_t v) {
  if (int rc = sqlite3_bind_int64(s_, i, v); rc != SQLITE_OK) fail(rc, "binding");
  return *this;
}
Stmt& Stmt::bind(int i, double v) {
  if (int rc = sqlite3_bind_double(s_, i, v); rc != SQLITE_OK) fail(rc, "binding");
  return *this;
}
Stmt& Stmt::bind_text(int i, std::string_view v) {
  if (int rc = sqlite3_bind_text64(s_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8); rc != SQLITE_OK)
    fail(rc, "binding");
  return *this;
}
Stmt& Stmt::bind_blob(int i, std::string_view v) {
  // A zero-length blob must still be a BLOB, not NULL: sqlite3_bind_blob64 with a non-null pointer.
  static const char kEmpty = 0;
  if (int rc = sqlite3_bind_blob64(s_, i, v.empty() ? &kEmpty : v.data(), v.size(), SQLITE_TRANSIENT);
      rc != SQLITE_OK)
    fail(rc, "binding");
  return *this;
}
Stmt& Stmt::bind_null(int i) {
  if (int rc = sqlite3_bind_null(s_, i); rc != SQLITE_OK) fail(rc, "binding");
  return *this;
}

bool Stmt::step() {
  const int rc = sqlite3_step(s_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  // Keep the statement usable after a failure (e.g. a constraint violation the caller reports).
  sqlite3_reset(s_);
  fail(rc, "executing \"" + std::string(sqlite3_sql(s_)).substr(0, 60) + "\"");
}

void Stmt::run() {
  while (step()) {
  }
  reset();
}

void Stmt::reset() {
  sqlite3_reset(s_);
  sqlite3_clear_bindings(s_);
}

std::string Stmt::text(int col) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, col));
  const int n = sqlite3_column_bytes(s_, col);
  return p ? std::string(p, static_cast<size_t>(n)) : std::string();
}

std::string Stmt::blob(int col) const {
  const auto* p = static_cast<const char*>(sqlite3_column_blob(s_, col));
  const int n = sqlite3_column_bytes(s_, col);
  return p ? std::string(p, static_cast<size_t>(n)) : std::string();
}

Db::Db(const std::string& uri, int flags, ErrorKind kind, std::string file) : kind_(kind), file_(std::move(file)) {
  const int rc = sqlite3_open_v2(uri.c_str(), &h_, flags | SQLITE_OPEN_URI, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = h_ ? sqlite3_errmsg(h_) : sqlite3_errstr(rc);
    sqlite3_close(h_);
    h_ = nullptr;
    if (kind == ErrorKind::Input) throw sim::InputError(file_, "database", "cannot open: " + msg);
    if (environment_code(rc)) throw sim::EnvironmentError(file_ + ": cannot open: " + msg);
    throw std::runtime_error(file_ + ": cannot open: " + msg);
  }
  sqlite3_extended_result_codes(h_, 1);
  sqlite3_busy_timeout(h_, 5000);
}

Db::~Db() { close(); }

Db::Db(Db&& o) noexcept : h_(std::exchange(o.h_, nullptr)), kind_(o.kind_), file_(std::move(o.file_)) {}

Db& Db::operator=(Db&& o) noexcept {
  if (this != &o) {
    close();
    h_ = std::exchange(o.h_, nullptr);
    kind_ = o.kind_;
    file_ = std::move(o.file_);
  }
  return *this;
}

void Db::close() noexcept {
  if (h_) {
    sqlite3_close_v2(h_);
    h_ = nullptr;
  }
}

void Db::exec(const std::string& sql, const std::string& table) {
  char* err = nullptr;
  const int rc = sqlite3_exec(h_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    const std::string doing = "executing \"" + sql.substr(0, 60) + "\": " + msg;
    if (kind_ == ErrorKind::Input) throw sim::InputError(file_, table.empty() ? "database" : table, doing);
    if (environment_code(rc)) throw sim::EnvironmentError(file_ + ": " + doing);
    throw std::runtime_error(file_ + ": " + doing);
  }
}

Stmt Db::prepare(std::string_view sql, const std::string& table) const {
  return Stmt(h_, sql, kind_, &file_, table);
}

int64_t Db::query_i64(const std::string& sql, const std::string& table) const {
  Stmt s = prepare(sql, table);
  if (!s.step()) s.fail(SQLITE_ERROR, "\"" + sql + "\" returned no row");
  return s.i64(0);
}

std::string sql_quote(std::string_view s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += '\'';
    out += c;
  }
  return out + "'";
}

std::string file_uri(const std::string& path, const std::string& query) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out = "file:";
  for (unsigned char c : path) {
    const bool plain = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '/' ||
                       c == '-' || c == '_' || c == '.' || c == '~';
    if (plain) {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return query.empty() ? out : out + "?" + query;
}

}  // namespace record::detail
