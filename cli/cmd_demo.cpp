// staplesim demo: the main job on the shipped defaults. Records the scripted expert performance on
// the default scene, verifies the session bit for bit, renders frames of it, exports the joined
// meshes, scores it and writes the debrief report; everything lands in --out.
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/command.hpp"
#include "common/data_dir.hpp"
#include "cli/progress.hpp"
#include "cli/run_loop.hpp"
#include "record/recorder.hpp"
#include "replay/png_write.hpp"
#include "replay/scene_draw.hpp"
#include "replay/session_replay.hpp"
#include "scoring/report.hpp"
#include "scoring/score.hpp"
#include "scoring/step_observer.hpp"
#include "sim/step_clock.hpp"
#include "record/event_json.hpp"

namespace fs = std::filesystem;

namespace {

struct DemoOptions {
  std::string out = "out/demo";
  std::string backend = "auto";
  double fps = 2;
};

int run(const DemoOptions& o) {
  const std::string data = common::data_dir();
  const std::string scene_path = data + "/side_to_side.json", traj = data + "/expert.trajectory.json";
  fs::create_directories(o.out);
  const std::string db = (fs::path(o.out) / "expert.db").string();
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db + ext);

  // 1. Record.
  auto scene = std::make_shared<const sim::Scene>(sim::load_scene(scene_path));
  auto src = sim::open_trajectory(traj, *scene);
  sim::World world(scene);
  record::RecorderOptions ro;
  ro.participant = "demo-expert";
  ro.cohort = "expert (scripted)";
  std::printf("[1/6] recording %s driven by %s\n", scene_path.c_str(), traj.c_str());
  int64_t records = 0;
  cli::RunSummary sum;
  // The scoring observers watch the recording (no extra replay for the score at the end).
  const scoring::ScoringConfig score_cfg = scoring::default_scoring_config(data);
  scoring::LiveObservers live(score_cfg);
  const std::vector<scoring::StepObserver*> observers = live.observers();
  {
    record::Recorder rec(db, world, ro);
    const int64_t total = sim::StepClock(scene->dt).step_at(src->end_time_us() * 1e-6);  // for the progress line
    cli::Progress progress("  record", total);
    sum = cli::run_world(world, src.get(), -1,
                         [&](const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) {
                           rec.on_step(w, f, r, src->take_malformed());
                           progress.update(w.step_count());
                         },
                         {}, observers);
    progress.done();
    rec.finish(world, sum.stable ? "completed" : "failed:instability at step " + std::to_string(sum.unstable_step));
    records = rec.samples();
  }
  std::printf("      %" PRId64 " steps (%.1f s simulated) in %.1f s wall (%.1fx real time), %" PRId64 " samples, %zu events\n",
              sum.steps, world.time(), sum.wall_seconds, world.time() / sum.wall_seconds, records, sum.events.size());
  for (const sim::Event& e : sum.events)
    if (!e.as<sim::RejectedSampleEvent>())
      std::printf("      %8.3f s  %-12s %s\n", e.step * scene->dt, std::string(e.kind()).c_str(), record::event_payload(e).c_str());
  if (!sum.stable) {
    std::fprintf(stderr, "staplesim demo: the simulation went unstable at step %" PRId64 " (session kept in %s)\n",
                 sum.unstable_step, db.c_str());
    return cli::kUnstable;
  }
  // 2. Export the final skinned meshes.
  const std::string obj = (fs::path(o.out) / "final.obj").string();
  cli::export_meshes(world, obj);
  std::printf("[2/6] exported the final skinned meshes to %s\n", obj.c_str());

  // 3. Verify bit for bit.
  std::printf("[3/6] replaying %s\n", db.c_str());
  const replay::VerifyReport rep = replay::verify(db, {});
  if (!rep.ok) {
    std::fprintf(stderr, "staplesim demo: replay diverged at step %" PRId64 ": %s\n", rep.first_divergent_step,
                 rep.divergence.c_str());
    return cli::kDiverged;
  }
  std::printf("      bit-for-bit: %" PRId64 " steps and %" PRId64 " events reproduced\n", rep.steps_checked,
              rep.events_checked);

  // 4. Render frames.
  const fs::path frames = fs::path(o.out) / "frames";
  fs::create_directories(frames);
  replay::Replayer rp(db);
  auto renderer = replay::Renderer::create(replay::parse_backend(o.backend), 640, 480);
  const replay::Camera cam = replay::camera_for(*rp.scene(), "");
  auto w = rp.world_at(0);
  const int64_t last = rp.recorded_steps();
  const int64_t every = sim::StepClock(scene->dt).steps_in(1.0 / o.fps, 1);
  replay::FrameGeometry geo;
  int n = 0;
  cli::Progress progress("  render", last / every + 1);
  for (int64_t k = 0; k <= last; k += every) {
    rp.advance(*w, k);
    char text[96];
    std::snprintf(text, sizeof text, "t %.2f s  %s", w->time(), replay::phase_of(*w).c_str());
    replay::build_frame(*w, cam, text, &geo);
    char name[40];
    std::snprintf(name, sizeof name, "frame_%06d.png", n++);
    replay::write_png((frames / name).string(), renderer->render(geo.frame));
    progress.update(n);
  }
  progress.done();
  std::printf("[4/6] rendered %d frames (640x480, %s) to %s\n", n, replay::to_string(renderer->backend()),
              frames.string().c_str());

  // 5. Score (scoring/METRICS.md) and 6. the debrief report.
  const scoring::ScoreResult sc = scoring::score_session_observed(db, score_cfg, live);
  const std::string score_json = (fs::path(o.out) / "score.json").string();
  { std::ofstream(score_json, std::ios::binary) << scoring::to_json(sc); }
  std::printf("[5/6] score written to %s\n", score_json.c_str());
  for (const std::string& id : sc.headline)
    if (const scoring::Metric* m = sc.metric(id); m && m->value)
      std::printf("      %-28s %10.2f %s\n", id.c_str(), *m->value, m->unit.c_str());
  std::printf("      leak-risk index %.1f / 100 (%s band; a model-based training index, not a clinical probability)\n",
              sc.leak_risk.index, sc.leak_risk.band.c_str());
  for (const scoring::LeakComponent& c : sc.leak_risk.components)
    if (c.points > 0) std::printf("        %-28s %5.1f points\n", c.id.c_str(), c.points);
  const std::string report = (fs::path(o.out) / "report.html").string();
  {
    const std::string html = scoring::debrief_html(sc, scoring::render_key_frames(db, sc, o.backend, 480, 360));
    std::ofstream(report, std::ios::binary) << html;
  }
  std::printf("[6/6] debrief report written to %s\n", report.c_str());
  std::printf("done: session %s, meshes %s, frames %s, score %s, report %s\n", db.c_str(), obj.c_str(),
              frames.string().c_str(), score_json.c_str(), report.c_str());
  return cli::kOk;
}

cli::Registrar reg({"demo", "record, verify, export, render, score and report the scripted expert session on the default scene",
                    [](CLI::App& app) {
                      auto o = std::make_shared<DemoOptions>();
                      app.add_option("--out", o->out, "output directory (default out/demo)");
                      app.add_option("--fps", o->fps, "rendered frames per simulated second (default 2)");
                      app.add_option("--backend", o->backend, "osmesa, egl or auto (default)")
                          ->check(CLI::IsMember({"auto", "osmesa", "egl"}));
                      return [o] { return run(*o); };
                    }});

}  // namespace
