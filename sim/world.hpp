// sim::World: a compiled model, its evolving state, and step(frame) advancing exactly one fixed dt.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "sim/event.hpp"
#include "sim/force_terms.hpp"
#include "sim/grid.hpp"
#include "sim/input.hpp"
#include "sim/integrator.hpp"
#include "sim/model.hpp"
#include "sim/scene.hpp"
#include "sim/stability.hpp"
#include "sim/state.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/tools.hpp"

namespace sim {

// Wall-clock figures of a step (us): never part of the state, the events or any compared data.
struct StepTimings {
  double split_us = 0, join_us = 0;  // the split and the join of a fire in this step
  double contact_us = 0;             // the tissue contact terms
};

struct StepResult {
  bool stable = true;
  std::vector<SampleOutcome> samples;  // one per frame sample, same order
  Events events;                       // everything that happened in this step, in order
  StabilityReport stability;
  IntegratorStats integrator;
  ContactStats contact;
  StepTimings timings;
};

namespace testing {
class StateEditor;  // sim/state_editor.hpp: the named way tests and benches edit a state
}

// A World is a Model (everything static, shared read-only, sim/model.hpp) plus a State (everything
// the step changes) and the step's scratch (integrator, contact cache).
class World {
 public:
  // Compiles a Model of its own from the scene (one grid construction).
  explicit World(std::shared_ptr<const Scene> scene);
  // Starts from the model's initial state (no grid construction).
  explicit World(std::shared_ptr<const Model> model);
  // Resumes from a restored state (checkpoint) made with this model. Builds nothing: the layouts,
  // radii and limb map come from the model; throws InputError when the state does not fit it.
  World(std::shared_ptr<const Model> model, State restored);
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const Model& model() const { return *model_; }
  const std::shared_ptr<const Model>& model_ptr() const { return model_; }
  const Scene& scene() const { return model_->scene(); }
  std::shared_ptr<const Scene> scene_ptr() const { return model_->scene_ptr(); }
  const State& state() const { return state_; }
  const std::vector<LimbLayout>& limbs() const { return model_->limbs(); }
  const std::vector<double>& particle_radius() const { return model_->particle_radius(); }
  const std::vector<uint16_t>& particle_limb() const { return model_->particle_limb(); }
  ToolContext tool_context() const { return model_->tool_context(); }

  // Advances one dt. After an unstable step the world refuses to step again (returns stable=false).
  StepResult step(const InputFrame& frame);
  uint64_t hash() const;
  int64_t step_count() const { return state_.step; }
  double time() const { return static_cast<double>(state_.step) * scene().dt; }
  bool stopped() const { return stopped_; }

  // Skinned vertex positions of limb `limb` (computed on demand, not part of the step).
  void skinned_vertices(size_t limb, std::vector<Vec3>& out) const;

  // Mechanical energy (J): kinetic + gravity + links, anchors and hinges (contact penalties left out),
  // and the scale m g L the energy check compares a step's growth with.
  double mechanical_energy() const;
  double energy_scale() const { return model_->energy_scale(); }

 private:
  // mechanical_energy() with the hinges' energy given (bending_terms computes it with the angles).
  double mechanical_energy(double bending) const;
  friend class testing::StateEditor;
  void on_fire(const FireRequest& fire, StepResult& out);
  std::shared_ptr<const Model> model_;
  State state_;
  std::unique_ptr<Integrator> integrator_;
  TissueContact contact_;
  ForceTerms terms_;               // scratch of the step
  bool stopped_ = false;
};

// Device time (us) at the end of step k: the frame of step k holds the samples with device time in
// (step_end_time_us(k - 1), step_end_time_us(k)] (step 0: everything up to step_end_time_us(0)).
int64_t step_end_time_us(double dt, int64_t k);

}  // namespace sim
