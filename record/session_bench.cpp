#include "record/session_bench.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>

#include "record/session_reader.hpp"
#include "record/sqlite_db.hpp"

namespace record {

namespace {

class Bytes {
 public:
  std::string s;
  template <class T>
  void pod(T v) {
    const size_t n = s.size();
    s.resize(n + sizeof(T));
    std::memcpy(&s[n], &v, sizeof(T));
  }
};

constexpr double kStepSeconds = 1e-3;

uint64_t splitmix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

std::string synthetic_state_blob(int particles, int links, int64_t step) {
  const double t = static_cast<double>(step) * kStepSeconds;
  const int per_layer = 40;
  const double radius = 0.015, spacing = 0.006;
  auto rest_position = [&](int i, double out[3]) {
    const int layer = i / per_layer, j = i % per_layer;
    const double a = 2 * std::numbers::pi * j / per_layer;
    out[0] = radius * std::cos(a) + 0.01;
    out[1] = radius * std::sin(a) - 0.02;
    out[2] = layer * spacing + 0.05;
  };
  Bytes b;
  b.pod(uint32_t{0x53545354});
  b.pod(uint32_t{1});
  b.pod(int64_t{step});
  b.pod(uint64_t(particles));
  for (int i = 0; i < particles; ++i) {
    double x0[3];
    rest_position(i, x0);
    // Smooth motion whose amplitude falls to zero at the pinned far layer (as the real tissue's
    // does); phases are incommensurate so that no two particles carry the same numbers.
    const int layer = i / per_layer, layers = (particles + per_layer - 1) / per_layer;
    const bool pinned = layer == layers - 1;
    const double amp = pinned ? 0.0 : 0.004 * (1.0 - static_cast<double>(layer) / (layers - 1));
    const double phase = 0.0517 * i;
    for (int k = 0; k < 3; ++k) b.pod(x0[k] + amp * std::sin(1.3 * t + phase + 1.37 * k));  // x
    for (int k = 0; k < 3; ++k) b.pod(amp * 1.3 * std::cos(1.3 * t + phase + 1.37 * k));   // v
    b.pod(pinned ? 0.0 : 1.0 / 5e-5);  // inv_mass
    b.pod(5e-5);                       // mass
  }
  b.pod(uint64_t{0});  // anchors
  b.pod(uint64_t{2});  // tools
  for (int k = 0; k < 2; ++k) {
    for (int c = 0; c < 3; ++c) b.pod(0.02 * std::sin(0.7 * t + k + c));      // position
    for (int c = 0; c < 4; ++c) b.pod(c == 0 ? std::cos(0.1 * t) : 0.1 * std::sin(0.1 * t + c));
    for (int c = 0; c < 3; ++c) b.pod(0.014 * std::cos(0.7 * t + k + c));     // velocity
    b.pod(0.5 + 0.5 * std::sin(t));                                            // jaw
    b.pod(uint32_t{0});                                                        // buttons
    b.pod(int64_t{step * 1000});                                               // last sample time
    for (int c = 0; c < 3; ++c) b.pod(0.1 * std::sin(2.0 * t + c));            // force
    b.pod(uint32_t{0});                                                        // flags
    b.pod(uint64_t{0});                                                        // extra
  }
  b.pod(uint64_t(particles));  // warm starts
  for (int i = 0; i < particles; ++i)
    for (int k = 0; k < 3; ++k) b.pod(1e-6 * std::sin(1.7 * t + 0.0731 * i + 2.11 * k));
  b.pod(uint64_t{0});  // topology_version
  b.pod(uint64_t(links));
  for (int l = 0; l < links; ++l) {
    const auto a = static_cast<uint32_t>(l % particles);
    const int ring = 1 + (l / particles) % 2;
    const auto c = static_cast<uint32_t>((l / particles) % 2 == 0 ? (a + ring) % particles : (a + per_layer * ring) % particles);
    double pa[3], pc[3];
    rest_position(static_cast<int>(a), pa);
    rest_position(static_cast<int>(c), pc);
    b.pod(a);
    b.pod(c);
    b.pod(std::sqrt((pa[0] - pc[0]) * (pa[0] - pc[0]) + (pa[1] - pc[1]) * (pa[1] - pc[1]) + (pa[2] - pc[2]) * (pa[2] - pc[2])));
    b.pod(ring == 1 ? 100.0 : 20.0);  // stiffness
    b.pod(ring == 1 ? 0.05 : 0.01);   // damping
    b.pod(static_cast<uint16_t>(ring));
    b.pod(static_cast<uint8_t>(l / particles % 2));
    b.pod(uint8_t{1});
  }
  const int quads = particles - per_layer;
  b.pod(uint64_t(quads));
  for (int q = 0; q < quads; ++q) {
    const int i = q / per_layer, j = q % per_layer;
    b.pod(uint32_t(i * per_layer + j));
    b.pod(uint32_t(i * per_layer + (j + 1) % per_layer));
    b.pod(uint32_t((i + 1) * per_layer + (j + 1) % per_layer));
    b.pod(uint32_t((i + 1) * per_layer + j));
    b.pod(uint16_t{0});
    b.pod(uint8_t{1});
  }
  b.pod(uint64_t{0});  // cubes
  b.pod(uint64_t{0});  // meshes
  return std::move(b.s);
}

std::string synthetic_smooth_doubles(size_t n, int64_t step) {
  const double t = static_cast<double>(step) * kStepSeconds;
  Bytes b;
  b.s.reserve(n * 8);
  for (size_t i = 0; i < n; ++i) b.pod(0.05 + 0.01 * std::sin(0.9 * t + 0.001 * static_cast<double>(i)));
  return std::move(b.s);
}

sim::QuantizedSample synthetic_sample(int tool, int64_t step, bool noisy) {
  const double t = static_cast<double>(step) * kStepSeconds;
  const double k = tool;
  const uint64_t r = splitmix(static_cast<uint64_t>(step) * 8 + static_cast<uint64_t>(tool));
  sim::QuantizedSample q;
  q.device_time_us = (step + 1) * 1000;  // the end of step `step`'s input window at dt = 1 ms
  if (noisy) q.device_time_us -= static_cast<int64_t>(r % 1000);
  const double pos_mm[3] = {40 * std::sin(0.5 * t + k) + 20 * k, 30 * std::cos(0.3 * t + k), 60 + 20 * std::sin(0.7 * t)};
  for (int c = 0; c < 3; ++c) {
    q.pos_um[c] = std::llround(pos_mm[c] * sim::kPositionQuantumPerMm);
    if (noisy) q.pos_um[c] += static_cast<int64_t>((r >> (10 + 8 * c)) % 61) - 30;  // +-30 um
  }
  if (noisy) {
    // Rotation about a slowly turning axis, angle up to ~70 degrees.
    const double ang = 0.6 + 0.6 * std::sin(0.4 * t + k);
    const double ax[3] = {std::cos(0.2 * t), std::sin(0.2 * t) * 0.6, 0.8};
    const double an = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
    const double qd[4] = {std::cos(ang / 2), std::sin(ang / 2) * ax[0] / an, std::sin(ang / 2) * ax[1] / an,
                          std::sin(ang / 2) * ax[2] / an};
    for (int c = 0; c < 4; ++c) q.quat[c] = static_cast<int32_t>(std::lround(qd[c] * sim::kQuatQuantum));
  }
  q.jaw = static_cast<int32_t>(std::lround((0.5 + 0.5 * std::sin(1.1 * t + k)) * sim::kJawQuantum));
  q.buttons = (step / 700) % 7 == 0 ? 1u : 0u;
  return q;
}

SizeBenchResult bench_session_size(const SizeBenchParams& p) {
  // Inputs are generated first so that only the writer is timed.
  std::vector<sim::QuantizedSample> samples;
  samples.reserve(static_cast<size_t>(p.steps) * static_cast<size_t>(p.tools));
  for (int64_t s = 1; s <= p.steps; ++s)
    for (int k = 0; k < p.tools; ++k) samples.push_back(synthetic_sample(k, s, p.noisy_samples));
  std::vector<std::string> blobs;
  for (int64_t s = p.checkpoint_every; s <= p.steps; s += p.checkpoint_every)
    blobs.push_back(p.all_dynamic_checkpoints ? synthetic_smooth_doubles(p.checkpoint_doubles, s)
                                              : synthetic_state_blob(p.particles, p.links, s));
  std::vector<std::string> tool_names;
  for (int k = 0; k < p.tools; ++k) tool_names.push_back("tool" + std::to_string(k));

  SessionMeta meta;
  meta.scene_name = "synthetic";
  meta.scene_json = R"({"name":"synthetic","dt_ms":1})";
  meta.seed = 7;
  meta.integrator = "implicit_euler";
  meta.participant = "bench";
  meta.cohort = "synthetic";
  meta.checkpoint_interval = p.checkpoint_every;
  WriterOptions opt = p.options;
  opt.overwrite = true;

  SizeBenchResult r;
  const auto t0 = std::chrono::steady_clock::now();
  {
    SessionWriter w = SessionWriter::create(p.path, meta, opt);
    size_t si = 0, bi = 0;
    for (int64_t s = 1; s <= p.steps; ++s) {
      for (int k = 0; k < p.tools; ++k) w.add_sample(s, k, tool_names[static_cast<size_t>(k)], samples[si++]);
      w.add_hash(s, splitmix(static_cast<uint64_t>(s)));
      if (s % p.checkpoint_every == 0) {
        const auto c0 = std::chrono::steady_clock::now();
        w.add_checkpoint(s, blobs[bi++]);
        r.checkpoint_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
      }
      w.end_step(s);
    }
    const auto f0 = std::chrono::steady_clock::now();
    w.finish();
    r.finish_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - f0).count();
  }
  const auto t1 = std::chrono::steady_clock::now();
  r.write_seconds = std::chrono::duration<double>(t1 - t0).count();
  r.microseconds_per_step = r.write_seconds * 1e6 / static_cast<double>(p.steps);
  r.file_bytes = std::filesystem::file_size(p.path);
  r.bytes_per_simulated_minute = static_cast<double>(r.file_bytes) * 60000.0 / static_cast<double>(p.steps);

  SessionReader reader(p.path);
  r.counts = reader.counts();
  for (const CheckpointInfo& c : reader.checkpoints()) {
    r.checkpoint_raw_bytes += static_cast<uint64_t>(c.size);
    r.checkpoint_stored_bytes += static_cast<uint64_t>(c.stored_bytes);
  }
  try {  // dbstat is an optional SQLite feature (SQLITE_ENABLE_DBSTAT_VTAB)
    detail::Db db(detail::file_uri(std::filesystem::absolute(p.path).string(), "mode=ro"), SQLITE_OPEN_READONLY,
                  detail::ErrorKind::Runtime, p.path);
    detail::Stmt s = db.prepare("SELECT name, sum(pgsize) FROM dbstat GROUP BY name ORDER BY 2 DESC");
    while (s.step()) r.bytes_per_table.emplace_back(s.text(0), static_cast<uint64_t>(s.i64(1)));
  } catch (const std::exception&) {
  }
  return r;
}

}  // namespace record
