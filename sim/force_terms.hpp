// Force terms computed once per step, before the integrator, from the state at the start of the
// step: bending hinges (sim/bending.hpp) and tissue contact (sim/tissue_contact.hpp). Each is a
// scalar measure phi of a few particles with its gradient g = dphi/dx (held fixed over the step):
//   energy E = k/2 phi^2, force f_i = -(k phi + c dphi/dt) g_i, dphi/dt = sum_i g_i . v_i.
// Its Jacobians are the rank-1 (Gauss-Newton) K = -k g g^T, D = -c g g^T: the exact Hessian's
// other term, k phi d2phi/dx2, is dropped (it is proportional to the error phi and indefinite), as
// the implicit solver already clamps a compressed link's transverse stiffness (Choi & Ko 2002).
// The table is a penalty on each particle below z = height + r, with a regularised Coulomb friction
// (tangential dashpot of coefficient mu f_n / v_slip).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "sim/vec3.hpp"

namespace sim {

struct Stencil {
  std::array<uint32_t, 6> p{};
  std::array<Vec3, 6> g{};
  uint8_t n = 0;     // particles used, p[0 .. n-1]
  double phi = 0;    // current value (hinge: psi - rest; contact: distance - thickness, < 0)
  double k = 0;      // stiffness (per phi^2)
  double c = 0;      // damping (per dphi/dt)
};

struct TableTerm {
  uint32_t p = 0;
  double depth = 0;   // m below the contact height (> 0)
  double k = 0, c = 0;  // normal penalty stiffness (N/m) and damping (N s/m)
  double ct = 0;      // tangential (friction) dashpot, N s/m
};

struct ForceTerms {
  std::vector<Stencil> stencils;  // bending first, then contacts, in their fixed orders
  std::vector<TableTerm> table;   // in particle order
  // With a table: the contact height (table + radius + margin, m) of every particle, for
  // integrators that take the table as a position constraint in every substep (XPBD): a particle
  // that reaches the table within the step is held there too, not only those below it at the start.
  std::vector<double> table_z;
  size_t bending = 0;             // stencils[0 .. bending) are hinges
  void clear() { stencils.clear(); table.clear(); table_z.clear(); bending = 0; }
};

// Adds the terms' forces at velocities v to f (symplectic Euler, XPBD's external forces). An
// explicit integrator cannot take a friction dashpot beyond m / dt: it is capped at 0.5 m / dt.
void add_term_forces(const ForceTerms& t, const std::vector<Vec3>& v, const std::vector<double>& inv_mass, double dt,
                     std::vector<Vec3>& f, bool table = true);
// Penalty energy of the terms (J): sum k/2 phi^2 and table k/2 depth^2.
double term_energy(const ForceTerms& t);

}  // namespace sim
