// Forceps (issue 3; paper 5.3): closing the jaws on tissue grasps the particles between them with
// zero-rest-length anchor springs (sim/forces.hpp) held at their tool-local positions; opening
// releases them. Jaw hysteresis: the forceps closes when jaw < kGraspCloseBelow and opens again only
// when jaw > kGraspOpenAbove, so a trembling hand near a threshold does not grasp and release on
// alternate steps.
#include <algorithm>

#include "sim/detmath.hpp"
#include "sim/tool_geometry.hpp"

namespace sim {

namespace {

// Is the tool-local point `pl` (a particle centre of radius rp) between the jaws: within the jaws'
// length, within reach sideways, and not beyond the outer surface of either jaw?
bool between_jaws(const ToolSpec& spec, double jaw, const Vec3& pl, double rp) {
  double sn, cs;
  det::sincos(forceps_half_angle(jaw), &sn, &cs);
  if (pl.x < 0 || pl.x > spec.length * cs + rp) return false;
  if (std::fabs(pl.y) > kForcepsJawRadius + rp) return false;
  const double su = -pl.x * sn + pl.z * cs;  // signed offset above the upper jaw's centre line
  const double sl = -pl.x * sn - pl.z * cs;  // below the lower jaw's centre line
  return su <= kForcepsJawRadius && sl <= kForcepsJawRadius;
}

}  // namespace

bool grasped_by(const State& s, int tool, uint32_t p) {
  for (const AnchorSpring& a : s.anchors)
    if (a.tool == tool && a.particle == p) return true;
  return false;
}

void update_forceps(const ToolContext& ctx, State& s, int tool, Events& ev) {
  const ToolSpec& spec = ctx.scene.tools[tool];
  ToolState& ts = s.tools[tool];
  const bool closed = ts.flags & kToolJawClosed;
  if (!closed && ts.jaw < kGraspCloseBelow) {
    ts.flags |= kToolJawClosed;
    // Grasp every free particle between the jaws, in particle order.
    std::vector<uint32_t> got;
    for (uint32_t p = 0; p < s.x.size(); ++p) {
      if (s.inv_mass[p] == 0) continue;
      if (!between_jaws(spec, ts.jaw, tool_to_local(ts, s.x[p]), ctx.particle_radius[p])) continue;
      if (grasped_by(s, tool, p)) continue;
      got.push_back(p);
    }
    if (!got.empty()) {
      std::vector<int> per_limb(ctx.limbs.size(), 0);
      for (uint32_t p : got) {
        AnchorSpring a;
        a.particle = p;
        a.tool = static_cast<uint16_t>(tool);
        a.local = tool_to_local(ts, s.x[p]);
        a.stiffness = spec.grasp_stiffness;
        a.damping = spec.grasp_damping;
        s.anchors.push_back(a);
        ++per_limb[ctx.particle_limb[p]];
      }
      ts.flags |= kToolGrasping;
      GraspEvent g;
      g.tool = spec.name;
      g.particles = static_cast<int64_t>(got.size());
      for (size_t l = 0; l < per_limb.size(); ++l)
        if (per_limb[l]) g.limbs[ctx.scene.limbs[l].name] = per_limb[l];
      g.jaw = event_round(ts.jaw, kEventJawSteps);
      ev.push_back({s.step, std::move(g)});
    }
  } else if (closed && ts.jaw > kGraspOpenAbove) {
    ts.flags &= ~static_cast<uint32_t>(kToolJawClosed);
    if (ts.flags & kToolGrasping) {
      const size_t before = s.anchors.size();
      std::erase_if(s.anchors, [&](const AnchorSpring& a) { return a.tool == tool; });  // keeps order
      ts.flags &= ~static_cast<uint32_t>(kToolGrasping);
      ev.push_back({s.step, ReleaseEvent{spec.name, static_cast<int64_t>(before - s.anchors.size()),
                                         event_round(ts.jaw, kEventJawSteps)}});
    }
  }
  size_t n = 0;
  for (const AnchorSpring& a : s.anchors) n += a.tool == tool;
  ts.extra[kExtraGrasped] = static_cast<double>(n);
}

}  // namespace sim
