#include "sim/forces.hpp"

namespace sim {

Vec3 anchor_target(const State& s, const AnchorSpring& a) {
  const ToolState& t = s.tools[a.tool];
  return t.position + rotate(t.orientation, a.local);
}

Vec3 anchor_target_velocity(const State& s, const AnchorSpring& a) { return s.tools[a.tool].velocity; }

void accumulate_forces(const Scene& sc, const State& s, const std::vector<Vec3>& x, const std::vector<Vec3>& v,
                       std::vector<Vec3>& f) {
  const size_t n = x.size();
  f.assign(n, Vec3{});
  for (size_t i = 0; i < n; ++i)
    if (s.inv_mass[i] > 0) f[i] = sc.gravity * s.mass[i];
  for (const Link& l : s.links) {
    if (!l.alive) continue;
    const Vec3 d = x[l.b] - x[l.a];
    const double len = norm(d);
    if (!(len > 0)) continue;  // coincident particles: no direction, no force
    const Vec3 dir = d / len;
    const double mag = l.stiffness * (len - l.rest) + l.damping * dot(v[l.b] - v[l.a], dir);
    const Vec3 fa = dir * mag;
    f[l.a] += fa;
    f[l.b] -= fa;
  }
  for (const AnchorSpring& a : s.anchors) {
    const Vec3 d = anchor_target(s, a) - x[a.particle];
    const Vec3 dv = anchor_target_velocity(s, a) - v[a.particle];
    f[a.particle] += d * a.stiffness + dv * a.damping;
  }
}

double elastic_energy(const State& s) {
  double e = 0;
  for (const Link& l : s.links) {
    if (!l.alive) continue;
    const double ext = norm(s.x[l.b] - s.x[l.a]) - l.rest;
    e += 0.5 * l.stiffness * ext * ext;
  }
  for (const AnchorSpring& a : s.anchors) e += 0.5 * a.stiffness * norm2(anchor_target(s, a) - s.x[a.particle]);
  return e;
}

double gravity_energy(const Scene& sc, const State& s) {
  double e = 0;
  for (size_t i = 0; i < s.x.size(); ++i) e -= s.mass[i] * dot(sc.gravity, s.x[i]);
  return e;
}

double kinetic_energy(const State& s) {
  double e = 0;
  for (size_t i = 0; i < s.x.size(); ++i) e += 0.5 * s.mass[i] * norm2(s.v[i]);
  return e;
}

}  // namespace sim
