// staplesim bench record: what recording costs and what replay gives, on the default scene driven by
// the shipped expert trajectory (sessions/expert.trajectory.json; a generated 60 s trajectory moving
// all three tools if it is absent):
//   - step time without and with recording; the recorder's time on the simulation thread per step
//     (copying the step's rows, the state hash, handing batches to the writer thread) measured around
//     Recorder::on_step, the checkpoint steps (serialise once a simulated second) reported
//     separately; the writer thread's CPU time (inserts, commits, checkpoint encoding; on the other
//     core) per step; the wall-clock of the two runs;
//   - the session file per simulated minute, by table (SQLite's dbstat, or page counts without it);
//   - headless verification speed (replay::verify: re-simulation, hash of every step, events), and
//     seeking (world_at) and excerpt cost.
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/stepping.hpp"
#include "common/data_dir.hpp"
#include "record/excerpt.hpp"
#include "record/recorder.hpp"
#include "replay/session_replay.hpp"
#include "sim/input_source.hpp"
#include "sim/world.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double secs(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Fallback input: all three tools moving smoothly for 60 s (every sample at the device rate).
std::string generated_trajectory() {
  nlohmann::json t;
  t["staplesim_trajectory"] = 1;
  t["scene"] = "side_to_side";
  t["generator"] = "bench/bench_record.cpp";
  nlohmann::json f = nlohmann::json::array(), a = nlohmann::json::array(), c = nlohmann::json::array();
  for (int s = 0; s <= 60; s += 5) {
    const double u = (s % 10) / 10.0;
    f.push_back({{"t_s", s}, {"position_mm", {-60 + 30 * u, 10 * u, 80 - 30 * u}}, {"jaw", 1 - 0.5 * u}});
    a.push_back({{"t_s", s}, {"position_mm", {-100 + 60 * u, 17, 17}}});
    c.push_back({{"t_s", s}, {"position_mm", {-100 + 60 * u, -17, 17}}});
  }
  t["tools"]["forceps"]["keyframes"] = f;
  t["tools"]["anvil"]["keyframes"] = a;
  t["tools"]["cartridge"]["keyframes"] = c;
  return t.dump();
}

struct Input {
  std::string name;  // what drove the scene
  std::string text;  // trajectory JSON
};

Input input_trajectory() {
  const std::string p = common::data_dir() + "/expert.trajectory.json";
  if (fs::exists(p)) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return {"sessions/expert.trajectory.json", ss.str()};
  }
  return {"a generated 60 s trajectory (sessions/expert.trajectory.json absent)", generated_trajectory()};
}

struct RunTimes {
  int64_t steps = 0, checkpoint_steps = 0, record_steps = 0;
  double step_s = 0;        // input frames + World::step
  double record_s = 0;      // Recorder::on_step on steps without a checkpoint
  double checkpoint_s = 0;  // Recorder::on_step on checkpoint steps (includes that step's rows)
  double create_s = 0, finish_s = 0;
  std::string status = "completed";  // or where it went unstable
  // Per block of 100 steps (one batched commit each): step time and recorder time (checkpoint steps
  // left out of both), us per step. Their medians are robust to preemption on a shared machine.
  std::vector<double> block_step_us, block_record_us;
  // The state hash alone, timed by a second World::hash call right after on_step (not counted in
  // the recorder's time): the same work the recorder does for the hashes table, under the same load.
  std::vector<double> block_hash_us;
  double wall_s = 0;   // the whole run: create .. finish, without probe_s
  double probe_s = 0;  // the bench's own timed hash calls (hash blocks)
  record::WriterThreadStats writer;
};

// A noisier input (what a real device gives): every quaternion component slightly turned, the
// device clock anywhere in the step's input window, +-30 um of position noise. Deterministic.
void jitter(sim::InputFrame& f, int64_t k, double dt) {
  const int64_t lo = sim::step_end_time_us(dt, k - 1), hi = sim::step_end_time_us(dt, k);
  uint64_t i = 0;
  for (sim::HapticSample& s : f.samples) {
    uint64_t r = static_cast<uint64_t>(k) * 0x9E3779B97F4A7C15ull + (++i) * 0xBF58476D1CE4E5B9ull;
    r ^= r >> 31;
    r *= 0x94D049BB133111EBull;
    r ^= r >> 29;
    auto u = [&](int sh) { return static_cast<double>((r >> sh) & 0xffff) / 65535.0 - 0.5; };  // [-0.5, 0.5]
    const int64_t span = hi - lo;
    if (span > 1) s.device_time_us = std::max(lo + 1, hi - static_cast<int64_t>(r % static_cast<uint64_t>(span)));
    s.position_mm.x += 0.06 * u(0);
    s.position_mm.y += 0.06 * u(16);
    s.position_mm.z += 0.06 * u(32);
    sim::Quat q = s.orientation;
    q.x += 0.02 * u(48);
    q.y += 0.02 * u(8);
    q.z += 0.02 * u(24);
    const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    s.orientation = {q.w / n, q.x / n, q.y / n, q.z / n};
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// The trajectory's frames (jittered if `noisy`), noting when the step's frame was asked for.
class TimedInput : public sim::InputSource {
 public:
  TimedInput(sim::InputSource& src, bool noisy, double dt) : src_(src), noisy_(noisy), dt_(dt) {}
  bool next(int64_t k, sim::InputFrame& out) override {
    started = Clock::now();
    const bool more = src_.next(k, out);
    if (noisy_) jitter(out, k, dt_);
    return more;
  }
  int64_t end_time_us() const override { return src_.end_time_us(); }
  std::vector<sim::MalformedLine> take_malformed() override { return src_.take_malformed(); }
  Clock::time_point started;

 private:
  sim::InputSource& src_;
  bool noisy_;
  double dt_;
};

// Steps the scene with the trajectory until it ends (or max_steps); records into `db` if not empty.
RunTimes timed_run(const std::shared_ptr<const sim::Scene>& sc, const Input& in, int64_t max_steps,
                   const std::string& db, bool noisy = false) {
  RunTimes t;
  const auto w0 = Clock::now();
  auto src = sim::open_trajectory_text(in.text, in.name, *sc);
  sim::World w(sc);
  std::unique_ptr<record::Recorder> rec;
  if (!db.empty()) {
    for (const char* x : {"", "-wal", "-shm", "-journal"}) fs::remove(db + x);
    const auto a = Clock::now();
    rec = std::make_unique<record::Recorder>(db, w, record::RecorderOptions{});
    t.create_s = secs(a, Clock::now());
  }
  const int64_t interval = std::max<int64_t>(1, std::llround(1.0 / sc->dt));
  double bs = 0, br = 0, bh = 0;
  uint64_t sink = 0;
  int bn = 0;
  // The step is timed from before the source gives its frame to after World::step.
  TimedInput input(*src, noisy, sc->dt);
  bench::CallbackObserver obs([&](const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) {
    const Clock::time_point a = input.started, b = Clock::now();
    t.step_s += secs(a, b);
    bool checkpoint = false;
    // Alternate 100-step blocks: in "hash" blocks the state hash is timed alone right after the
    // step, as the recorder's own call would run (cold cache), and the recorder's time is not
    // counted (its hash then finds a warm cache); in the other blocks the recorder is timed alone.
    const bool hash_block = rec && (t.steps / 100) % 2 == 1;
    if (rec) {
      const bool due = (w.step_count()) % interval == 0;
      if (hash_block && !due) {
        const auto h0 = Clock::now();
        sink ^= w.hash();
        const double hd = secs(h0, Clock::now());
        bh += hd;
        t.probe_s += hd;
      }
      const auto c0 = Clock::now();
      rec->on_step(w, f, r, src->take_malformed());
      const double d = secs(c0, Clock::now());
      checkpoint = due;
      if (checkpoint) {
        t.checkpoint_s += d;
        ++t.checkpoint_steps;
      } else if (!hash_block) {
        t.record_s += d;
        ++t.record_steps;
        br += d;
      }
    }
    if (!checkpoint) {
      bs += secs(a, b);
      ++bn;
    }
    ++t.steps;
    if (t.steps % 100 == 0) {
      if (bn) {
        t.block_step_us.push_back(bs * 1e6 / bn);
        if (hash_block) t.block_hash_us.push_back(bh * 1e6 / bn);
        else if (rec) t.block_record_us.push_back(br * 1e6 / bn);
      }
      bs = br = bh = 0;
      bn = 0;
    }
    if (!r.stable) t.status = "failed:instability at step " + std::to_string(w.step_count() - 1);
  });
  sim::RunLimits lim;
  lim.end_step = max_steps;
  sim::run_steps(w, &input, {&obs}, lim);
  if (sink == 42) std::fprintf(stderr, " ");  // keeps the timed hash calls
  if (rec) {
    const auto a = Clock::now();
    rec->finish(w, t.status);
    t.finish_s = secs(a, Clock::now());
    t.writer = rec->stats();
  }
  t.wall_s = secs(w0, Clock::now()) - t.probe_s;
  return t;
}

struct TableBytes {
  std::string name;
  int64_t bytes = 0;
};

// Bytes per table (indexes folded into their table) from dbstat; without it, page counts of each
// b-tree are not available and the list stays empty.
std::vector<TableBytes> bytes_by_table(const std::string& db) {
  std::vector<TableBytes> out;
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(h);
    return out;
  }
  sqlite3_stmt* s = nullptr;
  const char* sql =
      "SELECT coalesce((SELECT tbl_name FROM sqlite_schema m WHERE m.name = d.name), d.name) AS t, sum(pgsize) "
      "FROM dbstat d GROUP BY t ORDER BY 2 DESC";
  if (sqlite3_prepare_v2(h, sql, -1, &s, nullptr) == SQLITE_OK) {
    while (sqlite3_step(s) == SQLITE_ROW)
      out.push_back({reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), sqlite3_column_int64(s, 1)});
  }
  sqlite3_finalize(s);
  sqlite3_close(h);
  return out;
}

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const std::string scene_path = common::data_dir() + "/side_to_side.json";
  const auto sc = std::make_shared<const sim::Scene>(sim::load_scene(scene_path));
  const Input in = input_trajectory();
  const int64_t max_steps = opt.quick ? 5000 : -1;  // --quick: the first 5 simulated seconds
  fs::create_directories(opt.out_dir);
  const std::string db = (fs::path(opt.out_dir) / "bench_record.db").string();
  const double dt_us = sc->dt * 1e6;

  std::string load;
  {
    std::ifstream la("/proc/loadavg");
    std::getline(la, load);
    load = load.substr(0, load.find(' '));
  }
  std::fprintf(stderr, "bench record: %s on %s\n", in.name.c_str(), scene_path.c_str());
  std::fprintf(stderr, "  1/5 stepping without recording ...\n");
  const RunTimes base = timed_run(sc, in, max_steps, "");
  std::fprintf(stderr, "  2/5 stepping with recording ...\n");
  const RunTimes rec = timed_run(sc, in, max_steps, db);
  const double sim_s = rec.steps * sc->dt, minutes = sim_s / 60;

  // Per-step costs (us) on the simulation thread. The overhead is relative to the step time of the
  // same run (same load).
  const double step_base = base.step_s * 1e6 / base.steps, step_rec = rec.step_s * 1e6 / rec.steps;
  const double rec_plain = rec.record_steps ? rec.record_s * 1e6 / rec.record_steps : 0;
  const double rec_ckpt_each = rec.checkpoint_steps ? rec.checkpoint_s * 1e6 / rec.checkpoint_steps : 0;
  // Means over all steps: ordinary steps at the mean of the blocks timed, checkpoints, create, finish.
  const double rec_all =
      rec_plain * (rec.steps - rec.checkpoint_steps) / rec.steps + (rec.checkpoint_s + rec.finish_s + rec.create_s) * 1e6 / rec.steps;
  const double ckpt_amortised = rec.checkpoint_s * 1e6 / rec.steps;
  // The target is judged on medians over 100-step blocks (each block holds one hand-over).
  const double step_base_med = median(base.block_step_us), step_rec_med = median(rec.block_step_us);
  const double rec_plain_med = median(rec.block_record_us);
  const double best_step = std::min(step_base_med, step_rec_med);  // the least disturbed estimate
  const double overhead_plain = 100 * rec_plain_med / step_rec_med;
  const double overhead_all = 100 * (rec_plain_med + ckpt_amortised) / step_rec_med;
  // The writer thread, on the other core: its CPU time over the run (inserts, commits, encoding).
  const double writer_us = rec.writer.writer_cpu_seconds * 1e6 / rec.steps;
  // Wall-clock of the whole loop (stepping, recording, create and finish) against the plain run.
  const double wall_base = base.wall_s * 1e6 / base.steps, wall_rec = rec.wall_s * 1e6 / rec.steps;
  const double overhead_wall = 100 * (wall_rec - wall_base) / wall_base;

  // File size.
  struct Size {
    int64_t file_bytes = 0, mesh_bytes = 0;
    double per_minute = 0;
    std::vector<TableBytes> tables;
  };
  auto size_of = [&](const std::string& path, double mins) {
    Size z;
    z.file_bytes = static_cast<int64_t>(fs::file_size(path));
    z.tables = bytes_by_table(path);
    for (const TableBytes& t : z.tables)
      if (t.name == "meshes" || t.name == "limb_meshes") z.mesh_bytes += t.bytes;  // both once per file
    z.per_minute = mins > 0 ? (z.file_bytes - z.mesh_bytes) / mins : 0;  // meshes: once per file
    return z;
  };
  const Size size = size_of(db, minutes);
  const int64_t file_bytes = size.file_bytes, mesh_bytes = size.mesh_bytes;
  const double per_minute = size.per_minute;
  const std::vector<TableBytes>& tables = size.tables;
  record::TableCounts counts;
  std::vector<record::CheckpointInfo> cps;
  {
    const record::SessionReader r(db);
    counts = r.counts();
    cps = r.checkpoints();
  }
  int64_t keyframes = 0, ckpt_stored = 0, ckpt_raw = 0, delta_stored = 0, deltas = 0;
  for (const auto& c : cps) {
    keyframes += !c.base_step.has_value();
    ckpt_stored += c.stored_bytes;
    ckpt_raw += c.size;
    if (c.base_step) delta_stored += c.stored_bytes, ++deltas;
  }

  // The same scene and trajectory with device-like noise (jitter above): the realistic size.
  std::fprintf(stderr, "  3/5 recording a jittered input ...\n");
  const std::string db_noisy = (fs::path(opt.out_dir) / "bench_record_noisy.db").string();
  const RunTimes noisy = timed_run(sc, in, max_steps, db_noisy, true);
  const Size size_noisy = size_of(db_noisy, noisy.steps * sc->dt / 60);

  // Verification speed: one worker, and one per hardware thread (VerifyOptions::jobs = 0).
  std::fprintf(stderr, "  4/5 replay verification ...\n");
  replay::VerifyOptions vo1;
  vo1.jobs = 1;
  auto v0 = Clock::now();
  const replay::VerifyReport vr1 = replay::verify(db, vo1);
  const double verify1_s = secs(v0, Clock::now());
  replay::VerifyOptions vo;
  vo.jobs = 0;
  v0 = Clock::now();
  const replay::VerifyReport vr = replay::verify(db, vo);
  const double verify_s = secs(v0, Clock::now());
  const double verify_x = sim_s / verify_s, verify1_x = sim_s / verify1_s;
  const double verify_us = verify_s * 1e6 / std::max<int64_t>(1, vr.steps_checked);

  const double hash_us = median(rec.block_hash_us);

  // Seeking and an excerpt.
  std::fprintf(stderr, "  5/5 seeking and excerpt ...\n");
  double seek_ms = 0;
  int seeks = 0;
  {
    replay::Replayer rp(db);
    for (double frac : {0.25, 0.5, 0.75}) {
      const int64_t target = static_cast<int64_t>(frac * rec.steps) / 1000 * 1000 + 500;  // 0.5 s after a checkpoint
      if (target >= rec.steps) continue;
      const auto a = Clock::now();
      const auto w = rp.world_at(target);
      seek_ms += secs(a, Clock::now()) * 1e3;
      ++seeks;
    }
  }
  seek_ms /= std::max(1, seeks);
  const std::string ex = (fs::path(opt.out_dir) / "bench_record_excerpt.db").string();
  fs::remove(ex);
  const int64_t ex_from = rec.steps / 2 + 500, ex_to = std::min<int64_t>(rec.steps, ex_from + 2000);
  const auto e0 = Clock::now();
  const record::ExcerptResult er = record::write_excerpt(db, ex, {ex_from, ex_to, true});
  const double excerpt_s = secs(e0, Clock::now());
  const replay::VerifyReport evr = replay::verify(ex, {});

  // Table.
  std::ostringstream t;
  t << "Input: " << in.name << ", " << rec.steps << " steps (" << fmt("%.1f", sim_s) << " s simulated), "
    << counts.samples << " samples, " << counts.events << " events, " << counts.checkpoints << " checkpoints ("
    << keyframes << " keyframes); session status " << rec.status
    << (rec.status == "completed" ? "" : " (the input did not run to its end: the numbers cover the steps taken)")
    << ".\n\n";
  t << "| quantity | value | target |\n|---|---|---|\n";
  t << "| step time without recording (input + World::step), median of 100-step blocks / mean | "
    << fmt("%.1f", step_base_med) << " / " << fmt("%.1f", step_base) << " us |  |\n";
  t << "| step time in the recording run, median / mean | " << fmt("%.1f", step_rec_med) << " / " << fmt("%.1f", step_rec)
    << " us |  |\n";
  t << "| recorder on the simulation thread per ordinary step (copy rows, state hash, hand-over), median / mean | "
    << fmt("%.2f", rec_plain_med) << " / " << fmt("%.2f", rec_plain) << " us = " << fmt("%.2f", overhead_plain)
    << " % of a step | <= 5 % |\n";
  t << "| &nbsp; of which the state hash (sim::state_hash timed alone right after the step, in alternate blocks, median) | " << fmt("%.2f", hash_us) << " us = "
    << fmt("%.2f", 100 * hash_us / step_rec_med) << " % of a step |  |\n";
  t << "| &nbsp; of which copying and handing over (the rest) | " << fmt("%.2f", rec_plain_med - hash_us) << " us = "
    << fmt("%.2f", 100 * (rec_plain_med - hash_us) / step_rec_med) << " % of a step |  |\n";
  t << "| recorder on the simulation thread per checkpoint step (serialise; once per simulated second) | "
    << fmt("%.0f", rec_ckpt_each) << " us = " << fmt("%.2f", ckpt_amortised) << " us per step amortised = "
    << fmt("%.2f", 100 * ckpt_amortised / step_rec_med) << " % |  |\n";
  t << "| recorder on the simulation thread all in: ordinary steps + checkpoints (median based) | "
    << fmt("%.2f", rec_plain_med + ckpt_amortised) << " us per step = " << fmt("%.2f", overhead_all)
    << " % | <= 5 % |\n";
  t << "| recorder on the simulation thread, means, incl. create " << fmt("%.0f", rec.create_s * 1e3)
    << " ms and finish (drain, VACUUM) " << fmt("%.0f", rec.finish_s * 1e3) << " ms | " << fmt("%.2f", rec_all)
    << " us per step = " << fmt("%.2f", 100 * rec_all / step_rec) << " % |  |\n";
  t << "| writer thread CPU time (inserts, commits, checkpoint encoding; other core), per step | "
    << fmt("%.2f", writer_us) << " us = " << fmt("%.2f", 100 * writer_us / step_rec_med) << " % of a step; "
    << rec.writer.batches << " batches, " << rec.writer.stalls << " stalls (" << fmt("%.3f", rec.writer.stall_seconds)
    << " s), queue at most " << rec.writer.max_queued_steps << " steps |  |\n";
  t << "| wall-clock of the whole loop, recording vs not (noisy on a shared machine) | " << fmt("%.1f", wall_rec) << " vs "
    << fmt("%.1f", wall_base) << " us per step = " << fmt("%+.1f", overhead_wall) << " % |  |\n";
  t << "| session file | " << fmt("%.2f", file_bytes / 1e6) << " MB for " << fmt("%.1f", sim_s) << " s |  |\n";
  t << "| per simulated minute (without the " << fmt("%.2f", mesh_bytes / 1e6) << " MB of embedded meshes, once per file) | "
    << fmt("%.2f", per_minute / 1e6) << " MB | <= 10 MB |\n";
  for (const TableBytes& tb : tables)
    if (tb.bytes >= 16384)
      t << "| &nbsp; table " << tb.name << " | " << fmt("%.2f", tb.bytes / 1e6) << " MB"
        << (tb.name == "meshes" || tb.name == "limb_meshes" ? " (per file)" : " = " + fmt("%.2f", tb.bytes / 1e6 / minutes) + " MB/min") << " |  |\n";
  t << "| &nbsp; checkpoints stored / serialised | " << fmt("%.2f", ckpt_stored / 1e6) << " / "
    << fmt("%.1f", ckpt_raw / 1e6) << " MB (" << keyframes << " keyframes, " << deltas << " deltas of "
    << fmt("%.1f", deltas ? delta_stored / 1e3 / deltas : 0) << " KB on average) |  |\n";
  t << "| jittered input (device-like: every quaternion component, clock anywhere in the window, +-30 um), per "
       "simulated minute | "
    << fmt("%.2f", size_noisy.per_minute / 1e6) << " MB (";
  {
    const double nm = noisy.steps * sc->dt / 60;
    bool first = true;
    for (const TableBytes& tb : size_noisy.tables)
      if (tb.bytes >= 16384 && tb.name != "meshes" && tb.name != "limb_meshes") {
        t << (first ? "" : ", ") << tb.name << " " << fmt("%.2f", tb.bytes / 1e6 / nm);
        first = false;
      }
  }
  t << "; status " << noisy.status << ") | (not the target) |\n";
  t << "| replay verification, 1 job (headless, every hash and event) | " << fmt("%.1f", verify1_s) << " s = "
    << fmt("%.1f", verify1_x) << "x real time (" << (vr1.ok ? "bit-for-bit" : "DIVERGED") << ") |  |\n";
  t << "| replay verification, jobs = 0 (one per hardware thread) | " << fmt("%.1f", verify_s) << " s = "
    << fmt("%.1f", verify_x) << "x real time (" << fmt("%.1f", verify_us) << " us per step; " << (vr.ok ? "bit-for-bit" : "DIVERGED")
    << ") | >= 10x |\n";
  t << "| upper bound of re-simulation speed (dt / the faster of the two median step times) | "
    << fmt("%.1f", dt_us / best_step) << "x |  |\n";
  t << "| seek (world_at 0.5 s after a checkpoint) | " << fmt("%.0f", seek_ms) << " ms |  |\n";
  t << "| excerpt of " << fmt("%.1f", (ex_to - ex_from) * sc->dt) << " s (from the checkpoint at "
    << fmt("%.0f", er.start_step * sc->dt) << " s) | " << fmt("%.2f", er.excerpt_bytes / 1e6) << " MB = "
    << fmt("%.1f", 100.0 * er.excerpt_bytes / er.source_bytes) << " % of the session, written in "
    << fmt("%.2f", excerpt_s) << " s, " << (evr.ok ? "verifies bit for bit" : "DIVERGED") << " |  |\n";
  std::printf("%s", t.str().c_str());

  j["input"] = in.name;
  j["steps"] = rec.steps;
  j["session_status"] = rec.status;
  j["simulated_s"] = sim_s;
  j["us_per_step_without_recording"] = step_base;
  j["us_per_step_without_recording_median"] = step_base_med;
  j["us_per_step_recording_run_median"] = step_rec_med;
  j["recorder_us_per_plain_step_median"] = rec_plain_med;
  j["us_per_step_recording_run"] = step_rec;
  j["recorder_us_per_plain_step"] = rec_plain;
  j["recorder_us_per_checkpoint_step"] = rec_ckpt_each;
  j["state_hash_us"] = hash_us;
  j["recorder_us_per_step_all_in"] = rec_all;
  j["writer_thread_cpu_us_per_step"] = writer_us;
  j["writer_stalls"] = rec.writer.stalls;
  j["writer_stall_seconds"] = rec.writer.stall_seconds;
  j["writer_max_queued_steps"] = rec.writer.max_queued_steps;
  j["wall_us_per_step_recording"] = wall_rec;
  j["wall_us_per_step_not_recording"] = wall_base;
  j["noisy_input_bytes_per_simulated_minute_without_meshes"] = size_noisy.per_minute;
  j["verify_seconds_jobs_1"] = verify1_s;
  j["overhead_percent_plain"] = overhead_plain;
  j["overhead_percent_all_in"] = overhead_all;
  j["overhead_percent_wall_difference"] = overhead_wall;
  j["file_bytes"] = file_bytes;
  j["mesh_bytes"] = mesh_bytes;
  j["bytes_per_simulated_minute_without_meshes"] = per_minute;
  nlohmann::json tb = nlohmann::json::object();
  for (const TableBytes& x : tables) tb[x.name] = x.bytes;
  j["bytes_by_table"] = tb;
  j["checkpoints"] = counts.checkpoints;
  j["keyframes"] = keyframes;
  j["checkpoint_stored_bytes"] = ckpt_stored;
  j["verify_seconds"] = verify_s;
  j["verify_realtime_factor"] = verify_x;
  j["resimulation_bound_realtime_factor"] = dt_us / best_step;
  j["verify_bit_for_bit"] = vr.ok;
  j["seek_ms"] = seek_ms;
  j["excerpt_bytes"] = er.excerpt_bytes;
  j["excerpt_ratio"] = static_cast<double>(er.excerpt_bytes) / er.source_bytes;
  j["excerpt_seconds"] = excerpt_s;
  j["excerpt_bit_for_bit"] = evr.ok;
  j["targets_met"] = {{"overhead_5_percent", overhead_all <= 5},
                      {"size_10_MB_per_minute", per_minute <= 10e6},
                      {"replay_10x_real_time", verify_x >= 10}};

  if (!opt.results_md.empty()) {
    std::ostringstream md;
    md << "Command: `staplesim bench record" << (opt.quick ? " --quick" : "") << " --results bench/RESULTS.md`  \n";
    md << "Machine: " << j["machine"]["cpu"].get<std::string>() << " (" << j["machine"]["hardware_threads"].get<int>()
       << " hardware threads, shared; two used: simulation and writer thread), " << j["machine"]["compiler"].get<std::string>() << " "
       << j["machine"]["build_type"].get<std::string>() << " " << j["machine"]["flags"].get<std::string>() << "; "
       << j["machine"]["date"].get<std::string>() << "\n\n";
    md << "Default scene (" << sim::integrator_name(sc->integrator.kind) << ", dt = " << dt_us << " us), every sample, every step's hash, "
          "a checkpoint once a simulated second (compact: deltas against a keyframe), WAL with a commit every 100 steps, "
          "SQLite on a writer thread. "
          "The recorder's time on the simulation thread is measured around each Recorder::on_step call; the overhead "
          "is relative to the step time of the same run. The writer thread's CPU time is its thread CPU clock.\n\n";
    md << "Load average (1 min) at the start: " << (load.empty() ? "unknown" : load) << ".\n\n";
    md << t.str();
    md << "\nTargets: recording overhead <= 5 %: " << (overhead_all <= 5 ? "met" : "not met") << " ("
       << fmt("%.1f", overhead_all) << " % on the simulation thread, plus " << fmt("%.1f", writer_us)
       << " us per step of writer-thread CPU on the other core; the state hash of every step alone is " << fmt("%.1f", 100 * hash_us / step_rec_med)
       << " %, copying and hand-over " << fmt("%.1f", 100 * (rec_plain_med - hash_us) / step_rec_med)
       << " %, the checkpoints " << fmt("%.1f", 100 * ckpt_amortised / step_rec_med) << " %); size <= 10 MB per minute: "
       << (per_minute <= 10e6 ? "met" : "not met") << " (" << fmt("%.2f", per_minute / 1e6)
       << " MB; a jittered, device-like input: " << fmt("%.2f", size_noisy.per_minute / 1e6) << " MB); replay >= 10x real time: " << (verify_x >= 10 ? "met" : "not met") << " (" << fmt("%.1f", verify_x)
       << "x; re-simulation cannot beat dt / step time = " << fmt("%.1f", dt_us / best_step) << "x on this machine).\n";
    bench::write_results_section(opt.results_md, "record: recording overhead, session size, replay speed", md.str());
  }
  for (const char* x : {"", "-wal", "-shm", "-journal"}) {
    fs::remove(db + x);
    fs::remove(ex + x);
  }
  for (const char* x : {"", "-wal", "-shm", "-journal"}) fs::remove(db_noisy + x);
  return vr.ok && vr1.ok && evr.ok ? 0 : 3;
}

bench::BenchRegistrar reg({"record",
                           "recording overhead per step, session size per simulated minute by table, replay "
                           "verification speed, seek and excerpt cost",
                           run});

}  // namespace
