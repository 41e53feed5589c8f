// sim::Model: everything derived once from a Scene, compiled once and shared read-only
// (std::shared_ptr<const Model>) by every World made from it (issue 11; MuJoCo's mjModel).
// A World is a Model plus a State (sim/world.hpp).
//
// What is in the Model (fixed for the whole run, never written after compile()):
//   scene            the parsed scene: integrator, contact, table, tool and stability parameters,
//                    the limbs' meshes (local and rest) and the embedded mesh data
//   limbs            each limb's grid layout (first particle, L x C x K, first quad and link, the
//                    construction frames), as build_limb made it at scene load
//   particle_radius  per particle: its limb's particle_radius
//   particle_limb    per particle: the index of its limb
//   energy_scale     m g L of the energy check (free mass of the initial state x gravity x the
//                    longest limb's length), J
//   initial_state    the state at t = 0: grids, wall material, hinges, bound meshes, tools at their
//                    start poses (a new World copies it; no World runs grid construction)
//
// The rule for what is static. Split and join change the topology at run time, but only in the
// State: they append links, quads, cubes, seam links and mesh bindings and mark cut links and
// quads dead; they never add or remove particles and never change a particle's limb or radius, and
// a LimbLayout describes a limb's original grid (first link, first quad), which stays where it is.
// So everything indexed by particle or by limb is static and lives here; everything indexed by
// link, quad, cube or mesh vertex can grow and lives in the State (which is serialised, hashed and
// checkpointed). A future change that adds particles at run time must move particle_radius and
// particle_limb into the State (and the layout hash, sim/serialize.hpp) rather than grow them here.
//
// Restoring a checkpoint takes a Model (World(model, restored)): the layouts come from the Model,
// nothing is rebuilt. The replayer and the parallel verifier's workers share one Model.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "sim/grid.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"
#include "sim/tools.hpp"

namespace sim {

class Model {
 public:
  // Builds the grids of every limb once (sim/grid.hpp), binds the meshes and places the tools.
  static std::shared_ptr<const Model> compile(std::shared_ptr<const Scene> scene);

  const Scene& scene() const { return *scene_; }
  const std::shared_ptr<const Scene>& scene_ptr() const { return scene_; }
  const std::vector<LimbLayout>& limbs() const { return limbs_; }
  const std::vector<double>& particle_radius() const { return radius_; }
  const std::vector<uint16_t>& particle_limb() const { return particle_limb_; }
  size_t particle_count() const { return radius_.size(); }
  double energy_scale() const { return energy_scale_; }
  const State& initial_state() const { return initial_; }
  // The view the tools take (sim/tools.hpp); valid while the Model lives.
  ToolContext tool_context() const { return {*scene_, limbs_, radius_, particle_limb_}; }

  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

 private:
  explicit Model(std::shared_ptr<const Scene> scene);
  std::shared_ptr<const Scene> scene_;
  std::vector<LimbLayout> limbs_;
  std::vector<double> radius_;
  std::vector<uint16_t> particle_limb_;
  double energy_scale_ = 0;
  State initial_;
};

}  // namespace sim
