// Contact of particles (spheres of the limb's particle radius) with the table plane: positions are
// projected out of the plane after integration, the normal velocity into it is removed, and
// Coulomb friction takes off tangential velocity in proportion to the normal velocity removed.
#pragma once
#include <vector>

#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

// radius[i] = contact radius of particle i. Returns the number of particles in contact.
int resolve_table_contact(const Scene& sc, const std::vector<double>& radius, State& s);

}  // namespace sim
