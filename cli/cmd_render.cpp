// staplesim render DB --out DIR: replays a session and writes numbered PNG frames (optionally an
// MP4 through ffmpeg). Seeks through checkpoints when --from is late; skins only written frames.
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/command.hpp"
#include "cli/progress.hpp"
#include "replay/png_write.hpp"
#include "replay/scene_draw.hpp"
#include "replay/session_replay.hpp"

namespace {

struct RenderOptions {
  std::string db, out, size = "640x480", camera, backend = "auto", video;
  double fps = 30, from = 0, to = -1;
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
  replay::Replayer rp(o.db);
  const sim::Scene& sc = *rp.scene();
  const replay::Camera cam = replay::camera_for(sc, o.camera);
  const double dt = sc.dt;
  const int64_t last = rp.recorded_steps();
  const double t_end = o.to >= 0 ? std::min(o.to, last * dt) : last * dt;
  if (o.from < 0 || o.from > t_end) {
    std::fprintf(stderr, "staplesim render: --from %.3f s is outside the session (0 .. %.3f s)\n", o.from, t_end);
    return cli::kUsage;
  }
  std::filesystem::create_directories(o.out);
  auto renderer = replay::Renderer::create(replay::parse_backend(o.backend), w, h);
  const int64_t nframes = static_cast<int64_t>(std::floor((t_end - o.from) * o.fps + 1e-9)) + 1;
  // The world at the first frame: restored from the checkpoint at or before it, then stepped.
  std::unique_ptr<sim::World> world = rp.world_at(static_cast<int64_t>(std::llround(o.from / dt)));
  cli::Progress progress("render", nframes);
  replay::FrameGeometry geo;
  int64_t written = 0;
  for (int64_t f = 0; f < nframes; ++f) {
    const int64_t target = std::min<int64_t>(last, std::llround((o.from + f / o.fps) / dt));
    while (world->step_count() < target && !world->stopped()) rp.step(*world);
    char text[128];
    std::snprintf(text, sizeof text, "t %.3f s  %s", world->time(), replay::phase_of(*world).c_str());
    replay::build_frame(*world, cam, text, &geo);
    const replay::Image img = renderer->render(geo.frame);
    char name[64];
    std::snprintf(name, sizeof name, "frame_%06" PRId64 ".png", f);
    replay::write_png((std::filesystem::path(o.out) / name).string(), img);
    if (ffmpeg) std::fwrite(img.rgba.data(), 1, img.rgba.size(), ffmpeg);
    ++written;
    progress.update(f + 1);
  }
  progress.done();
  if (ffmpeg && pclose(ffmpeg) != 0) std::fprintf(stderr, "staplesim render: ffmpeg failed; frames are in %s\n", o.out.c_str());
  std::printf("rendered %" PRId64 " frames (%dx%d, %s, %s) to %s\n", written, w, h,
              replay::to_string(renderer->backend()), renderer->gl_description().c_str(), o.out.c_str());
  return cli::kOk;
}

cli::Registrar reg({"render", "replay a session off-screen and write PNG frames", [](CLI::App& app) {
                      auto o = std::make_shared<RenderOptions>();
                      app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                      app.add_option("--out", o->out, "directory for frame_NNNNNN.png")->required();
                      app.add_option("--fps", o->fps, "frames per simulated second (default 30)");
                      app.add_option("--size", o->size, "image size WxH (default 640x480)");
                      app.add_option("--from", o->from, "first frame time, s (default 0)");
                      app.add_option("--to", o->to, "last frame time, s (default: end of session)");
                      app.add_option("--camera", o->camera, "camera name from the scene (default: its first)");
                      app.add_option("--backend", o->backend, "osmesa, egl or auto (default)")
                          ->check(CLI::IsMember({"auto", "osmesa", "egl"}));
                      app.add_option("--video", o->video, "also encode an MP4 with ffmpeg (if installed)");
                      return [o] { return run(*o); };
                    }});

}  // namespace
