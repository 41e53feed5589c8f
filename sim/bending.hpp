// Wall bending (issue 12): one hinge across every edge shared by two alive particle-quads that are
// not partially split. Its measure is the signed dihedral angle theta between the triangles
// (e0, e1, A) and (e1, e0, B), A and B the midpoints of the two quads' far edges, taken as
//   psi = 2 tan(theta / 2) = 2 sin(theta) / (1 + cos(theta))
// (only + - * / sqrt: no atan2 in the state path; psi ~ theta for small angles), with the energy
// E = k/2 (psi - psi_rest)^2. psi_rest is the shape at construction (or at the join), so a curved
// wall keeps its curvature and a flat one its flatness: unlike ring-2 chords, a hinge resists
// bending of a flat wall at first order. Gradient: Bridson, Marino & Fedkiw 2003 (dtheta/dx of the
// four triangle points; a midpoint's share goes half to each of its two particles).
// Stiffness from the plate bending stiffness D = E t^3 / (12 (1 - nu^2)) (sim/material.hpp):
// a uniform curvature kappa bends each hinge by theta = kappa h_e, h_e the distance across the
// quads, and stores D/2 kappa^2 |e| h_e, so k = D |e| / h_e (rest lengths).
#pragma once
#include <vector>

#include "sim/force_terms.hpp"
#include "sim/state.hpp"

namespace sim {

class Parallel;

// psi of hinge h at positions x, and its gradient (g[0..5] for h.p[0..5]). False when degenerate
// (a zero-area triangle, or theta within ~170 degrees of a fold onto itself): no force this step.
bool hinge_psi(const std::vector<Vec3>& x, const Hinge& h, double* psi, std::array<Vec3, 6>* g);

// Appends a hinge for every shared edge of alive, not partially split quads of `s` that has none
// yet. stiffness_per_limb[q.limb] holds D (N m) for quads of that limb (0: no hinges), beta the
// Rayleigh time (damping = beta k). Returns the number added.
size_t build_hinges(State& s, const std::vector<double>& plate_stiffness_per_limb, const std::vector<double>& beta);

// After a topology change (split/join): hinges on a dead or partially split quad die; every new
// shared edge gets a hinge with the current shape as rest and the mean stiffness and damping of the
// hinges that died (none die: none added). Returns {died, added}.
std::array<size_t, 2> sync_hinges(State& s);

// Hinge stencils of the alive hinges at s.x, in hinge order; with `par` (the integrator's,
// sim/parallel.hpp) the two halves of the hinges side by side (the same bits).
void bending_terms(const State& s, ForceTerms& out, Parallel* par = nullptr);
// The same, and with `energy` (not null) *energy = bending_energy(s, par) of the same state, bit for
// bit, from the same hinge angles (World::step's energy check at the step start).
void bending_terms(const State& s, ForceTerms& out, Parallel* par, double* energy);
// As bending_terms (with the energy when not null), but out.stencils is replaced, not appended to:
// afterwards it holds exactly the hinge stencils (out.bending of them). Its old elements (the last
// step's stencils) are reused without clearing (every field is written), so it costs no clearing
// when it held at least as many, and with two threads each half writes in place (no serial copy of
// the second half; a move only when the first half skipped a hinge: dead, without stiffness or
// damping, or degenerate). For a ForceTerms whose stencils are rebuilt every step (World::step).
void bending_terms_replace(const State& s, ForceTerms& out, Parallel* par = nullptr, double* energy = nullptr);

// Sum of k/2 (psi - rest)^2 over the alive hinges: two halves of the hinges each in order, then
// half 0 + half 1 (with `par` side by side; the same bits).
double bending_energy(const State& s, Parallel* par = nullptr);

}  // namespace sim
