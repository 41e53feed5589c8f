#include "sim/stability.hpp"

#include "sim/parallel.hpp"

#include <cmath>

namespace sim {

namespace {

// The full check, listing the offenders.
StabilityReport report(const Scene& sc, const State& s) {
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
  if (!r.stable) {
    r.remedy = "lower dt_s, or use the implicit_euler integrator (symplectic Euler is stable only for dt < 2 / omega_max)";
    return r;
  }
  if (sc.stability.max_strain > 0) {
    for (const Link& l : s.links) {
      if (!l.alive || l.rest <= 0 || l.ring != 1) continue;
      const double strain = norm(s.x[l.b] - s.x[l.a]) / l.rest - 1.0;
      if (strain > sc.stability.max_strain) {
        flag("tissue strained beyond its failure strain (stability.max_strain)", l.a, strain);
        if (r.particles.size() < kMaxListed) r.particles.push_back(l.b);
      }
    }
    if (!r.stable)
      r.remedy = "a tool pulled harder than the tissue holds, or the step diverged: lower dt_s, soften the grasp "
                 "(grasp_stiffness_N_per_m), or use the implicit_euler integrator";
  }
  return r;
}

}  // namespace

// Every step: one pass over the particles and one over the links that only asks whether anything
// is wrong, with squared compares that can only err towards "look closer"; report() then decides,
// so the outcome is that of report() alone.
StabilityReport check_stability(const Scene& sc, const State& s, Parallel* par) {
  const double vmax2 = sc.stability.max_speed * sc.stability.max_speed;
  // ratio = |d| / rest > max_stretch is checked by report(); here |d|^2 against (max_stretch rest)^2
  // shrunk by 1e-9 relative, far more than the rounding of either form; a rest length so small that
  // its square underflows only gives false alarms.
  const double ms2 = sc.stability.max_stretch * sc.stability.max_stretch * (1 - 1e-9);
  const double fs = 1.0 + sc.stability.max_strain;
  const double fs2 = sc.stability.max_strain > 0 ? fs * fs * (1 - 1e-9) : ms2;
  // Halves of the particles and of the links (a yes/no per half: the outcome does not depend on
  // how the work is cut), on two threads when the integrator has them.
  auto half = [&](int part) {
    bool sus = false;
    const size_t n = s.x.size(), nl = s.links.size();
    for (size_t i = part ? n / 2 : 0, e = part ? n : n / 2; i < e; ++i) {
      const Vec3& x = s.x[i];
      const Vec3& v = s.v[i];
      // Non-finite x or v makes the sum NaN (or it overflows to inf: a false alarm, report() decides).
      const double sum = ((x.x + x.y) + (x.z + v.x)) + (v.y + v.z);
      sus |= !(sum - sum == 0) || norm2(v) > vmax2;
    }
    for (size_t k = part ? nl / 2 : 0, e = part ? nl : nl / 2; k < e; ++k) {
      const Link& l = s.links[k];
      if (!l.alive || l.rest <= 0) continue;
      const double d2 = norm2(s.x[l.b] - s.x[l.a]);
      const double lim = l.ring == 1 && fs2 < ms2 ? fs2 : ms2;
      sus |= d2 > lim * (l.rest * l.rest) || d2 > 1e300;  // (the threshold itself may overflow)
    }
    return sus;
  };
  bool sus[2] = {false, false};
  if (par && par->threads() == 2) par->run([&](int part) { sus[part] = half(part); });
  else {
    sus[0] = half(0);
    sus[1] = half(1);
  }
  const bool suspect = sus[0] || sus[1];
  if (!suspect) return {};
  return report(sc, s);
}

}  // namespace sim
