// staplesim bench render: off-screen replay rendering of the default scene at 640x480 (two ~6K-
// triangle limbs, the three tools, the table, the staple line, the overlay), per backend, with and
// without MSAA, as `staplesim render` does it for every written frame:
//   frame   build_frame (skinning of both limbs, tool geometry, staple line) + Renderer::render
//           (GL draw, glReadPixels, overlay) + encode_png + writing the file
//   replay  re-simulating the steps between two written frames (Replayer::step: samples from the
//           session file, World::step), reported separately: it depends on the frame rate asked for
//           (1 / fps of simulated time per frame), not on the picture.
// Frames per second = 1 / (mean wall time per frame) of the best of several batches (the machine is
// shared: the best batch is the one least disturbed). "Pipelined" overlaps the PNG encoding and file
// write of frame n with building and rendering frame n + 1 on a second thread, as cmd_render does.
// Benchmark code: libm and wall clocks are fine here; nothing feeds a recorded state.
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cinttypes>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <sys/resource.h>
#include <unistd.h>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "common/data_dir.hpp"
#include "record/recorder.hpp"
#include "replay/png_write.hpp"
#include "replay/render.hpp"
#include "replay/scene_draw.hpp"
#include "replay/session_replay.hpp"
#include "sim/input_source.hpp"
#include "sim/split_join.hpp"
#include "sim/state_editor.hpp"
#include "sim/world.hpp"

namespace fs = std::filesystem;

namespace {

constexpr int kW = 640, kH = 480;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// CPU time of the whole process (all threads: llvmpipe's rasteriser threads, the PNG worker), s.
double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}


struct FrameTimes {
  std::vector<double> build, render, encode, write, total;  // s per frame
};

struct Config {
  replay::Backend backend;
  int msaa;  // requested
  bool pipelined;
};

struct Result {
  Config cfg;
  int samples_used = 1;
  std::string gl;
  double fps = 0;            // best batch
  double fps_median = 0;     // median batch
  double build_ms = 0, render_ms = 0, encode_ms = 0, write_ms = 0;  // medians per frame, best batch
  double png_kb = 0;
  double cpu_ms = 0;         // process CPU time per frame, best batch (less sensitive to the load)
};

// One batch of `n` frames of the (static) joined default-scene world; the overlay text changes per
// frame as in a replay. Returns the wall time of the batch and fills per-frame component times.
double run_batch(replay::Renderer& r, const sim::World& w, const replay::Camera& cam, int n, bool pipelined,
                 const std::string& dir, FrameTimes* ft, double* png_bytes) {
  replay::FrameGeometry geo;
  const double t0 = now_s();
  // Worker for the pipelined variant: encodes and writes one image while the next one is made.
  std::mutex mu;
  std::condition_variable cv;
  std::optional<std::pair<int, replay::Image>> job;
  bool quit = false;
  double enc_sum = 0, write_sum = 0, bytes_sum = 0;
  auto encode_write = [&](int f, const replay::Image& img, double* enc, double* wr) {
    const double a = now_s();
    const std::string png = replay::encode_png(img);
    const double b = now_s();
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%06d.png", f);
    std::ofstream(dir + name, std::ios::binary).write(png.data(), static_cast<std::streamsize>(png.size()));
    *enc = b - a;
    *wr = now_s() - b;
    bytes_sum += static_cast<double>(png.size());
  };
  std::thread worker;
  if (pipelined)
    worker = std::thread([&] {
      for (;;) {
        std::pair<int, replay::Image> j;
        {
          std::unique_lock<std::mutex> lk(mu);
          cv.wait(lk, [&] { return job.has_value() || quit; });
          if (!job) return;
          j = std::move(*job);
          job.reset();
        }
        cv.notify_all();
        double e = 0, wr = 0;
        encode_write(j.first, j.second, &e, &wr);
        std::lock_guard<std::mutex> lk(mu);
        enc_sum += e;
        write_sum += wr;
      }
    });
  for (int f = 0; f < n; ++f) {
    const double a = now_s();
    char text[96];
    std::snprintf(text, sizeof text, "t %.3f s  fired", 43.0 + f / 30.0);
    replay::build_frame(w, cam, text, &geo);
    const double b = now_s();
    replay::Image img = r.render(geo.frame);
    const double c = now_s();
    ft->build.push_back(b - a);
    ft->render.push_back(c - b);
    if (pipelined) {
      std::unique_lock<std::mutex> lk(mu);
      cv.wait(lk, [&] { return !job.has_value(); });  // at most one image waiting
      job.emplace(f, std::move(img));
      lk.unlock();
      cv.notify_all();
    } else {
      double e = 0, wr = 0;
      encode_write(f, img, &e, &wr);
      ft->encode.push_back(e);
      ft->write.push_back(wr);
    }
  }
  if (pipelined) {
    {
      std::unique_lock<std::mutex> lk(mu);
      cv.wait(lk, [&] { return !job.has_value(); });
      quit = true;
    }
    cv.notify_all();
    worker.join();
    ft->encode.assign(1, enc_sum / n);
    ft->write.assign(1, write_sum / n);
  }
  *png_bytes = bytes_sum / n;
  return now_s() - t0;
}

// Every configuration gets a renderer of its own up front; the batches then go round the
// configurations (batch 1 of each, batch 2 of each, ...), so that all of them see the same changes of
// the machine's load.
std::vector<Result> measure_all(const std::vector<Config>& cfgs, const sim::World& w, const replay::Camera& cam,
                                int frames, int batches, const std::string& dir) {
  std::vector<Result> res(cfgs.size());
  std::vector<std::unique_ptr<replay::Renderer>> rs;
  std::vector<double> best(cfgs.size(), 1e300);
  std::vector<std::vector<double>> fps_all(cfgs.size());
  for (size_t i = 0; i < cfgs.size(); ++i) {
    res[i].cfg = cfgs[i];
    replay::RendererOptions ro;
    ro.msaa_samples = cfgs[i].msaa;
    rs.push_back(replay::Renderer::create(cfgs[i].backend, kW, kH, ro));
    res[i].samples_used = rs.back()->msaa_samples();
    res[i].gl = rs.back()->gl_description();
    FrameTimes warm;
    double bytes = 0;
    run_batch(*rs.back(), w, cam, 3, cfgs[i].pipelined, dir, &warm, &bytes);  // shaders, first allocations
  }
  for (int b = 0; b < batches; ++b)
    for (size_t i = 0; i < cfgs.size(); ++i) {
      FrameTimes ft;
      double bytes = 0;
      const double c0 = process_cpu_s();
      const double t = run_batch(*rs[i], w, cam, frames, cfgs[i].pipelined, dir, &ft, &bytes);
      const double cpu = process_cpu_s() - c0;
      fps_all[i].push_back(frames / t);
      if (t < best[i]) {
        best[i] = t;
        Result& r = res[i];
        r.build_ms = 1e3 * median(ft.build);
        r.render_ms = 1e3 * median(ft.render);
        r.encode_ms = 1e3 * (cfgs[i].pipelined ? mean(ft.encode) : median(ft.encode));
        r.write_ms = 1e3 * (cfgs[i].pipelined ? mean(ft.write) : median(ft.write));
        r.png_kb = bytes / 1024.0;
        r.cpu_ms = 1e3 * cpu / frames;
      }
    }
  for (size_t i = 0; i < cfgs.size(); ++i) {
    res[i].fps = frames / best[i];
    res[i].fps_median = median(fps_all[i]);
  }
  return res;
}

// A short recorded session for the replay measurements: the expert trajectory's first `seconds`
// (the forceps moves towards limb A from 2 s on), recorded in-process as `staplesim record` does.
void record_session(const std::string& db, double seconds) {
  for (const char* s : {"", "-wal", "-shm"}) fs::remove(db + s);
  auto scene = std::make_shared<const sim::Scene>(sim::load_scene(common::data_dir() + "/side_to_side.json"));
  auto src = sim::open_trajectory(common::data_dir() + "/expert.trajectory.json", *scene);
  sim::World world(scene);
  record::RecorderOptions ro;
  ro.participant = "bench-render";
  record::Recorder rec(db, world, ro);
  const int64_t n = static_cast<int64_t>(seconds / scene->dt + 0.5);
  bench::CallbackObserver obs([&](const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) {
    rec.on_step(w, f, r, src->take_malformed());
  });
  sim::RunLimits lim;
  lim.end_step = n;
  sim::run_steps(world, src.get(), {&obs}, lim);
  rec.finish(world, "completed");
}

// Replay cost per written frame: Replayer::step (samples read from the session file, World::step)
// over 1 / fps of simulated time, from t_from to the end of the session; timed per frame, nothing
// rendered.
struct ReplayCost {
  double steps_per_frame = 0;
  double ms_median = 0, ms_mean = 0, ms_best_batch_mean = 0;
  int64_t frames = 0;
};

ReplayCost replay_cost(const std::string& db, double fps, double t_from, int batches) {
  ReplayCost rc;
  replay::Replayer rp(db);
  const int64_t steps = rp.recorded_steps();
  const double dt = rp.scene()->dt;
  rc.steps_per_frame = 1.0 / (fps * dt);
  std::vector<double> all;
  rc.ms_best_batch_mean = 1e300;
  for (int b = 0; b < batches; ++b) {
    std::unique_ptr<sim::World> w = rp.world_at(std::llround(t_from / dt));
    std::vector<double> pf;
    for (int64_t f = 1;; ++f) {
      const int64_t target = std::llround((t_from + f / fps) / dt);
      if (target > steps) break;
      const double a = now_s();
      rp.advance(*w, target);
      pf.push_back(now_s() - a);
    }
    rc.frames = static_cast<int64_t>(pf.size());
    rc.ms_best_batch_mean = std::min(rc.ms_best_batch_mean, 1e3 * mean(pf));
    all.insert(all.end(), pf.begin(), pf.end());
  }
  rc.ms_median = 1e3 * median(all);
  rc.ms_mean = 1e3 * mean(all);
  return rc;
}

// Runs this executable (`staplesim ARGS...`) and waits for it; its exit code, -1 if it did not run.
// (A process of its own: the benchmarks do not reach into the CLI's verbs, bench/ includes no cli/
// header; the start of a process is a few ms of a render of seconds.)
int run_verb(const std::vector<std::string>& args) {
  std::vector<std::string> all{"staplesim"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// `staplesim render DB --out DIR --fps 30 [--serial]` end to end (replay + frames). The two
// encoders' runs alternate, so that both see the same changes of the machine's load.
struct CliRun {
  bool serial = false;
  double best_s = 0, median_s = 0;
  int64_t frames = 0;
};

std::vector<CliRun> cli_render(const std::string& db, const std::string& dir, double fps, int passes, double seconds) {
  std::vector<CliRun> r(2);
  std::vector<double> t[2];
  char fps_s[32];
  std::snprintf(fps_s, sizeof fps_s, "%g", fps);
  for (int k = 0; k < passes; ++k)
    for (int m = 0; m < 2; ++m) {
      fs::remove_all(dir);
      std::vector<std::string> args{"render", db, "--out", dir, "--fps", fps_s};
      if (m == 1) args.push_back("--serial");
      const double a = now_s();
      if (run_verb(args) != 0) std::fprintf(stderr, "bench render: the render verb failed\n");
      t[m].push_back(now_s() - a);
    }
  for (int m = 0; m < 2; ++m) {
    r[m].serial = m == 1;
    r[m].frames = static_cast<int64_t>(std::floor(seconds * fps + 1e-9)) + 1;
    r[m].best_s = *std::min_element(t[m].begin(), t[m].end());
    r[m].median_s = median(t[m]);
  }
  fs::remove_all(dir);
  return r;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const std::string load_before = loadavg();
  const int frames = opt.quick ? 10 : 60, batches = opt.quick ? 2 : 5;
  const std::string tmp = (fs::temp_directory_path() / ("staplesim_bench_render_" + std::to_string(getpid()))).string();
  fs::create_directories(tmp);

  // The world the frames show: the default scene, joined as the stapler does (9 cut layers, the
  // expert session's count), then 0.2 s of settling with no input.
  auto scene = std::make_shared<const sim::Scene>(sim::load_scene(common::data_dir() + "/side_to_side.json"));
  sim::World w(scene);
  sim::split_and_join(sim::testing::edit_state(w), w.limbs(), bench::facing_fire(w.state(), w.limbs(), 9));
  bench::step_n(w, 200);
  const replay::Camera cam = replay::camera_for(*scene, "");
  replay::FrameGeometry geo;
  replay::build_frame(w, cam, "", &geo);
  size_t tris = 0, line_pts = 0;
  for (const replay::DrawMesh& m : geo.frame.meshes) tris += m.triangles->size();
  for (const auto& l : geo.lines) line_pts += l.size();
  std::printf("render bench: %dx%d, %zu triangles (limbs %zu + %zu), %zu staple-line points, %d frames x %d batches\n",
              kW, kH, tris, geo.triangles[0].size(), geo.triangles[1].size(), line_pts, frames, batches);

  std::vector<Config> cfgs;
  for (replay::Backend b : {replay::Backend::Egl, replay::Backend::OSMesa})
    for (int msaa : {4, 0}) cfgs.push_back({b, msaa, false});
  cfgs.push_back({replay::Backend::Egl, 4, true});
  cfgs.push_back({replay::Backend::OSMesa, 4, true});
  const std::vector<Result> results = measure_all(cfgs, w, cam, frames, batches, tmp);
  std::printf("%-8s %-5s %-10s %8s %8s %9s %9s %9s %9s %8s %8s\n", "backend", "msaa", "mode", "fps", "fps-med", "build ms",
              "render ms", "png ms", "write ms", "png KB", "cpu ms");
  for (const Result& r : results)
    std::printf("%-8s %-5d %-10s %8.1f %8.1f %9.2f %9.2f %9.2f %9.2f %8.1f %8.1f\n", replay::to_string(r.cfg.backend),
                r.samples_used, r.cfg.pipelined ? "pipelined" : "serial", r.fps, r.fps_median, r.build_ms, r.render_ms,
                r.encode_ms, r.write_ms, r.png_kb, r.cpu_ms);
  std::fflush(stdout);
  const double fps = 30;
  const double session_s = opt.quick ? 1.0 : 4.0, replay_from = opt.quick ? 0.0 : 2.0;
  const std::string db = tmp + "/bench_render_session.db";
  record_session(db, session_s);
  const int replay_passes = opt.quick ? 1 : 3, cli_passes = opt.quick ? 1 : 5;
  const ReplayCost rc = replay_cost(db, fps, replay_from, replay_passes);
  std::printf("replay: %.1f steps per frame at %.0f fps (%" PRId64 " frames); %.2f ms per frame (median), %.2f ms mean, "
              "best batch mean %.2f ms\n",
              rc.steps_per_frame, fps, rc.frames, rc.ms_median, rc.ms_mean, rc.ms_best_batch_mean);
  const std::vector<CliRun> cli_runs = cli_render(db, tmp + "/cli_frames", fps, cli_passes, session_s);
  for (const CliRun& c : cli_runs) {
    std::printf("staplesim render (%s): %" PRId64 " frames of a %.0f s session in %.2f s best, %.2f s median: %.1f frames/s\n",
                c.serial ? "--serial" : "pipelined", c.frames, session_s, c.best_s, c.median_s, c.frames / c.best_s);
  }
  const std::string load_after = loadavg();
  fs::remove_all(tmp);

  j["size"] = {kW, kH};
  j["triangles"] = tris;
  j["frames_per_batch"] = frames;
  j["batches"] = batches;
  j["loadavg_before"] = load_before;
  j["loadavg_after"] = load_after;
  for (const Result& r : results)
    j["frame"].push_back({{"backend", replay::to_string(r.cfg.backend)},
                          {"msaa_samples", r.samples_used},
                          {"pipelined", r.cfg.pipelined},
                          {"fps_best", r.fps},
                          {"fps_median", r.fps_median},
                          {"build_ms", r.build_ms},
                          {"render_ms", r.render_ms},
                          {"png_encode_ms", r.encode_ms},
                          {"write_ms", r.write_ms},
                          {"png_kb", r.png_kb},
                          {"process_cpu_ms_per_frame", r.cpu_ms},
                          {"gl", r.gl}});
  j["replay"] = {{"fps", fps},
                 {"steps_per_frame", rc.steps_per_frame},
                 {"frames", rc.frames},
                 {"ms_per_frame_median", rc.ms_median},
                 {"ms_per_frame_mean", rc.ms_mean},
                 {"ms_per_frame_best_batch_mean", rc.ms_best_batch_mean}};
  for (const CliRun& c : cli_runs)
    j["cli_render"].push_back({{"serial", c.serial}, {"frames", c.frames}, {"session_s", session_s}, {"best_s", c.best_s},
                               {"median_s", c.median_s}, {"frames_per_s", c.frames / c.best_s}});
  double worst_serial = 1e300;
  for (const Result& r : results)
    if (!r.cfg.pipelined) worst_serial = std::min(worst_serial, r.fps);
  const bool met = worst_serial >= 30;
  j["target_fps"] = 30;
  j["target_met_all_serial_configs"] = met;

  if (!opt.results_md.empty()) {
    std::ostringstream md;
    const nlohmann::json m = bench::machine_info();
    md << "Command: `staplesim bench render --results bench/RESULTS.md`  \n"
       << "Machine: " << m.value("cpu", std::string("?")) << " (" << m.value("hardware_threads", 0)
       << " hardware threads, shared), " << m.value("compiler", std::string("?")) << " "
       << m.value("build_type", std::string("?")) << " " << m.value("flags", std::string("")) << "; "
       << m.value("date", std::string("?")) << "  \n"
       << "Renderer: " << (results.empty() ? std::string("?") : results[0].gl) << " (CPU rasteriser, no GPU)  \n"
       << "Load average (1, 5, 15 min) before: " << load_before << ", after: " << load_after
       << " (other engineers' builds and tests run on the same two cores)\n\n"
       << "Default scene joined at 9 layers and settled 0.2 s: " << tris << " triangles (limbs " << geo.triangles[0].size()
       << " + " << geo.triangles[1].size() << ", tools, table), the staple line (" << geo.lines.size() << " polylines, "
       << line_pts << " points, each drawn twice: the hidden-part and the visible-part pass), the overlay; " << kW << "x" << kH << ". One frame = build_frame (skinning, tool geometry) + "
       << "render (draw, read-back, overlay) + PNG encoding + file write, as `staplesim render` does per written frame. "
       << "fps = frames / wall time of the best of " << batches << " batches of " << frames
       << " frames (median batch beside it; the configurations take turns batch by batch); component times are medians per frame in the best batch. "
       << "Pipelined: PNG encoding and writing of frame n on a second thread while frame n + 1 is built and rendered "
       << "(their times are then not on the critical path).\n\n"
       << "CPU ms = process CPU time per frame (all threads) in the best batch: what the frame costs whatever the load.\n\n"
       << "| backend | MSAA samples | mode | fps (best) | fps (median batch) | build ms | render ms | PNG ms | write ms | PNG KB | CPU ms |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    char buf[1024];
    for (const Result& r : results) {
      std::snprintf(buf, sizeof buf, "| %s | %d | %s | %.1f | %.1f | %.2f | %.2f | %.2f | %.2f | %.0f | %.1f |\n",
                    replay::to_string(r.cfg.backend), r.samples_used, r.cfg.pipelined ? "pipelined" : "serial", r.fps,
                    r.fps_median, r.build_ms, r.render_ms, r.encode_ms, r.write_ms, r.png_kb, r.cpu_ms);
      md << buf;
    }
    std::snprintf(buf, sizeof buf,
                  "\nReplay cost per written frame at %.0f fps, separately (%.1f steps of re-simulation per frame, "
                  "samples read from the session file; %" PRId64 " frames of the expert trajectory's %.0f - %.0f s, %d passes): median %.2f ms, mean %.2f ms, best batch mean %.2f ms.\n\n",
                  fps, rc.steps_per_frame, rc.frames, replay_from, session_s, replay_passes, rc.ms_median, rc.ms_mean, rc.ms_best_batch_mean);
    md << buf;
    md << "`staplesim render` end to end (replay from the start + every frame, default backend and MSAA, "
       << "the real verb run in-process; " << cli_passes << " runs of each, alternating):\n\n| encoder | frames | wall s (best) | wall s (median) | frames/s |\n|---|---|---|---|---|\n";
    for (const CliRun& c : cli_runs) {
      std::snprintf(buf, sizeof buf, "| %s | %" PRId64 " | %.2f | %.2f | %.1f |\n",
                    c.serial ? "--serial (PNG on the rendering thread)" : "default (PNG on a second thread)", c.frames,
                    c.best_s, c.median_s, c.frames / c.best_s);
      md << buf;
    }
    std::string meeting, missing;
    for (const Result& r : results) {
      const std::string name = std::string(replay::to_string(r.cfg.backend)) + " " +
                               (r.samples_used > 1 ? std::to_string(r.samples_used) + "x MSAA" : "no MSAA") +
                               (r.cfg.pipelined ? " pipelined" : "");
      std::string& list = r.fps >= 30 ? meeting : missing;
      list += (list.empty() ? "" : ", ") + name;
    }
    md << "\nTarget: at least 30 fps for a frame (PNG included) on the CPU renderer, best batch under the load above: "
       << (met ? "met by every configuration" : "not met by every configuration") << "; met by: "
       << (meeting.empty() ? "none" : meeting) << "; missed by: " << (missing.empty() ? "none" : missing)
       << ". The median batches show what a loaded machine gives.\n";
    bench::write_results_section(opt.results_md, "render: off-screen replay frames at 640x480", md.str());
  }
  return 0;
}

bench::BenchRegistrar reg({"render",
                           "fps of replay frames at 640x480 (build, render, PNG) per backend and MSAA; replay cost per frame",
                           run});

}  // namespace
