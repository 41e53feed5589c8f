// Frames at the key events for the debrief report, rendered with the replay renderer.
#include <cstdio>

#include "replay/png_write.hpp"
#include "replay/scene_draw.hpp"
#include "replay/session_replay.hpp"
#include "scoring/report.hpp"

namespace scoring {

std::vector<ReportFrame> render_key_frames(const std::string& db, const ScoreResult& r, const std::string& backend,
                                           int width, int height) {
  replay::Replayer rp(db);
  auto renderer = replay::Renderer::create(replay::parse_backend(backend), width, height);
  const replay::Camera cam = replay::camera_for(*rp.scene(), "");
  std::vector<ReportFrame> out;
  replay::FrameGeometry geo;
  std::unique_ptr<sim::World> world;
  for (const auto& [step, kind] : r.key_events) {  // in step order
    const int64_t at = std::min<int64_t>(step + 1, rp.recorded_steps());  // the state after the event's step
    if (!world || world->step_count() > at || at - world->step_count() > 1000) world = rp.world_at(at);
    rp.advance(*world, at);
    char text[96];
    std::snprintf(text, sizeof text, "t %.2f s  %s", world->time(), kind.c_str());
    replay::build_frame(*world, cam, text, &geo);
    out.push_back({step, kind, replay::encode_png(renderer->render(geo.frame))});
  }
  return out;
}

}  // namespace scoring
