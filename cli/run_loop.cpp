#include "cli/run_loop.hpp"

#include <chrono>
#include <cmath>

#include "sim/mesh_io.hpp"

namespace cli {

RunSummary run_world(sim::World& world, sim::InputSource* src, double seconds, const StepObserver& obs,
                     const std::function<bool()>& stop) {
  RunSummary sum;
  const double dt = world.scene().dt;
  int64_t max_steps = -1;
  if (seconds >= 0) max_steps = static_cast<int64_t>(std::llround(seconds / dt));
  else if (!src) max_steps = static_cast<int64_t>(std::llround(1.0 / dt));
  const auto t0 = std::chrono::steady_clock::now();
  sim::InputFrame frame;
  for (;;) {
    if (max_steps >= 0 && world.step_count() >= max_steps) break;
    if (stop && stop()) break;
    frame.samples.clear();
    if (src && !src->next(world.step_count(), frame) && max_steps < 0) break;
    const sim::StepResult r = world.step(frame);
    ++sum.steps;
    for (const sim::SampleOutcome& o : r.samples) {
      if (o.applied) ++sum.samples_applied;
      if (!o.accepted) ++sum.samples_rejected;
    }
    sum.events.insert(sum.events.end(), r.events.begin(), r.events.end());
    if (obs) obs(world, frame, r);
    if (!r.stable) {
      sum.stable = false;
      sum.unstable_step = world.step_count() - 1;
      sum.instability_payload = r.events.empty() ? std::string("{}") : r.events.back().payload;
      break;
    }
  }
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

void export_meshes(const sim::World& world, const std::string& path) {
  std::vector<sim::TriMesh> meshes(world.scene().limbs.size());
  std::vector<sim::NamedMesh> named;
  for (size_t l = 0; l < meshes.size(); ++l) {
    world.skinned_vertices(l, meshes[l].vertices);
    meshes[l].triangles = world.state().meshes[l].triangles;
    named.push_back({world.scene().limbs[l].name, &meshes[l]});
  }
  sim::save_mesh(path, named, 1e3);  // files in millimetres
}

}  // namespace cli
