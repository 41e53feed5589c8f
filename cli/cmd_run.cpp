// staplesim run: a scene headless, optionally driven by a trajectory; no file written.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "cli/command.hpp"
#include "cli/time_option.hpp"
#include "cli/run_loop.hpp"
#include "sim/world.hpp"
#include "record/event_json.hpp"

namespace {

struct RunOptions {
  std::string scene, input, export_path;
  double seconds = -1;
  bool json = false;
};

int run(const RunOptions& o) {
  auto scene = std::make_shared<const sim::Scene>(sim::load_scene(o.scene));
  std::unique_ptr<sim::InputSource> src;
  if (!o.input.empty()) src = sim::open_trajectory(o.input, *scene);
  sim::World world(scene);
  cli::RunSummary sum = cli::run_world(world, src.get(), o.seconds, nullptr);
  if (!o.export_path.empty()) cli::export_meshes(world, o.export_path);

  nlohmann::json j;
  j["scene"] = o.scene;
  j["integrator"] = sim::integrator_name(scene->integrator.kind);
  j["steps"] = world.step_count();
  j["simulated_s"] = world.time();
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, world.hash());
  j["final_hash"] = hex;
  j["wall_s"] = sum.wall_seconds;
  j["us_per_step"] = sum.steps ? 1e6 * sum.wall_seconds / sum.steps : 0;
  j["realtime_factor"] = sum.wall_seconds > 0 ? world.time() / sum.wall_seconds : 0;
  j["samples_applied"] = sum.samples_applied;
  j["samples_rejected"] = sum.samples_rejected;
  std::map<std::string, int> kinds;
  nlohmann::json evs = nlohmann::json::array();
  for (const sim::Event& e : sum.events) {
    ++kinds[std::string(e.kind())];
    evs.push_back({{"step", e.step}, {"t_s", e.step * scene->dt}, {"kind", e.kind()},
                   {"payload", nlohmann::json::parse(record::event_payload(e))}});
  }
  j["event_counts"] = kinds;
  j["events"] = evs;
  j["stable"] = sum.stable;
  if (!sum.stable) j["instability"] = nlohmann::json::parse(sum.instability_payload);
  if (o.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("scene        %s (%s)\n", o.scene.c_str(), sim::integrator_name(scene->integrator.kind));
    std::printf("steps        %" PRId64 " (%.3f s simulated, dt %.6g s)\n", world.step_count(), world.time(),
                scene->dt);
    std::printf("final hash   %s\n", hex);
    std::printf("time/step    %.1f us  (%.1fx real time)\n", j["us_per_step"].get<double>(),
                j["realtime_factor"].get<double>());
    std::printf("samples      %d applied, %d rejected\n", sum.samples_applied, sum.samples_rejected);
    std::printf("events       %zu\n", sum.events.size());
    for (const sim::Event& e : sum.events)
      if (!e.as<sim::RejectedSampleEvent>() || sum.samples_rejected <= 20)
        std::printf("  %9.3f s  %-16s %s\n", e.step * scene->dt, std::string(e.kind()).c_str(), record::event_payload(e).c_str());
  }
  if (!sum.stable) {
    std::fprintf(stderr, "staplesim: simulation stopped for instability at step %" PRId64 ": %s\n",
                 sum.unstable_step, sum.instability_payload.c_str());
    return cli::kUnstable;
  }
  return cli::kOk;
}

cli::Registrar reg({"run", "run a scene headless (no file written)", [](CLI::App& app) {
                      auto o = std::make_shared<RunOptions>();
                      app.add_option("--scene", o->scene, "scene JSON file")->required()->check(CLI::ExistingFile);
                      app.add_option("--input", o->input, "trajectory JSON file (tools hold still without one)")
                          ->check(CLI::ExistingFile);
                      app.add_option("--seconds", o->seconds,
                                     "simulated seconds (default: the trajectory's length, or 1 s)")
                          ->check(cli::time_seconds());
                      app.add_option("--export", o->export_path, "write the skinned meshes at the end (.obj or .ply)");
                      app.add_flag("--json", o->json, "machine-readable output");
                      return [o] { return run(*o); };
                    }});

}  // namespace
