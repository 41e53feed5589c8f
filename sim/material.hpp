// Wall material in physical units (issue 12) and the rule that maps it onto the grid-linked
// particles. The wall is a thin shell of Young's modulus E, thickness t, Poisson ratio nu and density
// rho; a limb's lattice has ring spacing a_r (mean rest length of its in-layer ring-1 links) and
// layer spacing a_l (cross-layer ring-1 links).
//   membrane: C = E t / (1 - nu^2) (stretch), G t = E t / (2 (1 + nu)) (in-plane shear);
//   shear links (both diagonals of every quad, length d = sqrt(a_r^2 + a_l^2)) carry the shear:
//     k_shear = G t d^2 / (2 a_r a_l)
//   (a uniform shear strain gamma stores G t gamma^2 / 2 per area in them); they also stretch
//   along the ring by G t a_r^2 / a_l^2 and along the axis by G t a_l^2 / a_r^2, which the edge
//   links make up to C:
//     k_in_layer    = (C - G t a_r^2 / a_l^2) a_l / a_r,   k_cross_layer = (C - G t a_l^2 / a_r^2) a_r / a_l
//   (each at least 0.1 C times its spacing ratio). For square cells, nu = 1/3 gives exactly the
//   isotropic lattice of Kot et al. 2015 (edges 3/4 E t, diagonals 3/8 E t); other nu keep E and G
//   along the grid axes, the lattice's own cross-contraction stays that of the springs.
//   bending: D = E t^3 / (12 (1 - nu^2)) on hinges (sim/bending.hpp);
//   damping: Rayleigh stiffness-proportional, every element's c = beta k (beta in the scene);
//   mass: rho t times the quads' rest area, a quarter of each quad to each of its corners.
#pragma once
#include <vector>

#include "sim/grid.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

struct LatticeStiffness {
  double in_layer = 0, cross_layer = 0, shear = 0;  // N/m
  double plate = 0;                                 // D, N m
};

LatticeStiffness lattice_stiffness(const WallMaterial& m, double ring_spacing, double layer_spacing);

// Applies limb `spec`'s wall material to the grid just built by build_limb (ring-1 link stiffness
// and damping, lumped masses) and appends its shear links. Returns the plate stiffness D for its
// hinges (0 when the limb has no material: the old per-link stiffnesses stand).
double apply_wall_material(const LimbSpec& spec, const LimbLayout& lay, State& s);

}  // namespace sim
