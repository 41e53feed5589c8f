// staplesim render DB --out DIR: replays a session and writes numbered PNG frames (optionally an
// MP4 through ffmpeg). Seeks through checkpoints when --from is late; skins only written frames.
//
// Frame f shows the state at step StepClock::step_at(from + f / fps) = round((from + f / fps) / dt) (State::step, i.e. after that many
// steps), clamped to the session's end. An excerpt (record/excerpt.hpp) starts at its first
// checkpoint, so --from defaults to the session's first replayable step, not to 0.
//
// PNG encoding and writing (and feeding ffmpeg) run on one worker thread while the main thread
// replays and renders the next frame (bench render: re-simulation, rendering and zlib are all
// single-threaded CPU work apart from llvmpipe's rasteriser threads). Frames are handed over in
// order and each image is encoded by the same deterministic encoder, so the files are the same
// bytes as with --serial (tested).
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include "cli/command.hpp"
#include "cli/time_option.hpp"
#include "cli/progress.hpp"
#include "record/excerpt.hpp"
#include "replay/png_write.hpp"
#include "replay/scene_draw.hpp"
#include "replay/session_replay.hpp"
#include "sim/step_clock.hpp"

namespace {

struct RenderOptions {
  std::string db, out, size = "640x480", camera, backend = "auto", video;
  double fps = 30, from = std::nan(""), to = -1;
  int msaa = 4;
  bool serial = false;
};

// Encodes and writes frames (and pipes them to ffmpeg) in the order they are submitted: inline when
// serial, else on one worker thread with at most one frame waiting (bounded memory).
class FrameSink {
 public:
  FrameSink(std::string dir, FILE* ffmpeg, bool serial) : dir_(std::move(dir)), ffmpeg_(ffmpeg), serial_(serial) {
    if (!serial_) worker_ = std::thread([this] { loop(); });
  }
  ~FrameSink() {
    try {
      finish();
    } catch (...) {  // only reached while another exception unwinds the render loop
    }
  }
  void submit(int64_t index, replay::Image img) {
    if (serial_) return write(index, img);
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait(lk, [&] { return !job_ || error_; });
    rethrow();
    job_.emplace(index, std::move(img));
    lk.unlock();
    cv_.notify_all();
  }
  // Waits for the last frame; rethrows a write error of the worker (e.g. a full disk).
  void finish() {
    if (worker_.joinable()) {
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return !job_ || error_; });
        quit_ = true;
      }
      cv_.notify_all();
      worker_.join();
      std::lock_guard<std::mutex> lk(mu_);
      rethrow();
    }
  }

 private:
  void write(int64_t index, const replay::Image& img) {
    char name[64];
    std::snprintf(name, sizeof name, "frame_%06" PRId64 ".png", index);
    replay::write_png((std::filesystem::path(dir_) / name).string(), img);
    if (ffmpeg_) std::fwrite(img.rgba.data(), 1, img.rgba.size(), ffmpeg_);
  }
  void loop() {
    for (;;) {
      std::pair<int64_t, replay::Image> j;
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return job_.has_value() || quit_; });
        if (!job_) return;
        j = std::move(*job_);
      }
      std::exception_ptr err;
      try {
        write(j.first, j.second);
      } catch (...) {
        err = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lk(mu_);
        job_.reset();
        if (err && !error_) error_ = err;
      }
      cv_.notify_all();
      if (err) return;
    }
  }
  void rethrow() {
    if (error_) {
      std::exception_ptr e = error_;
      error_ = nullptr;
      std::rethrow_exception(e);
    }
  }
  std::string dir_;
  FILE* ffmpeg_;
  bool serial_;
  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::optional<std::pair<int64_t, replay::Image>> job_;
  std::exception_ptr error_;
  bool quit_ = false;
};

int run(const RenderOptions& o) {
  int w = 0, h = 0;
  if (std::sscanf(o.size.c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192) {
    std::fprintf(stderr, "staplesim render: --size must be WxH between 16x16 and 8192x8192, got '%s'\n", o.size.c_str());
    return cli::kUsage;
  }
  if (!(o.fps > 0 && o.fps <= 1000)) {
    std::fprintf(stderr, "staplesim render: --fps must be in (0, 1000]\n");
    return cli::kUsage;
  }
  replay::Replayer rp(o.db);
  const sim::Scene& sc = *rp.scene();
  const replay::Camera cam = replay::camera_for(sc, o.camera);
  const double dt = sc.dt;
  const int64_t last = rp.recorded_steps();
  const int64_t first = record::session_span(rp.reader()).first_step;  // > 0 for an excerpt
  const double t_first = first * dt;
  const double t_end = o.to >= 0 ? std::min(o.to, last * dt) : last * dt;
  const double from = std::isnan(o.from) ? t_first : o.from;
  if (!(from >= t_first - 0.5 * dt && from <= t_end)) {
    std::fprintf(stderr, "staplesim render: --from %.3f s is outside the session%s (%.3f .. %.3f s)\n", from,
                 first > 0 ? ", an excerpt," : "", t_first, t_end);
    return cli::kUsage;
  }
  FILE* ffmpeg = nullptr;
  if (!o.video.empty()) {
    if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
      std::fprintf(stderr, "staplesim render: --video needs ffmpeg, which is not installed "
                           "(apt-get install ffmpeg); PNG frames are still written\n");
    } else {
      const std::string cmd = "ffmpeg -loglevel error -y -f rawvideo -pix_fmt rgba -s " + std::to_string(w) + "x" +
                              std::to_string(h) + " -r " + std::to_string(o.fps) +
                              " -i - -pix_fmt yuv420p -vcodec libx264 '" + o.video + "'";
      ffmpeg = popen(cmd.c_str(), "w");
    }
  }
  std::filesystem::create_directories(o.out);
  replay::RendererOptions ropt;
  ropt.msaa_samples = o.msaa;
  auto renderer = replay::Renderer::create(replay::parse_backend(o.backend), w, h, ropt);
  const int64_t nframes = static_cast<int64_t>(std::floor((t_end - from) * o.fps + 1e-9)) + 1;
  // The world at the first frame: restored from the checkpoint at or before it, then stepped.
  const sim::StepClock clock(dt);
  const int64_t first_target = std::max(first, std::min<int64_t>(last, clock.step_at(from)));
  const std::optional<int64_t> checkpoint = rp.reader().checkpoint_at_or_before(first_target);
  std::unique_ptr<sim::World> world = rp.world_at(first_target);
  cli::Progress progress("render", nframes);
  replay::FrameGeometry geo;
  int64_t written = 0;
  {
    FrameSink sink(o.out, ffmpeg, o.serial);
    for (int64_t f = 0; f < nframes; ++f) {
      const int64_t target = std::max(first, std::min<int64_t>(last, clock.step_at(from + f / o.fps)));
      rp.advance(*world, target);
      char text[128];
      std::snprintf(text, sizeof text, "t %.3f s  %s", world->time(), replay::phase_of(*world).c_str());
      replay::build_frame(*world, cam, text, &geo);
      sink.submit(f, renderer->render(geo.frame));
      ++written;
      progress.update(f + 1);
    }
    sink.finish();
  }
  progress.done();
  if (ffmpeg && pclose(ffmpeg) != 0) std::fprintf(stderr, "staplesim render: ffmpeg failed; frames are in %s\n", o.out.c_str());
  std::printf("rendered %" PRId64 " frames (%dx%d, %s, %dx MSAA, %s) to %s\n", written, w, h,
              replay::to_string(renderer->backend()), renderer->msaa_samples(), renderer->gl_description().c_str(),
              o.out.c_str());
  std::printf("first frame at step %" PRId64 " (t = %.3f s): from the checkpoint at step %" PRId64 ", %" PRId64
              " steps replayed\n",
              first_target, first_target * dt, checkpoint.value_or(0), first_target - checkpoint.value_or(0));
  return cli::kOk;
}

cli::Registrar reg({"render", "replay a session off-screen and write PNG frames", [](CLI::App& app) {
                      auto o = std::make_shared<RenderOptions>();
                      app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                      app.add_option("--out", o->out, "directory for frame_NNNNNN.png")->required();
                      app.add_option("--fps", o->fps, "frames per simulated second (default 30)");
                      app.add_option("--size", o->size, "image size WxH (default 640x480)");
                      app.add_option("--from", o->from, "first frame time, s (default: the session's start)")
                          ->check(cli::time_seconds());
                      app.add_option("--to", o->to, "last frame time, s (default: end of session)")
                          ->check(cli::time_seconds());
                      app.add_option("--camera", o->camera, "camera name from the scene (default: its first)");
                      app.add_option("--backend", o->backend, "osmesa, egl or auto (default)")
                          ->check(CLI::IsMember({"auto", "osmesa", "egl"}));
                      app.add_option("--video", o->video, "also encode an MP4 with ffmpeg (if installed)");
                      app.add_option("--msaa", o->msaa, "multisample anti-aliasing samples (0 = off; default 4)")
                          ->check(CLI::Range(0, 16));
                      app.add_flag("--serial", o->serial,
                                   "encode and write PNGs on the rendering thread (default: a second thread)");
                      return [o] { return run(*o); };
                    }});

}  // namespace
