#include "sim/contact.hpp"

namespace sim {

int resolve_table_contact(const Scene& sc, const std::vector<double>& radius, State& s) {
  if (!sc.table.present) return 0;
  int n = 0;
  for (size_t i = 0; i < s.x.size(); ++i) {
    if (s.inv_mass[i] == 0) continue;
    const double floor = sc.table.height + radius[i];
    if (s.x[i].z >= floor) continue;
    ++n;
    s.x[i].z = floor;
    if (s.v[i].z < 0) {
      const double dvn = -s.v[i].z;
      s.v[i].z = 0;
      const double vt2 = s.v[i].x * s.v[i].x + s.v[i].y * s.v[i].y;
      if (vt2 > 0) {
        const double vt = std::sqrt(vt2);
        const double keep = vt > sc.table.friction * dvn ? 1.0 - sc.table.friction * dvn / vt : 0.0;
        s.v[i].x *= keep;
        s.v[i].y *= keep;
      }
    }
  }
  return n;
}

}  // namespace sim
