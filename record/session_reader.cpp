#include "record/session_reader.hpp"

#include "record/event_json.hpp"
#include "record/mesh_data.hpp"

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "record/checkpoint_codec.hpp"
#include "record/schema.hpp"
#include "record/session_checks.hpp"
#include "record/sqlite_db.hpp"
#include "sim/error.hpp"
#include "sim/world.hpp"

namespace record {

using detail::Db;
using detail::ErrorKind;
using detail::Stmt;
using sim::InputError;

namespace {
namespace fs = std::filesystem;
}  // namespace

struct SessionReader::Impl {
  std::string path;
  Db db;
  int version = 0;
  detail::SessionExtent extent;  // checked at open (record/session_checks.cpp)
  // The last base checkpoint decoded (deltas of one keyframe share it).
  mutable std::optional<std::pair<int64_t, std::string>> base_cache;

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(path, field, what);
  }

  int64_t get_int(const Stmt& s, int col, const char* table, const char* column, int64_t step) const {
    if (s.type(col) != SQLITE_INTEGER)
      fail(std::string(table) + "." + column,
           "expected an INTEGER at step " + std::to_string(step) + ", found " +
               (s.is_null(col) ? std::string("NULL") : "'" + s.text(col) + "'"));
    return s.i64(col);
  }
  template <class T>
  T get_ranged(const Stmt& s, int col, const char* table, const char* column, int64_t step) const {
    const int64_t v = get_int(s, col, table, column, step);
    if (v < static_cast<int64_t>(std::numeric_limits<T>::min()) || v > static_cast<int64_t>(std::numeric_limits<T>::max()))
      fail(std::string(table) + "." + column, "value " + std::to_string(v) + " at step " + std::to_string(step) +
                                                  " is out of range");
    return static_cast<T>(v);
  }

  std::string load(int64_t step, int depth) const {
    if (base_cache && base_cache->first == step) return base_cache->second;
    const std::string field = "checkpoints (step " + std::to_string(step) + ")";
    if (depth > 64) fail(field, "chain of delta checkpoints is too long");
    Stmt s = db.prepare("SELECT encoding, base_step, size, digest, state FROM checkpoints WHERE step = ?1", "checkpoints");
    s.bind(1, step);
    if (!s.step()) fail("checkpoints", "no checkpoint at step " + std::to_string(step));
    const std::string enc = s.text(0);
    const bool has_base = !s.is_null(1);
    const int64_t base_step = has_base ? get_int(s, 1, "checkpoints", "base_step", step) : 0;
    const int64_t size = get_int(s, 2, "checkpoints", "size", step);
    const auto digest = static_cast<uint64_t>(get_int(s, 3, "checkpoints", "digest", step));
    if (s.type(4) != SQLITE_BLOB) fail(field, "state is not a BLOB");
    const std::string stored = s.blob(4);
    s = {};
    if (size < 0) fail(field, "negative size");
    std::optional<std::string> base;
    if (has_base) {
      if (base_step >= step) fail(field, "base_step " + std::to_string(base_step) + " is not before the checkpoint");
      base = load(base_step, depth + 1);
      base_cache = std::make_pair(base_step, *base);
    }
    std::string bytes =
        decode_checkpoint(enc, stored, static_cast<uint64_t>(size), base ? &*base : nullptr, path, field);
    if (bytes_digest(bytes) != digest)
      fail(field, "decoded state does not match its recorded digest (corrupt checkpoint)");
    return bytes;
  }

  std::map<int64_t, std::string> tool_names() const {
    std::map<int64_t, std::string> out;
    Stmt s = db.prepare("SELECT id, name FROM tools", "tools");
    while (s.step()) out[get_int(s, 0, "tools", "id", 0)] = s.text(1);
    return out;
  }
};

SessionReader::SessionReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.path = path;
  r.db = detail::open_session_file(path, &r.version);  // the open-time checks (record/session_open.cpp)
  r.extent = detail::check_session_tables(r.db, path);
}

SessionReader::~SessionReader() = default;
SessionReader::SessionReader(SessionReader&&) noexcept = default;
SessionReader& SessionReader::operator=(SessionReader&&) noexcept = default;

const std::string& SessionReader::path() const { return impl_->path; }
int SessionReader::format_version() const { return impl_->version; }

std::map<std::string, std::string> SessionReader::meta() const {
  std::map<std::string, std::string> out;
  Stmt s = impl_->db.prepare("SELECT key, value FROM meta", "meta");
  while (s.step()) out[s.text(0)] = s.text(1);
  return out;
}

std::string SessionReader::meta_value(const std::string& key) const {
  Stmt s = impl_->db.prepare("SELECT value FROM meta WHERE key = ?1", "meta");
  s.bind_text(1, key);
  if (!s.step()) impl_->fail("meta." + key, "missing");
  return s.text(0);
}

namespace {

template <class T>
T parse_number(const std::string& text, const std::string& file, const std::string& key, int base = 10) {
  T v{};
  const char* b = text.data();
  const char* e = b + text.size();
  if (base == 16) {
    if (text.size() < 3 || text[0] != '0' || (text[1] != 'x' && text[1] != 'X'))
      throw InputError(file, "meta." + key, "'" + text + "' is not a 0x-prefixed hexadecimal number");
    b += 2;
  }
  std::from_chars_result r;
  if constexpr (std::is_floating_point_v<T>) r = std::from_chars(b, e, v);
  else r = std::from_chars(b, e, v, base);
  if (r.ec != std::errc() || r.ptr != e || b == e)
    throw InputError(file, "meta." + key, "'" + text + "' is not a valid number");
  return v;
}

}  // namespace

SessionMeta SessionReader::session_meta() const {
  const auto m = meta();
  auto get = [&](const std::string& k) -> const std::string& {
    auto it = m.find(k);
    if (it == m.end()) impl_->fail("meta." + k, "missing");
    return it->second;
  };
  SessionMeta out;
  out.scene_name = get("scene_name");
  out.scene_json = get("scene_json");
  out.meshes = mesh_blobs();
  out.limb_meshes = limb_meshes();
  out.seed = parse_number<uint64_t>(get("seed"), impl_->path, "seed");
  out.dt = parse_number<double>(get("dt"), impl_->path, "dt");
  if (!(out.dt > 0)) impl_->fail("meta.dt", "time step must be positive, is " + get("dt"));
  out.integrator = get("integrator");
  out.layout_hash = parse_number<uint64_t>(get("layout_hash"), impl_->path, "layout_hash", 16);
  out.participant = get("participant");
  out.cohort = get("cohort");
  out.attempt = parse_number<int64_t>(get("attempt"), impl_->path, "attempt");
  // Study keys came with issue 14: absent in older files (then empty / not synthetic).
  auto opt = [&](const std::string& k) -> std::string {
    auto it = m.find(k);
    return it == m.end() ? std::string() : it->second;
  };
  out.study = opt("study");
  out.experience = opt("experience");
  out.handedness = opt("handedness");
  out.device = opt("device");
  out.synthetic = opt("synthetic") == "1";
  out.checkpoint_interval = parse_number<int64_t>(get("checkpoint_interval"), impl_->path, "checkpoint_interval");
  return out;
}

BuildFingerprint SessionReader::fingerprint() const {
  BuildFingerprint f;
  f.version = meta_value("build_version");
  f.compiler = meta_value("build_compiler");
  f.flags = meta_value("build_flags");
  f.build_type = meta_value("build_type");
  f.system = meta_value("build_system");
  f.cpu_features = meta_value("build_cpu_features");
  const std::map<std::string, std::string> m = meta();  // optional key: absent means unknown
  const auto digest = m.find("build_source_digest");
  if (digest != m.end()) f.source_digest = digest->second;
  if (const auto imp = m.find("build_importer"); imp != m.end()) f.importer = imp->second;
  if (const auto sp = m.find("build_simd_path"); sp != m.end()) f.simd_path = sp->second;
  return f;
}

std::string SessionReader::status() const { return meta_value("status"); }

int64_t SessionReader::steps_recorded() const { return impl_->extent.steps; }
int64_t SessionReader::first_step() const { return impl_->extent.first_step; }
int64_t SessionReader::end_step() const { return impl_->extent.end_step; }

std::string SessionReader::scene_json() const { return meta_value("scene_json"); }

std::vector<sim::MeshBlob> SessionReader::mesh_blobs() const {
  std::vector<sim::MeshBlob> out;
  Stmt s = impl_->db.prepare("SELECT path, size, digest, bytes FROM meshes ORDER BY path", "meshes");
  while (s.step()) {
    sim::MeshBlob b;
    b.path = s.text(0);
    const std::string field = "meshes (" + b.path + ")";
    if (s.type(1) != SQLITE_INTEGER || s.type(2) != SQLITE_INTEGER) impl_->fail(field, "size or digest is not an INTEGER");
    b.bytes = s.blob(3);
    if (static_cast<int64_t>(b.bytes.size()) != s.i64(1))
      impl_->fail(field, "has " + std::to_string(b.bytes.size()) + " bytes, recorded size is " + std::to_string(s.i64(1)));
    if (bytes_digest(b.bytes) != static_cast<uint64_t>(s.i64(2)))
      impl_->fail(field, "bytes do not match the recorded digest (corrupt mesh)");
    out.push_back(std::move(b));
  }
  return out;
}

std::vector<sim::LimbMesh> SessionReader::limb_meshes() const {
  std::vector<sim::LimbMesh> out;
  Stmt s = impl_->db.prepare("SELECT limb, path, vertex_count, triangle_count, digest, data FROM limb_meshes ORDER BY limb",
                             "limb_meshes");
  while (s.step()) {
    const std::string field = "limb_meshes (limb " + std::to_string(s.i64(0)) + ")";
    for (int c : {0, 2, 3, 4})
      if (s.type(c) != SQLITE_INTEGER) impl_->fail(field, "limb, vertex_count, triangle_count or digest is not an INTEGER");
    if (s.i64(0) < 0 || s.i64(0) > UINT32_MAX) impl_->fail(field, "limb index out of range");
    const std::string data = s.blob(5);
    if (bytes_digest(data) != static_cast<uint64_t>(s.i64(4)))
      impl_->fail(field, "data do not match the recorded digest (corrupt mesh)");
    sim::LimbMesh m;
    m.limb = static_cast<uint32_t>(s.i64(0));
    m.path = s.text(1);
    m.mesh = decode_welded_mesh(data, s.i64(2), s.i64(3), impl_->path, field);
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<std::string> SessionReader::tools() const {
  std::vector<std::string> out;
  for (auto& [id, name] : impl_->tool_names()) out.push_back(name);
  return out;
}

void SessionReader::for_each_sample(int64_t from, int64_t to, const std::function<void(const SampleRow&)>& fn) const {
  const Impl& r = *impl_;
  const auto names = r.tool_names();
  const double dt = parse_number<double>(meta_value("dt"), r.path, "dt");
  if (!(dt > 0)) r.fail("meta.dt", "time step must be positive, is " + meta_value("dt"));
  Stmt s = r.db.prepare(
      "SELECT step, seq, tool, time_before_end_us, pos_x_um, pos_y_um, pos_z_um, quat_w, quat_x, quat_y, quat_z, jaw,"
      " buttons FROM samples WHERE step >= ?1 AND step < ?2 ORDER BY step, seq",
      "samples");
  s.bind(1, from).bind(2, to);
  static const char* kQuat[4] = {"quat_w", "quat_x", "quat_y", "quat_z"};
  static const char* kPos[3] = {"pos_x_um", "pos_y_um", "pos_z_um"};
  // The rows of one step are held back until the step is complete: which one is applied is the
  // rule of sim::applied_samples over the step's rows (all of them accepted samples).
  std::vector<SampleRow> step_rows;
  std::vector<int64_t> step_tools;
  auto emit = [&] {
    const std::vector<bool> applied = sim::applied_samples(step_tools);
    for (size_t i = 0; i < step_rows.size(); ++i) {
      step_rows[i].applied = applied[i];
      fn(step_rows[i]);
    }
    step_rows.clear();
    step_tools.clear();
  };
  int64_t end_us = 0;
  while (s.step()) {
    SampleRow row;
    row.step = r.get_int(s, 0, "samples", "step", 0);
    if (!step_rows.empty() && row.step != step_rows.front().step) emit();
    if (step_rows.empty()) end_us = sim::step_end_time_us(dt, row.step);
    row.seq = r.get_ranged<int32_t>(s, 1, "samples", "seq", row.step);
    const int64_t tid = r.get_int(s, 2, "samples", "tool", row.step);
    auto it = names.find(tid);
    if (it == names.end())
      r.fail("samples.tool", "tool id " + std::to_string(tid) + " at step " + std::to_string(row.step) +
                                 " is not in table tools");
    row.tool = it->second;
    // Device times stay within +-2^53 us (exact as doubles, no overflow in later arithmetic).
    constexpr int64_t kMaxUs = int64_t{1} << 53;
    const int64_t before = r.get_int(s, 3, "samples", "time_before_end_us", row.step);
    int64_t device_us = 0;
    if (__builtin_sub_overflow(end_us, before, &device_us) || device_us < -kMaxUs || device_us > kMaxUs)
      r.fail("samples row step=" + std::to_string(row.step) + " seq=" + std::to_string(row.seq),
             "time_before_end_us " + std::to_string(before) + " puts the device time outside +-2^53 us");
    row.q.device_time_us = device_us;
    for (int k = 0; k < 3; ++k) row.q.pos_um[k] = r.get_int(s, 4 + k, "samples", kPos[k], row.step);
    for (int k = 0; k < 4; ++k) row.q.quat[k] = r.get_ranged<int32_t>(s, 7 + k, "samples", kQuat[k], row.step);
    row.q.jaw = r.get_ranged<int32_t>(s, 11, "samples", "jaw", row.step);
    row.q.buttons = r.get_ranged<uint32_t>(s, 12, "samples", "buttons", row.step);
    step_rows.push_back(std::move(row));
    step_tools.push_back(tid);
  }
  emit();
}

std::vector<SampleRow> SessionReader::samples(int64_t from, int64_t to) const {
  std::vector<SampleRow> out;
  for_each_sample(from, to, [&](const SampleRow& r) { out.push_back(r); });
  return out;
}

std::vector<RejectedRow> SessionReader::rejected_samples(int64_t from, int64_t to) const {
  const Impl& r = *impl_;
  std::vector<RejectedRow> out;
  Stmt s = r.db.prepare(
      "SELECT step, seq, tool, raw, reason FROM rejected_samples WHERE step >= ?1 AND step < ?2 ORDER BY step, seq",
      "rejected_samples");
  s.bind(1, from).bind(2, to);
  while (s.step()) {
    RejectedRow row;
    row.step = r.get_int(s, 0, "rejected_samples", "step", 0);
    row.seq = r.get_ranged<int32_t>(s, 1, "rejected_samples", "seq", row.step);
    row.tool = s.text(2);
    row.raw = s.text(3);
    row.reason = s.text(4);
    out.push_back(std::move(row));
  }
  return out;
}

sim::Events SessionReader::events(int64_t from, int64_t to) const {
  const Impl& r = *impl_;
  sim::Events out;
  Stmt s = r.db.prepare(
      "SELECT step, kind, payload FROM events WHERE step >= ?1 AND step < ?2 ORDER BY step, seq", "events");
  s.bind(1, from).bind(2, to);
  while (s.step()) {
    const int64_t step = r.get_int(s, 0, "events", "step", 0);
    out.push_back(event_from_row(step, s.text(1), s.text(2), r.path));
  }
  return out;
}

namespace {
uint64_t le64(const unsigned char* p) {
  uint64_t v = 0;
  for (int b = 7; b >= 0; --b) v = v << 8 | p[b];
  return v;
}
}  // namespace

std::vector<HashRow> SessionReader::hashes(int64_t from, int64_t to) const {
  const Impl& r = *impl_;
  std::vector<HashRow> out;
  Stmt s = r.db.prepare(
      "SELECT first_step, count, hashes FROM hash_runs WHERE first_step < ?2 AND first_step + count > ?1"
      " ORDER BY first_step",
      "hash_runs");
  s.bind(1, from).bind(2, to);
  int64_t next = std::numeric_limits<int64_t>::min();
  while (s.step()) {
    const int64_t first = r.get_int(s, 0, "hash_runs", "first_step", 0);
    const int64_t n = r.get_int(s, 1, "hash_runs", "count", first);
    if (s.type(2) != SQLITE_BLOB) r.fail("hash_runs.hashes", "not a BLOB at first_step " + std::to_string(first));
    const std::string b = s.blob(2);
    const std::string row = "hash_runs row first_step=" + std::to_string(first);
    int64_t want = 0;
    if (n < 1 || __builtin_mul_overflow(n, int64_t{8}, &want) || static_cast<int64_t>(b.size()) != want)
      r.fail(row, std::to_string(b.size()) + " bytes for count " + std::to_string(n));
    if (first < next) r.fail(row, "overlaps the previous run");
    next = detail::checked_add(first, n, r.path, row, "first_step + count");
    const auto* p = reinterpret_cast<const unsigned char*>(b.data());
    for (int64_t i = std::max<int64_t>(0, from - first); i < n && first + i < to; ++i)
      out.push_back({first + i, le64(p + 8 * i)});
  }
  return out;
}

std::optional<uint64_t> SessionReader::hash_at(int64_t step) const {
  const Impl& r = *impl_;
  Stmt s = r.db.prepare(
      "SELECT first_step, count, substr(hashes, 8 * (?1 - first_step) + 1, 8) FROM hash_runs WHERE first_step <= ?1"
      " ORDER BY first_step DESC LIMIT 1",
      "hash_runs");
  s.bind(1, step);
  if (!s.step()) return std::nullopt;
  const int64_t first = r.get_int(s, 0, "hash_runs", "first_step", step);
  const int64_t n = r.get_int(s, 1, "hash_runs", "count", step);
  if (n < 1 || step - first >= n) return std::nullopt;  // first <= step: no overflow
  const std::string b = s.blob(2);
  if (b.size() != 8) r.fail("hash_runs.hashes", "too short for step " + std::to_string(step));
  return le64(reinterpret_cast<const unsigned char*>(b.data()));
}

std::vector<CheckpointInfo> SessionReader::checkpoints() const {
  const Impl& r = *impl_;
  std::vector<CheckpointInfo> out;
  Stmt s = r.db.prepare(
      "SELECT step, encoding, base_step, size, length(state), digest FROM checkpoints ORDER BY step", "checkpoints");
  while (s.step()) {
    CheckpointInfo c;
    c.step = r.get_int(s, 0, "checkpoints", "step", 0);
    c.encoding = s.text(1);
    if (!s.is_null(2)) c.base_step = r.get_int(s, 2, "checkpoints", "base_step", c.step);
    c.size = r.get_int(s, 3, "checkpoints", "size", c.step);
    c.stored_bytes = s.i64(4);
    c.digest = static_cast<uint64_t>(r.get_int(s, 5, "checkpoints", "digest", c.step));
    out.push_back(std::move(c));
  }
  return out;
}

std::optional<int64_t> SessionReader::checkpoint_at_or_before(int64_t step) const {
  Stmt s = impl_->db.prepare("SELECT max(step) FROM checkpoints WHERE step <= ?1", "checkpoints");
  s.bind(1, step);
  if (!s.step() || s.is_null(0)) return std::nullopt;
  return s.i64(0);
}

std::string SessionReader::load_checkpoint(int64_t step) const { return impl_->load(step, 0); }

std::vector<QuestionnaireAnswer> SessionReader::questionnaire() const {
  const Impl& r = *impl_;
  std::vector<QuestionnaireAnswer> out;
  Stmt s = r.db.prepare(
      "SELECT participant, item, scale, answer, free_text FROM questionnaire ORDER BY participant, item",
      "questionnaire");
  while (s.step()) {
    QuestionnaireAnswer a;
    a.participant = s.text(0);
    a.item = s.text(1);
    a.scale = r.get_ranged<int>(s, 2, "questionnaire", "scale", 0);
    if (!s.is_null(3)) a.answer = r.get_ranged<int>(s, 3, "questionnaire", "answer", 0);
    a.free_text = s.text(4);
    out.push_back(std::move(a));
  }
  return out;
}

TableCounts SessionReader::counts() const {
  const Db& db = impl_->db;
  auto n = [&](const char* t) { return db.query_i64(std::string("SELECT count(*) FROM ") + t, t); };
  TableCounts c;
  c.meshes = n("meshes");
  c.tools = n("tools");
  c.samples = n("samples");
  c.rejected_samples = n("rejected_samples");
  c.events = n("events");
  c.hashes = db.query_i64("SELECT coalesce(sum(count), 0) FROM hash_runs", "hash_runs");
  c.checkpoints = n("checkpoints");
  c.questionnaire = n("questionnaire");
  return c;
}

}  // namespace record
