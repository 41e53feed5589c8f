// staplesim bench score: time to score one session (the shipped expert, ~62 s simulated, recorded
// here first): from events and samples only, and with the replay (re-simulation from step 0 with
// the scoring observers). Also the parts: reading the session for scoring, the replay without
// observers (what the observers add), and the per-row cost of reading a recorded table, against
// which a stored per-step force table (3 tools x steps rows) is estimated.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bench/bench.hpp"
#include "common/data_dir.hpp"
#include "sim/step_clock.hpp"
#include "record/recorder.hpp"
#include "record/session_reader.hpp"
#include "scoring/metrics.hpp"
#include "scoring/replay_observe.hpp"
#include "scoring/score.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double secs(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

template <class F>
double best_of(int n, F&& f) {
  double best = 1e300;
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, secs(t0, Clock::now()));
  }
  return best;
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a;
  in >> a;
  return a;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const std::string data = common::data_dir();
  const std::string db = (fs::temp_directory_path() / ("staplesim_bench_score_" + std::to_string(getpid()) + ".db")).string();
  for (const char* x : {"", "-wal", "-shm"}) fs::remove(db + x);
  const std::string load = load_average();
  {
    auto scene = std::make_shared<const sim::Scene>(sim::load_scene(data + "/side_to_side.json"));
    auto src = sim::open_trajectory(data + "/expert.trajectory.json", *scene);
    sim::World world(scene);
    record::Recorder rec(db, world, {});
    const double seconds = opt.quick ? 5.0 : -1.0;
    record::RecordingObserver obs(rec, src.get());
    sim::RunLimits lim;
    if (seconds >= 0) lim.end_step = sim::StepClock(scene->dt).step_at(seconds);
    const sim::RunOutcome out = sim::run_steps(world, src.get(), {&obs}, lim);
    rec.finish(world, out.stable ? "completed" : "failed:instability");
  }
  const scoring::ScoringConfig cfg = scoring::default_scoring_config(data);
  const int reps = opt.quick ? 1 : 3;
  const record::SessionReader rd(db);
  const int64_t steps = rd.steps_recorded();
  const int64_t samples = rd.counts().samples;
  const double sim_s = steps * rd.session_meta().dt;
  const double t_read = best_of(reps, [&] { (void)scoring::read_session(db); });
  const double t_events = best_of(reps, [&] { (void)scoring::score_session(db, cfg, false); });
  const double t_replay_bare = best_of(1, [&] { scoring::replay_observe(db, {}); });
  const double t_replay = best_of(1, [&] { (void)scoring::score_session(db, cfg, true); });
  int64_t rows = 0;
  const double t_rows = best_of(reps, [&] {
    rows = 0;
    rd.for_each_sample(0, record::kAllSteps, [&](const record::SampleRow&) { ++rows; });
  });
  const double per_row = rows > 0 ? t_rows / rows : 0;
  const double force_table_est = per_row * 3 * steps;  // one row per tool and step
  j["session_steps"] = steps;
  j["simulated_s"] = sim_s;
  j["samples"] = samples;
  j["read_session_s"] = t_read;
  j["score_events_samples_s"] = t_events;
  j["replay_without_observers_s"] = t_replay_bare;
  j["score_with_replay_s"] = t_replay;
  j["sample_row_read_us"] = per_row * 1e6;
  j["stored_force_table_read_estimate_s"] = force_table_est;
  j["machine"] = bench::machine_info();
  j["load_1min"] = load;
  std::printf("score: one session of %.1f s simulated (%lld steps, %lld samples), load %s\n", sim_s,
              static_cast<long long>(steps), static_cast<long long>(samples), load.c_str());
  std::printf("  read for scoring (meta, samples -> per-step poses, events): %8.3f s\n", t_read);
  std::printf("  score, events and samples only:                              %8.3f s\n", t_events);
  std::printf("  replay from step 0 without observers:                        %8.3f s\n", t_replay_bare);
  std::printf("  score with the replay (force, strain, seam observers):       %8.3f s  (%.1fx real time)\n", t_replay,
              sim_s / t_replay);
  std::printf("  reading one recorded row: %.2f us -> a stored force table (3 x %lld rows) ~ %.3f s\n", per_row * 1e6,
              static_cast<long long>(steps), force_table_est);
  if (!opt.results_md.empty()) {
    std::ostringstream md;
    char b[512];
    md << "Command: `staplesim bench score --results bench/RESULTS.md`. Machine: "
       << j["machine"]["cpu"].get<std::string>() << ", " << j["machine"]["hardware_threads"].get<int>() << " hardware threads; "
       << j["machine"]["compiler"].get<std::string>() << "; " << j["machine"]["date"].get<std::string>()
       << ". Load average (1 min) at the start: " << load << " (shared machine).\n\n";
    std::snprintf(b, sizeof b,
                  "The shipped expert session (%.1f s simulated, %lld steps, %lld samples), recorded by the benchmark, "
                  "scored with the default configuration; best of %d runs (the replays: one run).\n\n",
                  sim_s, static_cast<long long>(steps), static_cast<long long>(samples), reps);
    md << b;
    md << "| what | time |\n|---|---|\n";
    std::snprintf(b, sizeof b, "| read for scoring (meta, samples to per-step poses, events) | %.3f s |\n", t_read);
    md << b;
    std::snprintf(b, sizeof b, "| **score, events and samples only** (`--no-replay`) | **%.3f s** |\n", t_events);
    md << b;
    std::snprintf(b, sizeof b, "| replay from step 0, no observers | %.2f s |\n", t_replay_bare);
    md << b;
    std::snprintf(b, sizeof b, "| **score with the replay** (force, strain, seam observers) | **%.2f s** (%.1fx real time) |\n",
                  t_replay, sim_s / t_replay);
    md << b;
    std::snprintf(b, sizeof b, "| reading one recorded row (samples table) | %.2f us |\n\n", per_row * 1e6);
    md << b;
    std::snprintf(b, sizeof b,
                  "Per-step tool force: recomputed by the replay (no format change). A stored force table would be "
                  "%lld rows (3 tools x steps); at the measured %.2f us per row reading it would cost about %.2f s, "
                  "against the replay's %.2f s; but the replay is needed anyway for the strain and seam metrics (the "
                  "state), and the observers add %.2f s (%.0f %%, mostly the strain observer visiting every link "
                  "every step) to the bare replay. So the force stays recomputed (no session format change); "
                  "`--no-replay` scores events and samples in %.2f s when those metrics are not needed. The replay "
                  "is re-simulation: its time is the step time times the steps (on an idle machine 118 us x %lld = "
                  "%.1f s, see the step section); the times above scale with the machine's load.\n",
                  static_cast<long long>(3 * steps), per_row * 1e6, force_table_est, t_replay,
                  std::max(0.0, t_replay - t_replay_bare - t_events),
                  100 * std::max(0.0, t_replay - t_replay_bare - t_events) / t_replay_bare, t_events,
                  static_cast<long long>(steps), 118e-6 * steps);
    md << b;
    bench::write_results_section(opt.results_md, "score: time to score one session", md.str());
  }
  for (const char* x : {"", "-wal", "-shm"}) fs::remove(db + x);
  return 0;
}

bench::BenchRegistrar reg({"score",
                           "time to score one session: events and samples only, and with the replay (force, strain, "
                           "seam observers)",
                           run});

}  // namespace
