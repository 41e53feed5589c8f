#include "sim/material.hpp"

#include <algorithm>

#include "sim/shear.hpp"

namespace sim {

LatticeStiffness lattice_stiffness(const WallMaterial& m, double ar, double al) {
  LatticeStiffness k;
  if (!m.present || !(ar > 0) || !(al > 0)) return k;
  const double nu = m.poisson, t = m.thickness, E = m.youngs_modulus;
  const double C = E * t / (1.0 - nu * nu);
  const double Gt = E * t / (2.0 * (1.0 + nu));
  const double rr = (ar * ar) / (al * al);
  k.shear = Gt * (ar * ar + al * al) / (2.0 * ar * al);
  k.in_layer = std::max(C - Gt * rr, 0.1 * C) * (al / ar);
  k.cross_layer = std::max(C - Gt / rr, 0.1 * C) * (ar / al);
  k.plate = E * t * t * t / (12.0 * (1.0 - nu * nu));
  return k;
}

double apply_wall_material(const LimbSpec& spec, const LimbLayout& lay, State& s) {
  const WallMaterial& m = spec.wall;
  if (!m.present) return 0;
  double sr = 0, sl = 0;
  int nr = 0, nl = 0;
  for (uint32_t li = lay.first_link; li < lay.first_link + lay.link_count; ++li) {
    const Link& l = s.links[li];
    if (l.ring != 1) continue;
    if (l.kind == LinkKind::InLayer) { sr += l.rest; ++nr; }
    if (l.kind == LinkKind::CrossLayer) { sl += l.rest; ++nl; }
  }
  const double ar = nr ? sr / nr : 0, al = nl ? sl / nl : 0;
  const LatticeStiffness k = lattice_stiffness(m, ar, al);
  for (uint32_t li = lay.first_link; li < lay.first_link + lay.link_count; ++li) {
    Link& l = s.links[li];
    if (l.ring != 1) continue;  // ring >= 2 chords keep the scene's "bend" values
    l.stiffness = l.kind == LinkKind::InLayer ? k.in_layer : k.cross_layer;
    l.damping = m.beta * l.stiffness;
  }
  // Lumped masses: rho t A / 4 of every quad to each corner (unless the scene gives the mass).
  if (!spec.mass_given) {
    const uint32_t p0 = lay.first_particle, np = lay.particle_count();
    for (uint32_t p = p0; p < p0 + np; ++p) s.mass[p] = 0;
    for (uint32_t q = lay.first_quad; q < lay.first_quad + lay.quad_count(); ++q) {
      const auto& c = s.quads[q].p;
      const double area = 0.5 * (norm(cross(s.x[c[1]] - s.x[c[0]], s.x[c[2]] - s.x[c[0]])) +
                                  norm(cross(s.x[c[2]] - s.x[c[0]], s.x[c[3]] - s.x[c[0]])));
      for (uint32_t p : c) s.mass[p] += 0.25 * m.density * m.thickness * area;
    }
    for (uint32_t p = p0; p < p0 + np; ++p)
      if (s.inv_mass[p] > 0) s.inv_mass[p] = 1.0 / s.mass[p];
  }
  add_shear_links(s, lay.first_quad, lay.quad_count(), k.shear, m.beta * k.shear);
  return k.plate;
}

}  // namespace sim
