#include "sim/force_terms.hpp"

namespace sim {

void add_term_forces(const ForceTerms& t, const std::vector<Vec3>& v, const std::vector<double>& inv_mass, double dt,
                     std::vector<Vec3>& f, bool table) {
  for (const Stencil& s : t.stencils) {
    double rate = 0;
    for (int i = 0; i < s.n; ++i) rate += dot(s.g[i], v[s.p[i]]);
    const double mag = -(s.k * s.phi + s.c * rate);
    for (int i = 0; i < s.n; ++i)
      if (inv_mass[s.p[i]] > 0) f[s.p[i]] += s.g[i] * mag;
  }
  if (!table) return;
  for (const TableTerm& tt : t.table) {
    const Vec3& vp = v[tt.p];
    f[tt.p].z += tt.k * tt.depth - tt.c * vp.z;
    const double cap = 0.5 / (dt * inv_mass[tt.p]);
    const double ct = tt.ct < cap ? tt.ct : cap;
    f[tt.p].x -= ct * vp.x;
    f[tt.p].y -= ct * vp.y;
  }
}

double term_energy(const ForceTerms& t) {
  double e = 0;
  for (const Stencil& s : t.stencils) e += 0.5 * s.k * s.phi * s.phi;
  for (const TableTerm& tt : t.table) e += 0.5 * tt.k * tt.depth * tt.depth;
  return e;
}

}  // namespace sim
