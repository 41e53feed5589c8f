// sim::testing::StateEditor: the one named way to edit a World's state from outside the step, for
// tests and benches that set up extreme cases (a particle displaced or made NaN, a split and join
// run by hand, prescribed motion between steps). Never used by the simulator, the recorder, replay
// or scoring: a session's state changes only through World::step. Whoever changes the topology
// (links, quads, cubes, bindings) through it must bump State::topology_version, as split/join does.
// Particles cannot be added or removed: the Model's per-particle arrays are static (sim/model.hpp).
#pragma once
#include "sim/world.hpp"

namespace sim::testing {

class StateEditor {
 public:
  explicit StateEditor(World& w) : w_(w) {}
  State& state() { return w_.state_; }

 private:
  World& w_;
};

// Shorthand: sim::testing::edit_state(world).x[7].y = NaN.
inline State& edit_state(World& w) { return StateEditor(w).state(); }

}  // namespace sim::testing
