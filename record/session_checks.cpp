#include "record/session_checks.hpp"

#include <charconv>
#include <algorithm>
#include <cmath>
#include <optional>
#include <set>

#include "sim/error.hpp"

namespace record::detail {

using sim::InputError;

int64_t checked_add(int64_t a, int64_t b, const std::string& path, const std::string& field, const std::string& what) {
  int64_t r;
  if (__builtin_add_overflow(a, b, &r))
    throw InputError(path, field, what + ": " + std::to_string(a) + " + " + std::to_string(b) + " overflows");
  return r;
}
int64_t checked_sub(int64_t a, int64_t b, const std::string& path, const std::string& field, const std::string& what) {
  int64_t r;
  if (__builtin_sub_overflow(a, b, &r))
    throw InputError(path, field, what + ": " + std::to_string(a) + " - " + std::to_string(b) + " overflows");
  return r;
}
int64_t checked_mul(int64_t a, int64_t b, const std::string& path, const std::string& field, const std::string& what) {
  int64_t r;
  if (__builtin_mul_overflow(a, b, &r))
    throw InputError(path, field, what + ": " + std::to_string(a) + " * " + std::to_string(b) + " overflows");
  return r;
}

namespace {

// Rolls the read transaction back whatever happens (a read-only connection: nothing to keep).
struct ReadTxn {
  const Db& db;
  explicit ReadTxn(const Db& d) : db(d) { sqlite3_exec(db.get(), "BEGIN", nullptr, nullptr, nullptr); }
  ~ReadTxn() { sqlite3_exec(db.get(), "ROLLBACK", nullptr, nullptr, nullptr); }
};

struct Checker {
  const Db& db;
  const std::string& path;

  [[noreturn]] void fail(const std::string& field, const std::string& what) const { throw InputError(path, field, what); }

  // A meta value that must be an integer in [lo, hi] (stored as INTEGER, or as TEXT spelling one).
  std::optional<int64_t> meta_int(const char* key, int64_t lo, int64_t hi, bool required) const {
    const std::string field = std::string("meta.") + key;
    Stmt s = db.prepare("SELECT typeof(value), value FROM meta WHERE key = ?1", "meta");
    s.bind_text(1, key);
    if (!s.step()) {
      if (required) fail(field, "missing");
      return std::nullopt;
    }
    const std::string type = s.text(0);
    int64_t v = 0;
    if (type == "integer") {
      v = s.i64(1);
    } else if (type == "text") {
      const std::string t = s.text(1);
      const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
      if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size())
        fail(field, "'" + t.substr(0, 40) + "' is not an integer");
    } else {
      fail(field, "is " + type + ", expected an INTEGER");
    }
    if (v < lo || v > hi)
      fail(field, "value " + std::to_string(v) + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" +
                      (v < 0 && lo >= 0 ? " (negative)" : ""));
    return v;
  }

  std::string meta_text(const char* key) const {
    Stmt s = db.prepare("SELECT typeof(value), value FROM meta WHERE key = ?1", "meta");
    s.bind_text(1, key);
    if (!s.step()) fail(std::string("meta.") + key, "missing");
    if (s.text(0) != "text") fail(std::string("meta.") + key, "is " + s.text(0) + ", expected TEXT");
    return s.text(1);
  }

  // min(step), max(step) and the row count of a table keyed by step.
  struct Range {
    bool empty = true;
    int64_t lo = 0, hi = 0;
  };
  Range step_range(const char* table) const {
    Stmt s = db.prepare(std::string("SELECT typeof(min(step)), typeof(max(step)), min(step), max(step) FROM ") + table,
                        table);
    Range r;
    if (!s.step() || s.is_null(2)) return r;
    if (s.text(0) != "integer" || s.text(1) != "integer")
      fail(std::string(table) + ".step", "a row's step is not an INTEGER");
    r.empty = false;
    r.lo = s.i64(2);
    r.hi = s.i64(3);
    return r;
  }
};

}  // namespace

SessionExtent check_session_tables(const Db& db, const std::string& path) {
  const Checker c{db, path};
  ReadTxn txn(db);
  SessionExtent ex;

  // meta: the values the readers and replay compute with.
  ex.status = c.meta_text("status");
  if (ex.status != "recording" && ex.status != "completed" && !(ex.status.rfind("failed:", 0) == 0 && ex.status.size() > 7))
    c.fail("meta.status", "'" + ex.status.substr(0, 60) + "' is not 'recording', 'completed' or 'failed:<reason>'");
  ex.steps = *c.meta_int("steps", 0, kMaxSessionSteps, true);
  {
    const std::string dt = c.meta_text("dt");
    double v = 0;
    const auto r = std::from_chars(dt.data(), dt.data() + dt.size(), v);
    if (r.ec != std::errc() || r.ptr != dt.data() + dt.size() || !(v >= 1e-7 && v <= 0.1))
      c.fail("meta.dt", "'" + dt.substr(0, 40) + "' is not a time step in [1e-7, 0.1] s");
  }
  c.meta_int("checkpoint_interval", 1, kMaxSessionSteps, true);
  c.meta_int("batch_steps", 1, kMaxSessionSteps, false);

  // checkpoints: steps, sizes, delta bases. The first one is where the file starts.
  std::set<int64_t> cp_steps;
  {
    Stmt s = db.prepare(
        "SELECT step, typeof(base_step), base_step, typeof(size), size, typeof(digest), typeof(state), length(state),"
        " encoding FROM checkpoints ORDER BY step",
        "checkpoints");
    while (s.step()) {
      const int64_t step = s.i64(0);  // INTEGER PRIMARY KEY: always an integer
      const std::string row = "checkpoints row step=" + std::to_string(step);
      if (step < 0 || step > kMaxSessionSteps) c.fail(row, "step " + std::to_string(step) + " is outside [0, 2^40]");
      if (s.text(1) != "null") {
        if (s.text(1) != "integer") c.fail(row, "base_step is " + s.text(1) + ", expected an INTEGER or NULL");
        const int64_t base = s.i64(2);
        if (!cp_steps.count(base))
          c.fail(row, "base_step " + std::to_string(base) + " is not an earlier checkpoint of the file");
      }
      if (s.text(3) != "integer") c.fail(row, "size is " + s.text(3) + ", expected an INTEGER");
      if (s.i64(4) < 0 || s.i64(4) > kMaxCheckpointBytes)
        c.fail(row, "size " + std::to_string(s.i64(4)) + " is outside [0, 2^28] bytes");
      if (s.text(5) != "integer") c.fail(row, "digest is " + s.text(5) + ", expected an INTEGER");
      if (s.text(6) != "blob") c.fail(row, "state is " + s.text(6) + ", expected a BLOB");
      // The decoded size is allocated before decoding: it must be one the stored bytes can give
      // (zlib expands at most ~1032:1; a raw state is its bytes).
      const int64_t stored = s.i64(7), size = s.i64(4);
      const std::string enc = s.text(8);
      if (enc == "raw" ? size != stored : size > stored * 1100 + 4096)
        c.fail(row, "size " + std::to_string(size) + " cannot come from " + std::to_string(stored) + " stored bytes ('" +
                        enc.substr(0, 30) + "')");
      cp_steps.insert(step);
    }
  }
  ex.first_step = cp_steps.empty() ? 0 : *cp_steps.begin();

  // hash_runs: one hash per step, consecutive runs, no gap, no overlap.
  std::optional<int64_t> first_hash;
  int64_t end = 0;
  int64_t hashes = 0;
  {
    Stmt s = db.prepare("SELECT first_step, typeof(count), count, typeof(hashes), length(hashes) FROM hash_runs"
                        " ORDER BY first_step",
                        "hash_runs");
    while (s.step()) {
      const int64_t first = s.i64(0);
      const std::string row = "hash_runs row first_step=" + std::to_string(first);
      if (s.text(1) != "integer") c.fail(row, "count is " + s.text(1) + ", expected an INTEGER");
      const int64_t n = s.i64(2);
      if (n < 1 || n > kMaxSessionSteps) c.fail(row, "count " + std::to_string(n) + " is outside [1, 2^40]");
      if (s.text(3) != "blob") c.fail(row, "hashes is " + s.text(3) + ", expected a BLOB");
      const int64_t bytes = s.i64(4);
      if (bytes != checked_mul(n, 8, path, row, "count * 8"))
        c.fail(row, "hashes holds " + std::to_string(bytes) + " bytes, count " + std::to_string(n) + " needs " +
                        std::to_string(8 * n));
      if (first < 0 || first > kMaxSessionSteps) c.fail(row, "first_step is outside [0, 2^40]");
      if (first_hash && first < end) c.fail(row, "overlaps the previous run, which ends at step " + std::to_string(end - 1));
      if (first_hash && first > end)
        c.fail(row, "steps " + std::to_string(end) + " .. " + std::to_string(first - 1) + " have no hash");
      if (!first_hash) first_hash = first;
      end = checked_add(first, n, path, row, "first_step + count");
      hashes += n;
    }
  }
  if (!first_hash) end = ex.first_step;
  ex.end_step = end;
  if (end > kMaxSessionSteps) c.fail("hash_runs", "the hashes end beyond step 2^40");

  // meta.steps counts the steps recorded (for an excerpt, up to its end: it holds steps
  // excerpt_from_step .. steps - 1): every one of them has a hash. A file whose writer was killed
  // ('recording') may hold the hash of one step more: the checkpoint after a step is committed
  // before the step is counted as ended.
  const int64_t base = c.meta_int("excerpt_from_step", 0, ex.steps, false).value_or(0);
  const int64_t want = ex.steps - base;
  const bool killed = ex.status == "recording";
  if (!(hashes == want || (killed && hashes == want + 1))) {
    if (hashes == 0)
      c.fail("hash_runs", "no hash at all, but meta.steps says " + std::to_string(ex.steps) + " steps were recorded" +
                              (base ? " from step " + std::to_string(base) : ""));
    c.fail("hash_runs", "the hashes cover " + std::to_string(hashes) + " steps (" + std::to_string(*first_hash) + " .. " +
                            std::to_string(end - 1) + "), but meta.steps is " + std::to_string(ex.steps) +
                            (base ? " from step " + std::to_string(base) : "") +
                            " (every recorded step has a hash; the tables disagree)");
  }
  const int64_t lo = first_hash ? std::min(*first_hash, ex.first_step) : ex.first_step;

  // Rows keyed by step lie within the hashed steps (rejected lines may also arrive after the last
  // step, at step `end`: a live stream's trailing malformed lines).
  for (const char* t : {"samples", "events", "rejected_samples"}) {
    const Checker::Range r = c.step_range(t);
    if (r.empty) continue;
    const int64_t hi = std::string(t) == "rejected_samples" ? end : end - 1;
    if (r.lo < lo)
      c.fail(std::string(t) + " row step=" + std::to_string(r.lo), "is before the first recorded step " + std::to_string(lo));
    if (r.hi > hi)
      c.fail(std::string(t) + " row step=" + std::to_string(r.hi),
             "is after the last recorded step " + std::to_string(end - 1) + " (meta.steps " + std::to_string(ex.steps) + ")");
  }
  {
    Stmt s = db.prepare("SELECT id, typeof(id) FROM tools WHERE typeof(id) != 'integer' OR id < 0 OR id > 2147483647"
                        " LIMIT 1",
                        "tools");
    if (s.step()) c.fail("tools row id=" + s.text(0), "tool id is not an integer in [0, 2^31)");
  }

  // The row counts recorded at finish (absent while recording) match the tables.
  for (const char* t : {"samples", "rejected_samples", "events", "checkpoints", "hashes"}) {
    const std::string key = std::string("count_") + t;
    const std::optional<int64_t> want = c.meta_int(key.c_str(), 0, INT64_MAX, false);
    if (!want) continue;
    const int64_t have = std::string(t) == "hashes" ? hashes
                                                    : db.query_i64(std::string("SELECT count(*) FROM ") + t, t);
    if (have != *want)
      c.fail("meta." + key, "says " + std::to_string(*want) + " rows, table " + (std::string(t) == "hashes" ? "hash_runs" : t) +
                                " holds " + std::to_string(have));
  }
  return ex;
}

}  // namespace record::detail
