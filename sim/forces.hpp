// The force model shared by the integrators: damped springs along the links (paper 3.1.2),
// gravity, and zero-rest-length anchor springs to tools (grasps). SI units.
#pragma once
#include <vector>

#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

// World position and velocity of an anchor's tool point.
Vec3 anchor_target(const State& s, const AnchorSpring& a);
Vec3 anchor_target_velocity(const State& s, const AnchorSpring& a);

// f (resized to the particle count) = spring + damping + gravity + anchor forces at (x, v).
void accumulate_forces(const Scene& sc, const State& s, const std::vector<Vec3>& x, const std::vector<Vec3>& v,
                       std::vector<Vec3>& f);

// Energies (J): elastic energy of links and anchors, gravitational relative to z = 0, kinetic.
double elastic_energy(const State& s);
double gravity_energy(const Scene& sc, const State& s);
double kinetic_energy(const State& s);

}  // namespace sim
