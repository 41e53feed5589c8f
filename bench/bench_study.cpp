// staplesim bench study: the time `staplesim study` takes over about 200 recorded sessions on this
// machine, scoring from events and samples and with replay. The sessions are a synthetic study
// (synth-study: 3 cohorts x 34 participants x 2 attempts = 204 sessions) cut to a few simulated
// seconds each so that making them stays cheap; the study's time per session and per simulated
// second of session is reported so it can be scaled to full-length sessions. Runs the staplesim
// executable itself (/proc/self/exe), as a user would.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bench/bench.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string self_exe() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("cannot find the staplesim executable (/proc/self/exe)");
  buf[n] = 0;
  return buf;
}

double timed(const std::string& cmd) {
  const auto t0 = Clock::now();
  const int st = std::system(cmd.c_str());
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) throw std::runtime_error("failed: " + cmd);
  return s;
}

int run(const bench::Options& o, nlohmann::json& j) {
  const std::string exe = self_exe();
  const int per_cohort = o.quick ? 2 : 34, attempts = 2;
  const double seconds = o.quick ? 0.5 : 1.0;
  const int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const fs::path dir = fs::temp_directory_path() / ("staplesim_bench_study_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const int n = 3 * per_cohort * attempts;
  std::printf("bench study: %d synthetic sessions of %.1f s simulated each, %d jobs\n", n, seconds, jobs);
  const double t_make = timed(exe + " synth-study --per-cohort " + std::to_string(per_cohort) + " --attempts " +
                              std::to_string(attempts) + " --seconds " + std::to_string(seconds) + " --jobs " +
                              std::to_string(jobs) + " --out " + (dir / "synth").string() + " >/dev/null");
  const std::string sessions = (dir / "synth" / "sessions").string();
  const double t_events = timed(exe + " study " + sessions + " --jobs " + std::to_string(jobs) + " --out " +
                                (dir / "study_events").string() + " >/dev/null");
  const double t_replay = timed(exe + " study " + sessions + " --replay --jobs " + std::to_string(jobs) + " --out " +
                                (dir / "study_replay").string() + " >/dev/null");
  const double sim_s = n * seconds;
  std::printf("  recording the sessions (synth-study):      %8.2f s\n", t_make);
  std::printf("  study, scoring from events and samples:    %8.2f s  (%.1f ms per session, %.2f ms per simulated s)\n",
              t_events, 1e3 * t_events / n, 1e3 * t_events / sim_s);
  std::printf("  study, scoring with replay:                %8.2f s  (%.1f ms per session, %.2f ms per simulated s)\n",
              t_replay, 1e3 * t_replay / n, 1e3 * t_replay / sim_s);
  j["sessions"] = n;
  j["simulated_seconds_per_session"] = seconds;
  j["jobs"] = jobs;
  j["record_s"] = t_make;
  j["study_events_s"] = t_events;
  j["study_replay_s"] = t_replay;
  j["machine"] = bench::machine_info();
  if (!o.results_md.empty()) {
    std::ostringstream md;
    const nlohmann::json m = j["machine"];
    md << "Command: `staplesim bench study --results bench/RESULTS.md` (bench/bench_study.cpp). Machine: " << m.dump()
       << ". Load: shared development machine (other builds running).\n\n"
       << "A synthetic study (`synth-study --per-cohort " << per_cohort << " --attempts " << attempts << " --seconds "
       << seconds << "`): " << n << " sessions of " << seconds << " s simulated each, scored by `staplesim study` with "
       << jobs << " jobs.\n\n"
       << "| step | wall-clock s | per session ms | per simulated second ms |\n|---|---:|---:|---:|\n";
    char row[256];
    std::snprintf(row, sizeof row, "| record the sessions (synth-study) | %.2f | %.1f | %.2f |\n", t_make, 1e3 * t_make / n, 1e3 * t_make / sim_s);
    md << row;
    std::snprintf(row, sizeof row, "| study, scoring from events and samples | %.2f | %.1f | %.2f |\n", t_events, 1e3 * t_events / n, 1e3 * t_events / sim_s);
    md << row;
    std::snprintf(row, sizeof row, "| study, scoring with replay | %.2f | %.1f | %.2f |\n", t_replay, 1e3 * t_replay / n, 1e3 * t_replay / sim_s);
    md << row;
    bench::write_results_section(o.results_md, "study: a validation study over " + std::to_string(n) + " sessions", md.str());
  }
  fs::remove_all(dir);
  return 0;
}

bench::BenchRegistrar reg({"study", "staplesim study over ~200 synthetic sessions: scoring from events and samples, and with replay", run});

}  // namespace
