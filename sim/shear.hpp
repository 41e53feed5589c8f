// In-plane shear resistance (issue 12): the two diagonals of every alive, not partially split
// particle-quad are links of kind LinkKind::Shear (ring 1), so the square lattice has no
// zero-energy shear mode. They are ordinary damped springs for every integrator (exact Jacobian in
// the implicit solve, distance constraints in XPBD); their stiffness comes from sim/material.hpp.
#pragma once
#include <array>
#include <cstddef>

#include "sim/state.hpp"

namespace sim {

// Appends both diagonals of quads [first_quad, first_quad + count) (usable ones) with the given
// stiffness, damping, rest = current length. Returns the number added.
size_t add_shear_links(State& s, uint32_t first_quad, uint32_t count, double stiffness, double damping);

// After split/join: shear links whose quad died or became partially split die; every usable quad
// without its diagonals (the seam quads) gets them with the current length as rest and the mean
// stiffness and damping of the links that died (none died: none added). Returns {died, added}.
std::array<size_t, 2> sync_shear_links(State& s);

}  // namespace sim
