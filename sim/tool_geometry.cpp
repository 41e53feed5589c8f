#include "sim/tool_geometry.hpp"

#include <algorithm>

#include "sim/detmath.hpp"

namespace sim {

void init_tool_extra(ToolState& t) {
  t.extra.assign(kExtraCount, 0.0);
  t.extra[kExtraJc] = -1;
  t.extra[kExtraAngleDeg] = -1;
  t.extra[kExtraLimb] = -1;
  t.extra[kExtraLockStep] = -1;
}

Vec3 tool_to_world(const ToolState& t, const Vec3& local) { return t.position + rotate(t.orientation, local); }
Vec3 tool_to_local(const ToolState& t, const Vec3& world) { return rotate(conj(t.orientation), world - t.position); }
Vec3 tool_axis(const ToolState& t) { return rotate(t.orientation, Vec3{1, 0, 0}); }
Vec3 tool_up(const ToolState& t) { return rotate(t.orientation, Vec3{0, 0, 1}); }
Vec3 tool_tip(const ToolSpec& spec, const ToolState& t) { return tool_to_world(t, Vec3{spec.length, 0, 0}); }
bool is_fork(ToolKind k) { return k == ToolKind::StaplerAnvil || k == ToolKind::StaplerCartridge; }

double forceps_half_angle(double jaw) {
  const double j = std::clamp(jaw, 0.0, 1.0);
  return det::deg2rad(0.5 * kForcepsMaxOpeningDeg * j);
}

void forceps_jaw_tips_local(const ToolSpec& spec, double jaw, Vec3* upper, Vec3* lower) {
  double sn, cs;
  det::sincos(forceps_half_angle(jaw), &sn, &cs);
  *upper = {spec.length * cs, 0, spec.length * sn};
  *lower = {spec.length * cs, 0, -spec.length * sn};
}

ToolColliders tool_colliders(const ToolSpec& spec, const ToolState& t) {
  ToolColliders c;
  if (spec.kind == ToolKind::Forceps) {
    Vec3 up, lo;
    forceps_jaw_tips_local(spec, t.jaw, &up, &lo);
    c.capsules.push_back({t.position, tool_to_world(t, up), kForcepsJawRadius});
    c.capsules.push_back({t.position, tool_to_world(t, lo), kForcepsJawRadius});
  } else {
    c.boxes.push_back({t.position, t.orientation, {0.5 * spec.length, 0.5 * spec.width, 0.5 * spec.thickness}});
  }
  return c;
}

Vec3 closest_on_segment(const Vec3& a, const Vec3& b, const Vec3& p) {
  const Vec3 ab = b - a;
  const double l2 = norm2(ab);
  if (!(l2 > 0)) return a;
  const double u = std::clamp(dot(p - a, ab) / l2, 0.0, 1.0);
  return a + ab * u;
}

double box_signed_distance(const Box& b, const Vec3& p) {
  const Vec3 l = rotate(conj(b.q), p - b.origin) - b.centre_local();
  Vec3 out;
  double inside = -1e300;
  for (int k = 0; k < 3; ++k) {
    const double d = std::fabs(l[k]) - b.half[k];
    out[k] = std::max(d, 0.0);
    inside = std::max(inside, d);
  }
  const double o = norm(out);
  return o > 0 ? o : inside;
}

double capsule_signed_distance(const Capsule& c, const Vec3& p) {
  return norm(p - closest_on_segment(c.a, c.b, p)) - c.radius;
}

}  // namespace sim
