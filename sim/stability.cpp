#include "sim/stability.hpp"

#include <cmath>

namespace sim {

StabilityReport check_stability(const Scene& sc, const State& s) {
  StabilityReport r;
  constexpr size_t kMaxListed = 8;
  auto flag = [&](const char* why, uint32_t p, double value) {
    if (r.stable) { r.stable = false; r.reason = why; r.value = value; }
    if (r.reason == why && r.particles.size() < kMaxListed) r.particles.push_back(p);
  };
  const double vmax2 = sc.stability.max_speed * sc.stability.max_speed;
  for (uint32_t i = 0; i < s.x.size(); ++i)
    if (!finite(s.x[i]) || !finite(s.v[i])) flag("non-finite position or velocity", i, 0);
  if (!r.stable) return r;
  for (uint32_t i = 0; i < s.x.size(); ++i)
    if (norm2(s.v[i]) > vmax2) flag("speed above the scene's limit", i, norm(s.v[i]));
  if (!r.stable) return r;
  for (const Link& l : s.links) {
    if (!l.alive || l.rest <= 0) continue;
    const double ratio = norm(s.x[l.b] - s.x[l.a]) / l.rest;
    if (ratio > sc.stability.max_stretch) {
      flag("link stretched beyond the scene's limit", l.a, ratio);
      if (r.particles.size() < kMaxListed) r.particles.push_back(l.b);
    }
  }
  return r;
}

}  // namespace sim
