#include "record/excerpt.hpp"

#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <vector>

#include "record/checkpoint_codec.hpp"
#include "record/schema.hpp"
#include "record/session_lock.hpp"
#include "record/sqlite_db.hpp"
#include "sim/error.hpp"

namespace record {

using detail::Db;
using detail::ErrorKind;
using detail::Stmt;

namespace {

namespace fs = std::filesystem;

// The source as a file: URI for ATTACH, read-only like SessionReader opens it (immutable for a
// WAL-mode file without its -wal, so that no side files are created).
std::string source_uri(const std::string& path) {
  unsigned char hdr[20] = {};
  {
    std::ifstream in(path, std::ios::binary);
    in.read(reinterpret_cast<char*>(hdr), sizeof hdr);
  }
  std::error_code ec;
  const bool wal_mode = hdr[18] == 2 || hdr[19] == 2;
  std::string query = "mode=ro";
  if (wal_mode && !fs::exists(path + "-wal", ec)) query += "&immutable=1";
  return detail::file_uri(fs::absolute(path).string(), query);
}

std::string hex64(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%016" PRIx64, v);
  return b;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::InputError(path, "", "cannot open for reading");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void remove_files(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(path + suffix, ec);
}

// Removes the temporary file unless released (the excerpt was renamed into place).
struct TempFile {
  std::string path;
  bool keep = false;
  ~TempFile() {
    if (!keep) remove_files(path);
  }
};

}  // namespace

SessionSpan session_span(const SessionReader& r) { return {r.first_step(), r.end_step()}; }

ExcerptResult write_excerpt(const std::string& source, const std::string& out, const ExcerptOptions& o) {
  const SessionReader src(source);  // validates the source (header, application id, version, schema, quick_check)
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (fs::equivalent(source, out, ec)) throw sim::InputError(out, "", "is the source session itself");
    if (!o.overwrite) throw sim::InputError(out, "", "file exists; refusing to overwrite it (--overwrite replaces it)");
  }
  const SessionLock out_lock(out);  // never replace a file a recorder is writing
  const SessionSpan span = session_span(src);
  const std::string range = "steps " + std::to_string(o.from_step) + " .. " + std::to_string(o.to_step);
  const std::string holds = source + " holds steps " + std::to_string(span.first_step) + " .. " +
                            std::to_string(span.end_step) + " (exclusive)";
  if (o.from_step < 0 || o.to_step < 0) throw ExcerptRangeError("excerpt " + range + ": negative step");
  if (o.from_step >= o.to_step)
    throw ExcerptRangeError("excerpt " + range + ": the start must be before the end");
  if (o.from_step < span.first_step || o.to_step > span.end_step)
    throw ExcerptRangeError("excerpt " + range + " is outside the session: " + holds);

  // The checkpoint to start from. A session without any checkpoint replays from the scene (step 0).
  const std::vector<CheckpointInfo> cps = src.checkpoints();
  int64_t start = 0;
  if (const auto c = src.checkpoint_at_or_before(o.from_step)) start = *c;
  else if (!cps.empty())
    throw ExcerptRangeError("excerpt " + range + ": no checkpoint at or before step " + std::to_string(o.from_step));

  ExcerptResult res;
  res.start_step = start;
  res.end_step = o.to_step;
  {
    const std::string bytes = read_all(source);
    res.source_bytes = bytes.size();
    res.source_digest = bytes_digest(bytes);
  }

  // 1. A new file from the project's own schema (schemas/session.sql), never from the source's:
  // nothing of the source's schema (views, triggers, extra tables or columns) reaches the excerpt.
  // Only the window's rows are copied, column by column, from the source attached read-only.
  const std::string lo = std::to_string(start), hi = std::to_string(o.to_step);
  TempFile tmp{out + ".excerpt-tmp-" + std::to_string(::getpid())};
  remove_files(tmp.path);

  {
    Db db(tmp.path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, ErrorKind::Runtime, out);
    sqlite3_db_config(db.get(), SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
    sqlite3_db_config(db.get(), SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, nullptr);
    db.exec("PRAGMA journal_mode = DELETE");
    db.exec(std::string(session_schema_sql()), "schema");
    db.exec("ATTACH " + detail::sql_quote(source_uri(source)) + " AS src", "database");
    db.exec("BEGIN IMMEDIATE");
    const std::string window = " WHERE step >= " + lo + " AND step < " + hi;
    const std::pair<const char*, std::string> copies[] = {
        {"meta", "key, value"},
        {"meshes", "path, size, digest, bytes"},
        {"limb_meshes", "limb, path, vertex_count, triangle_count, digest, data"},
        {"tools", "id, name"},
        {"samples", "step, seq, tool, time_before_end_us, pos_x_um, pos_y_um, pos_z_um, quat_w, quat_x, quat_y, quat_z,"
                    " jaw, buttons"},
        {"rejected_samples", "step, seq, tool, raw, reason"},
        {"events", "step, seq, kind, payload"},
        {"hash_runs", "first_step, count, hashes"},
        {"checkpoints", "step, encoding, base_step, size, digest, state"},
    };
    for (const auto& [t, cols] : copies) {
      std::string where;
      if (std::string(t) == "samples" || std::string(t) == "rejected_samples" || std::string(t) == "events")
        where = window;
      else if (std::string(t) == "hash_runs")
        where = " WHERE first_step < " + hi + " AND first_step + count > " + lo;
      else if (std::string(t) == "checkpoints")
        where = " WHERE step >= " + lo + " AND step <= " + hi;
      db.exec(std::string("INSERT INTO main.") + t + "(" + cols + ") SELECT " + cols + " FROM src." + t + where +
                  (std::string(t) == "checkpoints" ? " ORDER BY step" : ""),
              t);
    }

    // 2. Checkpoints in the window whose delta base is outside it: the first becomes a keyframe, the
    // others deltas against it (when clearly smaller, as the writer decides) or keyframes.
    std::optional<std::string> key_bytes;
    size_t key_stored = 0;
    Stmt upd = db.prepare("UPDATE checkpoints SET encoding = ?1, base_step = ?2, state = ?3 WHERE step = ?4",
                          "checkpoints");
    for (const CheckpointInfo& c : cps) {
      if (c.step < start || c.step > o.to_step) continue;
      const bool base_gone = c.base_step && *c.base_step < start;
      if (c.step == start) {
        const std::string bytes = src.load_checkpoint(c.step);
        if (base_gone) {
          const std::string stored = encode_checkpoint(kEncShuffleZlib, bytes);
          upd.bind_text(1, kEncShuffleZlib).bind_null(2).bind_blob(3, stored).bind(4, c.step);
          upd.run();
          key_stored = stored.size();
          ++res.reencoded_checkpoints;
        } else {
          key_stored = static_cast<size_t>(c.stored_bytes);
        }
        key_bytes = bytes;
        continue;
      }
      if (!base_gone) continue;
      const std::string bytes = src.load_checkpoint(c.step);
      std::string stored;
      std::string_view enc = kEncShuffleZlib;
      bool delta = false;
      if (key_bytes && key_bytes->size() == bytes.size()) {
        stored = encode_checkpoint(kEncXorShuffleZlib, bytes, &*key_bytes);
        delta = stored.size() * 10 < key_stored * 9;
      }
      if (delta) enc = kEncXorShuffleZlib;
      else stored = encode_checkpoint(kEncShuffleZlib, bytes);
      upd.bind_text(1, enc);
      if (delta) upd.bind(2, start);
      else upd.bind_null(2);
      upd.bind_blob(3, stored).bind(4, c.step);
      upd.run();
      ++res.reencoded_checkpoints;
    }
    upd = {};

    // 3. Hash runs across the window's ends are cut (SET sees the old row).
    // Hash runs: drop those outside the window, cut the ones across its ends (SET sees the old row).
    db.exec("UPDATE hash_runs SET hashes = substr(hashes, 8 * (" + lo + " - first_step) + 1), count = count - (" + lo +
                " - first_step), first_step = " + lo + " WHERE first_step < " + lo,
            "hash_runs");
    db.exec("UPDATE hash_runs SET hashes = substr(hashes, 1, 8 * (" + hi + " - first_step)), count = " + hi +
                " - first_step WHERE first_step + count > " + hi,
            "hash_runs");
    if (db.query_i64("SELECT count(*) FROM checkpoints WHERE base_step IS NOT NULL AND base_step NOT IN "
                     "(SELECT step FROM checkpoints)",
                     "checkpoints") != 0)
      throw std::logic_error(out + ": an excerpt checkpoint refers to a deleted base");

    // 4. Meta: where it comes from, which steps it holds, its own row counts.
    res.counts.meshes = db.query_i64("SELECT count(*) FROM meshes");
    res.counts.tools = db.query_i64("SELECT count(*) FROM tools");
    res.counts.samples = db.query_i64("SELECT count(*) FROM samples");
    res.counts.rejected_samples = db.query_i64("SELECT count(*) FROM rejected_samples");
    res.counts.events = db.query_i64("SELECT count(*) FROM events");
    res.counts.hashes = db.query_i64("SELECT coalesce(sum(count), 0) FROM hash_runs");
    res.counts.checkpoints = db.query_i64("SELECT count(*) FROM checkpoints");
    res.counts.questionnaire = 0;
    Stmt put_text = db.prepare("INSERT OR REPLACE INTO meta(key, value) VALUES (?1, ?2)", "meta");
    auto text = [&](const char* k, const std::string& v) {
      put_text.bind_text(1, k).bind_text(2, v);
      put_text.run();
    };
    auto integer = [&](const char* k, int64_t v) {
      put_text.bind_text(1, k).bind(2, v);
      put_text.run();
    };
    text("excerpt_of", source);
    text("excerpt_of_digest", hex64(res.source_digest));
    integer("excerpt_from_step", start);
    integer("excerpt_requested_from_step", o.from_step);
    integer("excerpt_to_step", o.to_step);
    integer("steps", o.to_step);
    integer("count_samples", res.counts.samples);
    integer("count_rejected_samples", res.counts.rejected_samples);
    integer("count_events", res.counts.events);
    integer("count_hashes", res.counts.hashes);
    integer("count_checkpoints", res.counts.checkpoints);
    put_text = {};
    db.exec("COMMIT");
    db.exec("DETACH src");
    db.exec("VACUUM");
  }

  // 5. The result must read back as a valid session before it takes the name `out`.
  { const SessionReader check(tmp.path); }
  if (o.overwrite) remove_files(out);
  fs::rename(tmp.path, out, ec);
  if (ec) throw std::runtime_error(out + ": cannot move the excerpt into place: " + ec.message());
  tmp.keep = true;
  res.excerpt_bytes = fs::file_size(out);
  return res;
}

}  // namespace record
