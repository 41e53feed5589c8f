// run, record and demo: sim::run_steps until a simulated time or the end of the source, with a summary.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/input_source.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"

namespace cli {

struct RunSummary {
  int64_t steps = 0;
  double wall_seconds = 0;
  int samples_applied = 0, samples_rejected = 0;
  std::vector<sim::Event> events;
  bool stable = true;
  int64_t unstable_step = -1;
  std::string instability_payload;
};

// Called after every step with the frame and the result (recorders, progress).
using StepObserver = std::function<void(const sim::World&, const sim::InputFrame&, const sim::StepResult&)>;

// Runs until `seconds` of simulated time (or, if seconds < 0, until the source ends; 1 s without a
// source) or an instability.
// `stop` (optional) is asked before every step, e.g. after SIGINT.
// `observers` (e.g. live scoring) watch the same loop after `obs`.
RunSummary run_world(sim::World& world, sim::InputSource* src, double seconds, const StepObserver& obs,
                     const std::function<bool()>& stop = {}, const std::vector<sim::StepObserver*>& observers = {});

// Writes the skinned meshes of every limb (one named mesh each) to .obj or .ply.
void export_meshes(const sim::World& world, const std::string& path);

}  // namespace cli
