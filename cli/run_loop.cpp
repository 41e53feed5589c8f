#include "cli/run_loop.hpp"

#include <chrono>
#include <cmath>

#include "sim/mesh_io.hpp"
#include "sim/step_loop.hpp"
#include "sim/step_clock.hpp"
#include "record/event_json.hpp"

namespace cli {

namespace {

// Gathers the run summary and forwards every step to the caller's function.
class SummaryObserver : public sim::StepObserver {
 public:
  SummaryObserver(RunSummary& sum, const cli::StepObserver& obs) : sum_(sum), obs_(obs) {}
  void after_step(const sim::World& world, const sim::InputFrame& frame, const sim::StepResult& r) override {
    ++sum_.steps;
    for (const sim::SampleOutcome& o : r.samples) {
      if (o.applied) ++sum_.samples_applied;
      if (!o.accepted) ++sum_.samples_rejected;
    }
    sum_.events.insert(sum_.events.end(), r.events.begin(), r.events.end());
    if (obs_) obs_(world, frame, r);
    if (!r.stable) {
      sum_.stable = false;
      sum_.unstable_step = world.step_count() - 1;
      sum_.instability_payload = r.events.empty() ? std::string("{}") : record::event_payload(r.events.back());
    }
  }

 private:
  RunSummary& sum_;
  const cli::StepObserver& obs_;
};

}  // namespace

RunSummary run_world(sim::World& world, sim::InputSource* src, double seconds, const StepObserver& obs,
                     const std::function<bool()>& stop, const std::vector<sim::StepObserver*>& observers) {
  RunSummary sum;
  const sim::StepClock clock(world.scene().dt);
  sim::RunLimits lim;
  if (seconds >= 0) lim.end_step = clock.step_at(seconds);
  else if (!src) lim.end_step = clock.step_at(1.0);
  lim.stop = stop;
  SummaryObserver so(sum, obs);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<sim::StepObserver*> all{&so};
  all.insert(all.end(), observers.begin(), observers.end());
  sim::run_steps(world, src, all, lim);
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
