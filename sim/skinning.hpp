// Visual mesh skinning (paper 3.3, Algorithm 1) with a normal offset: every mesh vertex is bound to
// the particle-quad that contains its projection and is closest, as (quad, u, v, h); its position is
// the Algorithm 1 interpolation plus h along the unit normal of the interpolating triangle, so at
// rest the skinned mesh reproduces the input mesh instead of collapsing onto the particle surface.
// Skinning is not part of the step: it runs only when something asks for vertex positions.
#pragma once
#include <vector>

#include "sim/grid.hpp"
#include "sim/mesh.hpp"
#include "sim/state.hpp"

namespace sim {

// Binds `world_mesh` (rest mesh in the world frame, the state at rest) to the quads of `limb`.
// Candidate quads are those whose span along the limb axis contains the vertex (paper 3.3.1).
SkinnedMesh bind_mesh(const TriMesh& world_mesh, const State& s, const LimbLayout& limb);

// Binding of x to quad q on the current state: x projected onto the Algorithm 1 triangle, (u, v)
// clamped to [0, 1] x [v_lo, v_hi], h the normal part of what is left (the join's seam quads).
Binding fit_to_quad(const State& s, uint32_t q, const Vec3& x, double v_lo = 0, double v_hi = 1);

// Binding of x to quad q with (u, v) not clamped: the plane of the Algorithm 1 triangle extended
// beyond the quad (u, v outside [0, 1]), so the binding reproduces x up to the part of x - w that is
// neither in that plane nor along its normal (none, for a triangle: the fit is exact up to rounding).
// The bridged seam (sim/split_join.hpp) binds the walls of the cut to the seam quads where they are.
Binding fit_to_quad_unclamped(const State& s, uint32_t q, const Vec3& x);

// Position of one bound vertex in the current state.
Vec3 skin_vertex(const State& s, const Binding& b);

// All vertex positions of a skinned mesh (out is resized).
void skin(const State& s, const SkinnedMesh& m, std::vector<Vec3>& out);

}  // namespace sim
