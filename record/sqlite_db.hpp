// Internal to record/: a thin RAII layer over the SQLite C API (connections, prepared statements).
// Not part of the public headers, so sqlite3.h stays out of them.
#pragma once
#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <string_view>

namespace record::detail {

// What a failing SQLite call throws: for a file being read (untrusted input) sim::InputError naming
// the file and the table; for a file being written std::runtime_error naming the file.
enum class ErrorKind { Input, Runtime };

// SQLite result codes that are a failure of the machine (disk full, I/O, locks, memory): thrown as
// sim::EnvironmentError (exit 5). Reading an untrusted file, a corrupt page stays an InputError.
bool environment_code(int rc);

[[noreturn]] void throw_sqlite(ErrorKind kind, const std::string& file, const std::string& table, sqlite3* db,
                               int rc, const std::string& doing);

class Stmt {
 public:
  Stmt() = default;
  Stmt(sqlite3* db, std::string_view sql, ErrorKind kind, const std::string* file, std::string table);
  ~Stmt();
  Stmt(Stmt&& o) noexcept;
  Stmt& operator=(Stmt&& o) noexcept;
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, int64_t v);
  Stmt& bind(int i, double v);
  Stmt& bind_text(int i, std::string_view v);
  Stmt& bind_blob(int i, std::string_view v);
  Stmt& bind_null(int i);
  bool step();  // true: a row is ready; false: done. Throws on error.
  void run();   // steps to completion and resets
  void reset();

  int type(int col) const { return sqlite3_column_type(s_, col); }
  bool is_null(int col) const { return type(col) == SQLITE_NULL; }
  int64_t i64(int col) const { return sqlite3_column_int64(s_, col); }
  std::string text(int col) const;
  std::string blob(int col) const;
  const std::string& table() const { return table_; }
  [[noreturn]] void fail(int rc, const std::string& doing) const;

 private:
  sqlite3* db_ = nullptr;
  sqlite3_stmt* s_ = nullptr;
  ErrorKind kind_ = ErrorKind::Runtime;
  const std::string* file_ = nullptr;
  std::string table_;
};

class Db {
 public:
  Db() = default;
  // `uri` may be a file: URI (SQLITE_OPEN_URI is always set). `file` names the file in errors.
  Db(const std::string& uri, int flags, ErrorKind kind, std::string file);
  ~Db();
  Db(Db&& o) noexcept;
  Db& operator=(Db&& o) noexcept;
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  sqlite3* get() const { return h_; }
  const std::string& file() const { return file_; }
  ErrorKind kind() const { return kind_; }
  void exec(const std::string& sql, const std::string& table = "");
  Stmt prepare(std::string_view sql, const std::string& table = "") const;
  // Value of a single-row single-column integer query.
  int64_t query_i64(const std::string& sql, const std::string& table = "") const;
  void close() noexcept;

 private:
  sqlite3* h_ = nullptr;
  ErrorKind kind_ = ErrorKind::Runtime;
  std::string file_;
};

// Quotes `s` as an SQL string literal ('...' with embedded quotes doubled).
std::string sql_quote(std::string_view s);
// Percent-encodes a path for a file: URI.
std::string file_uri(const std::string& path, const std::string& query);

}  // namespace record::detail
