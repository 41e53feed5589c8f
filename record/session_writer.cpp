#include "record/session_writer.hpp"

#include "record/event_json.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>

#include "record/checkpoint_codec.hpp"
#include "record/fingerprint.hpp"
#include "record/mesh_data.hpp"
#include "record/schema.hpp"
#include "record/session_lock.hpp"
#include "record/session_reader.hpp"
#include "record/sqlite_db.hpp"
#include "sim/error.hpp"
#include "sim/world.hpp"

namespace record {

using detail::Db;
using detail::ErrorKind;
using detail::Stmt;

namespace {

std::string utc_now_iso8601() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string shortest_decimal(double d) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, d);
  return std::string(buf, r.ptr);
}

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

void remove_session_files(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(path + suffix, ec);
}

const char* kInsertQuestion =
    "INSERT INTO questionnaire(participant, item, scale, answer, free_text) VALUES (?1, ?2, ?3, ?4, ?5)";

void insert_answer(Stmt& st, const QuestionnaireAnswer& a) {
  st.bind_text(1, a.participant).bind_text(2, a.item).bind(3, int64_t{a.scale});
  if (a.answer) st.bind(4, int64_t{*a.answer});
  else st.bind_null(4);
  st.bind_text(5, a.free_text);
  st.run();
}

}  // namespace

void validate_answer(const QuestionnaireAnswer& a, const std::string& file) {
  const std::string who = "participant '" + a.participant + "' item '" + a.item + "': ";
  if (a.participant.empty()) throw sim::InputError(file, "questionnaire.participant", "empty participant");
  if (a.item.empty()) throw sim::InputError(file, "questionnaire.item", who + "empty item");
  if (a.scale != 5 && a.scale != 7)
    throw sim::InputError(file, "questionnaire.scale", who + "scale " + std::to_string(a.scale) + ", expected 5 or 7");
  if (a.answer && (*a.answer < 1 || *a.answer > a.scale))
    throw sim::InputError(file, "questionnaire.answer",
                          who + "answer " + std::to_string(*a.answer) + " outside 1.." + std::to_string(a.scale));
}

struct SessionWriter::Impl {
  SessionLock lock;  // first member: released last, after the connection is closed
  std::string path;
  WriterOptions opt;
  Db db;
  Stmt ins_sample, ins_rejected, ins_event, ins_hash_run, ins_checkpoint, ins_meta, ins_tool,
      ins_question;
  double dt = 1e-3;  // s, for the samples' input windows (sim::step_end_time_us)
  // The run of consecutive hashes not yet inserted (one hash_runs row at the next commit).
  int64_t run_first = 0;
  std::string run_bytes;  // 8 bytes little-endian per step
  std::optional<int64_t> last_hash_step;
  std::map<std::string, int64_t> tools;
  bool in_txn = false;
  bool finished = false;
  int64_t steps_in_batch = 0;
  int64_t steps_done = 0;
  std::optional<int64_t> last_ended;
  int64_t commits = 0;
  // Compact checkpoints: the last self-contained one, which deltas are taken against.
  std::optional<int64_t> key_step;
  std::string key_bytes;
  size_t key_stored = 0;
  int since_key = 0;

  void prepare_statements() {
    ins_sample = db.prepare(
        "INSERT INTO samples(step, seq, tool, time_before_end_us, pos_x_um, pos_y_um, pos_z_um, quat_w, quat_x, quat_y,"
        " quat_z, jaw, buttons) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
        "samples");
    ins_rejected = db.prepare(
        "INSERT INTO rejected_samples(step, seq, tool, raw, reason) VALUES (?1, ?2, ?3, ?4, ?5)", "rejected_samples");
    ins_event = db.prepare("INSERT INTO events(step, seq, kind, payload) VALUES (?1, ?2, ?3, ?4)", "events");
    ins_hash_run = db.prepare("INSERT INTO hash_runs(first_step, count, hashes) VALUES (?1, ?2, ?3)", "hash_runs");
    ins_checkpoint = db.prepare(
        "INSERT INTO checkpoints(step, encoding, base_step, size, digest, state) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        "checkpoints");
    ins_meta = db.prepare("INSERT OR REPLACE INTO meta(key, value) VALUES (?1, ?2)", "meta");
    ins_tool = db.prepare("INSERT INTO tools(id, name) VALUES (?1, ?2)", "tools");
    ins_question = db.prepare(kInsertQuestion, "questionnaire");
  }

  void meta_text(const std::string& k, const std::string& v) { ins_meta.bind_text(1, k).bind_text(2, v).run(); }
  void meta_int(const std::string& k, int64_t v) { ins_meta.bind_text(1, k).bind(2, v).run(); }

  void begin() {
    if (!in_txn) {
      db.exec("BEGIN");
      in_txn = true;
    }
  }
  // Prepared statements must be finalised before the connection closes (and before VACUUM).
  void release_statements() {
    ins_sample = {};
    ins_rejected = {};
    ins_event = {};
    ins_hash_run = {};
    ins_checkpoint = {};
    ins_meta = {};
    ins_tool = {};
    ins_question = {};
  }
  void flush_hashes() {
    if (run_bytes.empty()) return;
    begin();
    ins_hash_run.bind(1, run_first).bind(2, static_cast<int64_t>(run_bytes.size() / 8)).bind_blob(3, run_bytes).run();
    run_bytes.clear();
  }
  void do_commit() {
    begin();
    flush_hashes();
    meta_int("steps", steps_done);
    db.exec("COMMIT");
    in_txn = false;
    steps_in_batch = 0;
    ++commits;
  }
  void check_open() const {
    if (finished) throw std::logic_error(path + ": session already finished");
  }
  void check_step(int64_t step, const char* what) const {
    check_open();
    if (last_ended && step <= *last_ended)
      throw std::logic_error(path + ": " + what + " for step " + std::to_string(step) + " after step " +
                             std::to_string(*last_ended) + " ended");
  }
  int64_t tool_id(const std::string& name) {
    auto it = tools.find(name);
    if (it != tools.end()) return it->second;
    const auto id = static_cast<int64_t>(tools.size());
    ins_tool.bind(1, id).bind_text(2, name).run();
    tools.emplace(name, id);
    return id;
  }
};

SessionWriter::SessionWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SessionWriter::SessionWriter(SessionWriter&&) noexcept = default;
SessionWriter& SessionWriter::operator=(SessionWriter&&) noexcept = default;

SessionWriter::~SessionWriter() {
  if (!impl_ || impl_->finished) return;
  try {
    if (impl_->in_txn || !impl_->run_bytes.empty()) impl_->do_commit();
  } catch (...) {
    // A destructor must not throw; what was committed before stays valid.
  }
  impl_->db.close();
}

SessionWriter SessionWriter::create(const std::string& path, const SessionMeta& meta, const WriterOptions& options) {
  if (options.batch_steps < 1) throw std::invalid_argument("WriterOptions.batch_steps must be >= 1");
  if (options.keyframe_every < 1) throw std::invalid_argument("WriterOptions.keyframe_every must be >= 1");
  // The path's lock first (record/session_lock.hpp): a file another recorder is writing is never
  // replaced, not even with overwrite (sim::EnvironmentError, exit 5).
  SessionLock lock(path);
  if (std::filesystem::exists(path)) {
    if (!options.overwrite)
      throw sim::InputError(path, "", "file exists; refusing to overwrite it (choose another path or allow overwrite)");
    remove_session_files(path);
  }
  // Create the file atomically: if another process creates it meanwhile, this fails, not overwrites.
  const int fd = ::open(path.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == EEXIST) throw sim::InputError(path, "", "file exists; refusing to overwrite it");
    const int err = errno;
    // A path that cannot exist is the caller's mistake (exit 2); a full, read-only or forbidden
    // file system is the machine's (exit 5).
    if (err == ENOENT || err == ENOTDIR || err == EISDIR || err == ENAMETOOLONG || err == ELOOP)
      throw sim::InputError(path, "", std::string("cannot create the session file: ") + std::strerror(err));
    throw sim::EnvironmentError(path + ": cannot create the session file: " + std::strerror(err));
  }
  ::close(fd);
  // Stale -wal/-shm files of an older file with this name would be taken for this database's.
  std::error_code ec;
  std::filesystem::remove(path + "-wal", ec);
  std::filesystem::remove(path + "-shm", ec);

  auto impl = std::make_unique<Impl>();
  impl->lock = std::move(lock);
  impl->path = path;
  impl->opt = options;
  impl->dt = meta.dt;
  try {
    impl->db = Db(detail::file_uri(std::filesystem::absolute(path).string(), ""), SQLITE_OPEN_READWRITE,
                  ErrorKind::Runtime, path);
    {
      Stmt jm = impl->db.prepare("PRAGMA journal_mode = WAL");
      if (!jm.step() || jm.text(0) != "wal") throw std::runtime_error(path + ": cannot switch to WAL journal mode");
    }
    impl->db.exec("PRAGMA synchronous = NORMAL");
    impl->db.exec("BEGIN");
    impl->in_txn = true;
    impl->db.exec(std::string(session_schema_sql()), "schema");
    impl->prepare_statements();

    Impl& w = *impl;
    const BuildFingerprint fp = current_build();
    w.meta_text("format", std::string(kFormatName));
    w.meta_int("format_version", kFormatVersion);
    w.meta_text("build_version", fp.version);
    w.meta_text("build_compiler", fp.compiler);
    w.meta_text("build_flags", fp.flags);
    w.meta_text("build_type", fp.build_type);
    w.meta_text("build_system", fp.system);
    w.meta_text("build_cpu_features", fp.cpu_features);
    w.meta_text("build_source_digest", fp.source_digest);
    w.meta_text("build_importer", fp.importer);
    w.meta_text("build_simd_path", fp.simd_path);
    w.meta_text("layout_hash", hex64(meta.layout_hash));
    w.meta_text("scene_name", meta.scene_name);
    w.meta_text("scene_json", meta.scene_json);
    w.meta_text("seed", std::to_string(meta.seed));
    w.meta_text("dt", shortest_decimal(meta.dt));
    {
      // The microseconds sim::step_end_time_us works with (whole when within 1e-6 of a whole number),
      // for the samples_full view: INTEGER when whole, else the exact double as REAL.
      double dt_us = meta.dt * 1e6;
      const double r = std::nearbyint(dt_us);
      if (std::fabs(dt_us - r) < 1e-6) dt_us = r;
      if (dt_us == r && std::fabs(r) < 9e15) w.meta_int("dt_us", static_cast<int64_t>(r));
      else w.ins_meta.bind_text(1, "dt_us").bind(2, dt_us).run();
    }
    w.meta_text("integrator", meta.integrator);
    w.meta_text("participant", meta.participant);
    w.meta_text("cohort", meta.cohort);
    w.meta_int("attempt", meta.attempt);
    w.meta_text("study", meta.study);
    w.meta_text("experience", meta.experience);
    w.meta_text("handedness", meta.handedness);
    w.meta_text("device", meta.device);
    w.meta_int("synthetic", meta.synthetic ? 1 : 0);
    w.meta_int("checkpoint_interval", meta.checkpoint_interval);
    w.meta_int("batch_steps", options.batch_steps);
    w.meta_text("status", "recording");
    w.meta_text("started_utc", utc_now_iso8601());

    Stmt ins_mesh = w.db.prepare("INSERT INTO meshes(path, size, digest, bytes) VALUES (?1, ?2, ?3, ?4)", "meshes");
    for (const sim::MeshBlob& m : meta.meshes)
      ins_mesh.bind_text(1, m.path)
          .bind(2, static_cast<int64_t>(m.bytes.size()))
          .bind(3, static_cast<int64_t>(bytes_digest(m.bytes)))
          .bind_blob(4, m.bytes)
          .run();
    Stmt ins_limb = w.db.prepare(
        "INSERT INTO limb_meshes(limb, path, vertex_count, triangle_count, digest, data) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        "limb_meshes");
    for (const sim::LimbMesh& m : meta.limb_meshes) {
      const std::string data = encode_welded_mesh(m.mesh);
      ins_limb.bind(1, static_cast<int64_t>(m.limb))
          .bind_text(2, m.path)
          .bind(3, static_cast<int64_t>(m.mesh.vertices.size()))
          .bind(4, static_cast<int64_t>(m.mesh.triangles.size()))
          .bind(5, static_cast<int64_t>(bytes_digest(data)))
          .bind_blob(6, data)
          .run();
    }
    w.do_commit();  // status 'recording' is on disk before the first step
  } catch (...) {
    impl.reset();
    remove_session_files(path);  // never leave a half-created session behind
    throw;
  }
  return SessionWriter(std::move(impl));
}

void SessionWriter::add_sample(int64_t step, int32_t seq, const std::string& tool, const sim::QuantizedSample& q) {
  Impl& w = *impl_;
  w.check_step(step, "sample");
  w.begin();
  const int64_t tid = w.tool_id(tool);
  // Relative to the end of the step's window: 0 (no bytes in the record) for a sample on it.
  w.ins_sample.bind(1, step).bind(2, int64_t{seq}).bind(3, tid).bind(4, sim::step_end_time_us(w.dt, step) - q.device_time_us);
  for (int k = 0; k < 3; ++k) w.ins_sample.bind(5 + k, q.pos_um[k]);
  for (int k = 0; k < 4; ++k) w.ins_sample.bind(8 + k, int64_t{q.quat[k]});
  w.ins_sample.bind(12, int64_t{q.jaw}).bind(13, int64_t{q.buttons});
  w.ins_sample.run();
}

void SessionWriter::add_rejected(int64_t step, int32_t seq, const std::string& tool, const std::string& raw,
                                 const std::string& reason) {
  Impl& w = *impl_;
  w.check_step(step, "rejected sample");
  w.begin();
  w.ins_rejected.bind(1, step).bind(2, int64_t{seq}).bind_text(3, tool).bind_text(4, raw).bind_text(5, reason).run();
}

void SessionWriter::add_event(const sim::Event& e, int32_t seq) {
  Impl& w = *impl_;
  w.check_step(e.step, "event");
  w.begin();
  w.ins_event.bind(1, e.step).bind(2, int64_t{seq}).bind_text(3, std::string(e.kind())).bind_text(4, event_payload(e)).run();
}

void SessionWriter::add_hash(int64_t step, uint64_t hash) {
  Impl& w = *impl_;
  w.check_step(step, "hash");
  if (w.last_hash_step && step <= *w.last_hash_step)
    throw std::logic_error(w.path + ": hash for step " + std::to_string(step) + " after the hash of step " +
                           std::to_string(*w.last_hash_step));
  w.begin();
  if (!w.run_bytes.empty() && step != w.run_first + static_cast<int64_t>(w.run_bytes.size() / 8)) w.flush_hashes();
  if (w.run_bytes.empty()) w.run_first = step;
  char le[8];
  for (int b = 0; b < 8; ++b) le[b] = static_cast<char>((hash >> (8 * b)) & 0xff);
  w.run_bytes.append(le, 8);
  w.last_hash_step = step;
}

void SessionWriter::add_checkpoint(int64_t step, const std::string& state) {
  add_checkpoint(step, state, impl_->opt.checkpoint_encoding);
}

void SessionWriter::add_checkpoint(int64_t step, const std::string& state, CheckpointEncoding encoding) {
  Impl& w = *impl_;
  w.check_step(step, "checkpoint");
  std::string_view enc;
  std::optional<int64_t> base;
  std::string stored;
  switch (encoding) {
    case CheckpointEncoding::Raw:
      enc = kEncRaw;
      stored = state;
      break;
    case CheckpointEncoding::Zlib:
      enc = kEncZlib;
      stored = encode_checkpoint(kEncZlib, state);
      break;
    case CheckpointEncoding::Compact: {
      // Delta against the last keyframe while the layout length is unchanged and the delta stays
      // clearly smaller than a keyframe; otherwise (first one, topology changed size, state drifted
      // far, or keyframe_every reached) a new self-contained keyframe.
      if (w.key_step && w.key_bytes.size() == state.size() && w.since_key < w.opt.keyframe_every) {
        std::string delta = encode_checkpoint(kEncXorShuffleZlib, state, &w.key_bytes);
        if (delta.size() * 10 < w.key_stored * 9) {
          enc = kEncXorShuffleZlib;
          base = w.key_step;
          stored = std::move(delta);
          ++w.since_key;
          break;
        }
      }
      enc = kEncShuffleZlib;
      stored = encode_checkpoint(kEncShuffleZlib, state);
      w.key_step = step;
      w.key_bytes = state;
      w.key_stored = stored.size();
      w.since_key = 1;
      break;
    }
  }
  w.begin();
  w.ins_checkpoint.bind(1, step).bind_text(2, enc);
  if (base) w.ins_checkpoint.bind(3, *base);
  else w.ins_checkpoint.bind_null(3);
  w.ins_checkpoint.bind(4, static_cast<int64_t>(state.size()))
      .bind(5, static_cast<int64_t>(bytes_digest(state)))
      .bind_blob(6, stored)
      .run();
  w.do_commit();
}

void SessionWriter::add_questionnaire(const QuestionnaireAnswer& a) {
  Impl& w = *impl_;
  w.check_open();
  validate_answer(a, w.path);
  w.begin();
  insert_answer(w.ins_question, a);
}

void SessionWriter::end_step(int64_t step) {
  Impl& w = *impl_;
  w.check_step(step, "end_step");
  w.begin();  // the commit records meta.steps even for a batch of steps without rows
  w.last_ended = step;
  ++w.steps_done;
  if (++w.steps_in_batch >= w.opt.batch_steps) w.do_commit();
}

void SessionWriter::commit() {
  impl_->check_open();
  impl_->do_commit();
}

void SessionWriter::finish(const std::string& status) {
  Impl& w = *impl_;
  w.check_open();
  if (status != "completed" && (status.rfind("failed:", 0) != 0 || status.size() == 7))
    throw std::invalid_argument("session status must be 'completed' or 'failed:<reason>', not '" + status + "'");
  w.begin();
  w.meta_text("status", status);
  w.meta_text("finished_utc", utc_now_iso8601());
  w.flush_hashes();
  for (const char* t : {"samples", "rejected_samples", "events", "checkpoints"})
    w.meta_int(std::string("count_") + t, w.db.query_i64(std::string("SELECT count(*) FROM ") + t, t));
  w.meta_int("count_hashes", w.db.query_i64("SELECT coalesce(sum(count), 0) FROM hash_runs", "hash_runs"));
  w.do_commit();
  // Fold the WAL into the main file and leave the file in rollback-journal mode: a finished session
  // is then a single self-contained file that opens read-only without -wal/-shm side files. If
  // another connection is reading at this moment, the switch is refused (SQLITE_BUSY) and the file
  // simply stays in WAL mode, which readers handle too.
  w.release_statements();
  // Best effort: the session is already committed as completed; a failed VACUUM (e.g. no room for
  // its temporary copy) rolls back and leaves the file as it was.
  if (w.opt.vacuum_on_finish) sqlite3_exec(w.db.get(), "VACUUM", nullptr, nullptr, nullptr);
  sqlite3_exec(w.db.get(), "PRAGMA wal_checkpoint(TRUNCATE)", nullptr, nullptr, nullptr);
  sqlite3_exec(w.db.get(), "PRAGMA journal_mode = DELETE", nullptr, nullptr, nullptr);
  w.db.close();
  w.lock.release();
  w.finished = true;
}

void SessionWriter::abandon() noexcept {
  if (!impl_ || impl_->finished) return;
  Impl& w = *impl_;
  if (w.in_txn) sqlite3_exec(w.db.get(), "ROLLBACK", nullptr, nullptr, nullptr);
  w.in_txn = false;
  w.run_bytes.clear();
  w.release_statements();
  w.db.close();
  w.lock.release();
  w.finished = true;  // nothing more is written, also not by the destructor
}

const std::string& SessionWriter::path() const { return impl_->path; }
int64_t SessionWriter::commits() const { return impl_->commits; }
int64_t SessionWriter::steps_recorded() const { return impl_->steps_done; }
bool SessionWriter::finished() const { return impl_->finished; }

void attach_questionnaire(const std::string& path, const std::vector<QuestionnaireAnswer>& answers,
                          const std::string& answers_file,
                          const std::vector<std::pair<std::string, std::string>>& meta) {
  const std::string& src = answers_file.empty() ? path : answers_file;
  for (const QuestionnaireAnswer& a : answers) validate_answer(a, src);
  {
    SessionReader r(path);  // refuses foreign, newer or corrupt files before anything is written
    std::map<std::pair<std::string, std::string>, bool> seen;
    for (const QuestionnaireAnswer& a : r.questionnaire()) seen[{a.participant, a.item}] = true;
    for (const QuestionnaireAnswer& a : answers) {
      if (seen.count({a.participant, a.item}))
        throw sim::InputError(src, "questionnaire",
                              "participant '" + a.participant + "' item '" + a.item +
                                  "': an answer is already recorded in " + path);
      seen[{a.participant, a.item}] = true;
    }
  }
  const SessionLock lock(path);  // not while a recorder writes it
  Db db(detail::file_uri(std::filesystem::absolute(path).string(), ""), SQLITE_OPEN_READWRITE, ErrorKind::Runtime,
        path);
  db.exec("BEGIN IMMEDIATE");
  Stmt st = db.prepare(kInsertQuestion, "questionnaire");
  for (const QuestionnaireAnswer& a : answers) insert_answer(st, a);
  st = {};
  if (!meta.empty()) {
    Stmt m = db.prepare("INSERT OR REPLACE INTO meta(key, value) VALUES (?1, ?2)", "meta");
    for (const auto& [k, v] : meta) m.bind_text(1, k).bind_text(2, v).run();
  }
  db.exec("COMMIT");
}

}  // namespace record
