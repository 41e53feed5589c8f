// Linear stapler (issue 3; paper 4.1.1): two separable forks, the anvil (ToolKind::StaplerAnvil) and
// the cartridge (ToolKind::StaplerCartridge), each inserted into its own limb through the open end
// (layer 0). Every step, per fork: whether its tip is in a limb's lumen, the insertion depth along
// the limb axis and the layers covered; for the pair: the angle between the forks, the cut link
// (j_c, j_c + 1) of each limb, lock / unlock, and the fire button. The scene's first anvil and first
// cartridge form the stapler.
//
// Definitions:
//   depth       dot(tip - origin, axis) in the limb's construction frame (LimbLayout: origin = centre
//               of layer 0 as built, axis towards layer L-1), clamped to the limb length, counted
//               while the tip is inside the lumen: depth > 0 and the tip's distance from the axis
//               line through the current centroid of the layer nearest to it < limb radius (to enter),
//               or, once inserted, < radius + kInsertStayMargin or inside that layer's current
//               particle ring (a fork may push the wall outwards; no flicker at the boundary)
//   layers      number of layers i with i * layer_spacing <= depth (1 .. L when inserted)
//   cutting     plane through the anvil's centre (heel + length / 2 along its axis) spanned by the
//   plane       mean fork axis u and the lateral offset w from the anvil centre to the cartridge
//               centre (perpendicular to u): it contains both fork axes when they are parallel. A
//               fork without a partner in the scene uses the direction to the nearest other limb.
//   j_c         from the current positions of layer 0: the in-layer segment (j, j + 1 mod C) whose
//               ends lie on opposite sides of the cutting plane, on the side of the limb facing the
//               other fork (largest dot of the segment midpoint - layer centroid with w); may be the
//               wrap-around link (C - 1, 0)
//   angle       acos(dot(axis_anvil, axis_cartridge)) in degrees (det::acos)
// Lock: angle < kLockAngleDeg, |heel offset along u| < kLockHeelOffset, lateral heel distance
// < 2 * (largest limb radius) + kLockLateralMargin, cartridge jaw < kLockJawBelow; it unlocks when
// any of them fails the looser kUnlock* threshold. Fire: the rising edge of button bit 0 on the
// cartridge; it fires when locked, not fired before (one cartridge per session), both forks inserted
// in different limbs and L_c = min(layers_anvil, layers_cartridge) >= 1; otherwise "fire-refused".
#include <algorithm>
#include <cmath>

#include "sim/detmath.hpp"
#include "sim/tool_geometry.hpp"

namespace sim {

Vec3 layer_centroid(const ToolContext& ctx, const State& s, int limb, int layer) {
  const LimbLayout& lay = ctx.limbs[limb];
  Vec3 c;
  for (int j = 0; j < lay.per_layer; ++j) c += s.x[lay.particle(layer, j)];
  return c / static_cast<double>(lay.per_layer);
}

namespace {

struct LimbFrame {
  Vec3 c0, axis;
  double radius = 0, length = 0, spacing = 0;
  int layers = 0;
};

LimbFrame limb_frame(const ToolContext& ctx, const State& s, int l) {
  const LimbLayout& lay = ctx.limbs[l];
  LimbFrame f;
  f.c0 = layer_centroid(ctx, s, l, 0);
  f.axis = lay.axis;
  f.radius = lay.radius;
  f.spacing = lay.layer_spacing;
  f.layers = lay.layers;
  f.length = lay.layer_spacing * (lay.layers - 1);
  return f;
}

int layers_covered(const LimbFrame& f, double depth) {
  if (!(f.spacing > 0)) return 1;
  const int n = static_cast<int>(std::floor(depth / f.spacing)) + 1;
  return std::clamp(n, 1, f.layers);
}

Vec3 perpendicular(const Vec3& v, const Vec3& u) { return v - u * dot(v, u); }

}  // namespace

namespace {
// Is the tip inside the current ring of layer `layer` of limb l (projected on the plane across the
// axis)? Crossing-number test on the polygon p(layer, 0) .. p(layer, C - 1).
bool inside_ring(const ToolContext& ctx, const State& s, int l, int layer, const Vec3& tip) {
  const LimbLayout& lay = ctx.limbs[l];
  const Vec3 c = layer_centroid(ctx, s, l, layer);
  const double tu = dot(tip - c, lay.bottom), tv = dot(tip - c, lay.side);
  bool in = false;
  for (int j = 0; j < lay.per_layer; ++j) {
    const Vec3 a = s.x[lay.particle(layer, j)] - c, b = s.x[lay.particle(layer, j + 1)] - c;
    const double au = dot(a, lay.bottom), av = dot(a, lay.side), bu = dot(b, lay.bottom), bv = dot(b, lay.side);
    if ((av > tv) != (bv > tv)) {
      const double u = au + (tv - av) * (bu - au) / (bv - av);
      if (tu < u) in = !in;
    }
  }
  return in;
}
}  // namespace

ForkReading read_fork(const ToolContext& ctx, const State& s, int tool) {
  const ToolSpec& spec = ctx.scene.tools[tool];
  const ToolState& ts = s.tools[tool];
  const Vec3 tip = tool_tip(spec, ts);
  ForkReading r;
  // A fork already in a limb stays attributed to it while its tip remains inside; it may then push
  // the wall outwards beyond the rest radius, so "inside" is then also the current ring of the layer
  // nearest to the tip.
  const int current = (ts.flags & kToolInserted) ? static_cast<int>(ts.extra[kExtraLimb]) : -1;
  auto try_limb = [&](int l) {
    const LimbLayout& lay = ctx.limbs[l];
    const double axial = dot(tip - lay.origin, lay.axis);
    if (!(axial > 0)) return false;
    const int layer = std::clamp(static_cast<int>(std::floor(axial / lay.layer_spacing + 0.5)), 0, lay.layers - 1);
    const Vec3 d = tip - layer_centroid(ctx, s, l, layer);
    // Entering: within the limb radius; staying in: within the radius + kInsertStayMargin, or in the ring.
    bool in = norm(d - lay.axis * dot(d, lay.axis)) < lay.radius + (l == current ? kInsertStayMargin : 0.0);
    if (!in && l == current) in = inside_ring(ctx, s, l, layer, tip);
    // After the fire the two lumens are one channel: a fork stays in until its tip is back out
    // through the opening (axial <= 0), instead of flickering between the joined limbs.
    if (!in && l == current && (ts.flags & kToolFired)) in = true;
    if (!in) return false;
    const LimbFrame f = limb_frame(ctx, s, l);
    r.inside = true;
    r.limb = l;
    r.depth = std::min(axial, f.length);
    r.layers = layers_covered(f, r.depth);
    return true;
  };
  // Order: the limb it is in, the limb it is meant for (ToolSpec::limb), then the others in order.
  int intended = -1;
  for (int l = 0; l < static_cast<int>(ctx.scene.limbs.size()); ++l)
    if (ctx.scene.limbs[l].name == spec.limb) intended = l;
  const int n = static_cast<int>(ctx.limbs.size());
  if (current >= 0 && current < n && try_limb(current)) return r;
  if (intended >= 0 && intended < n && intended != current && try_limb(intended)) return r;
  for (int l = 0; l < n; ++l)
    if (l != current && l != intended && try_limb(l)) return r;
  return r;
}

int cut_link(const ToolContext& ctx, const State& s, int limb, const Vec3& on_plane, const Vec3& n,
             const Vec3& towards) {
  const LimbLayout& lay = ctx.limbs[limb];
  const int C = lay.per_layer;
  const Vec3 c0 = layer_centroid(ctx, s, limb, 0);
  int best = -1;
  double best_v = -1e300;
  for (int j = 0; j < C; ++j) {
    const Vec3& a = s.x[lay.particle(0, j)];
    const Vec3& b = s.x[lay.particle(0, j + 1)];
    const bool sa = dot(a - on_plane, n) >= 0, sb = dot(b - on_plane, n) >= 0;
    if (sa == sb) continue;
    const double v = dot((a + b) * 0.5 - c0, towards);
    if (v > best_v) {
      best_v = v;
      best = j;
    }
  }
  return best;
}

// Both forks: of the layer-0 links the cutting plane crosses, the one nearest the blade line (the
// line midway between the two fork axes, direction u). The blade is shared by both limbs, so the two
// cut links face each other (mirror images for mirrored limbs) and the joined seams do not cross.
int cut_link_near_blade(const ToolContext& ctx, const State& s, int limb, const Vec3& on_plane, const Vec3& n,
                        const Vec3& blade, const Vec3& u) {
  const LimbLayout& lay = ctx.limbs[limb];
  int best = -1;
  double best_d = 1e300;
  for (int j = 0; j < lay.per_layer; ++j) {
    const Vec3& a = s.x[lay.particle(0, j)];
    const Vec3& b = s.x[lay.particle(0, j + 1)];
    if ((dot(a - on_plane, n) >= 0) == (dot(b - on_plane, n) >= 0)) continue;
    const Vec3 d = (a + b) * 0.5 - blade;
    const double dist = norm2(d - u * dot(d, u));
    if (dist < best_d) {
      best_d = dist;
      best = j;
    }
  }
  return best;
}

namespace {

void set_flag(ToolState& t, uint32_t bit, bool on) {
  if (on) t.flags |= bit;
  else t.flags &= ~bit;
}

double mm(double m) { return m * 1e3; }

// Signed circular offset of the cut (j_c + 1/2) from particle index am on a ring of C, in links, in
// (-C/2, C/2]: a multiple of 1/2, exact in binary.
double circular_offset(int jc, int am, int C) {
  double d = (jc + 0.5) - am;
  while (d > 0.5 * C) d -= C;
  while (d <= -0.5 * C) d += C;
  return d;
}

// Insertion depth, layers, limb, insert / withdraw events of one fork.
void update_fork_insertion(const ToolContext& ctx, State& s, int tool, Events& ev) {
  ToolState& ts = s.tools[tool];
  const ForkReading r = read_fork(ctx, s, tool);
  const bool was = ts.flags & kToolInserted;
  const bool now = r.inside && (was || r.depth >= kInsertEnter);
  const std::string& name = ctx.scene.tools[tool].name;
  if (now && !was) {
    ev.push_back({s.step, InsertEvent{name, ctx.scene.limbs[r.limb].name, ctx.scene.tools[tool].limb,
                                      event_round(mm(r.depth), kEventMmSteps)}});
  } else if (was && !now) {
    const int l = static_cast<int>(ts.extra[kExtraLimb]);
    ev.push_back({s.step, WithdrawEvent{name, l >= 0 ? ctx.scene.limbs[l].name : std::string()}});
  }
  set_flag(ts, kToolInserted, now);
  ts.extra[kExtraLimb] = now ? r.limb : -1;
  ts.extra[kExtraDepthMm] = now ? mm(r.depth) : 0.0;
  ts.extra[kExtraLayers] = now ? r.layers : 0;
  ts.extra[kExtraJc] = -1;
}

// Cutting plane for `tool` (centre c, axis u, lateral direction w towards the other fork).
struct Plane {
  bool ok = false;
  Vec3 point, normal, towards;
};

Plane plane_from(const Vec3& c, const Vec3& u, const Vec3& offset) {
  Plane pl;
  const Vec3 w = perpendicular(offset, u);
  const Vec3 n = cross(u, w);
  if (!(norm(w) > 1e-9) || !(norm(n) > 1e-12)) return pl;
  pl.ok = true;
  pl.point = c;
  pl.normal = normalized(n);
  pl.towards = normalized(w);
  return pl;
}

Vec3 fork_centre(const ToolContext& ctx, const State& s, int tool) {
  return tool_to_world(s.tools[tool], Vec3{0.5 * ctx.scene.tools[tool].length, 0, 0});
}

// Single fork: the direction towards the nearest other limb (its layer-0 centroid).
void single_fork_cut(const ToolContext& ctx, State& s, int tool) {
  ToolState& ts = s.tools[tool];
  if (!(ts.flags & kToolInserted)) return;
  const int l = static_cast<int>(ts.extra[kExtraLimb]);
  const Vec3 c = fork_centre(ctx, s, tool);
  int other = -1;
  double best = 1e300;
  for (int k = 0; k < static_cast<int>(ctx.limbs.size()); ++k) {
    if (k == l) continue;
    const double d = norm2(layer_centroid(ctx, s, k, 0) - c);
    if (d < best) { best = d; other = k; }
  }
  if (other < 0) return;
  const Plane pl = plane_from(c, tool_axis(ts), layer_centroid(ctx, s, other, 0) - c);
  if (pl.ok) ts.extra[kExtraJc] = cut_link(ctx, s, l, pl.point, pl.normal, pl.towards);
}

bool update_stapler(const ToolContext& ctx, State& s, Events& ev, FireRequest* fire) {
  const Scene& sc = ctx.scene;
  int ia = -1, ic = -1;
  for (int t = 0; t < static_cast<int>(sc.tools.size()); ++t) {
    if (!is_fork(sc.tools[t].kind)) continue;
    update_fork_insertion(ctx, s, t, ev);
    if (sc.tools[t].kind == ToolKind::StaplerAnvil && ia < 0) ia = t;
    if (sc.tools[t].kind == ToolKind::StaplerCartridge && ic < 0) ic = t;
  }
  for (int t = 0; t < static_cast<int>(sc.tools.size()); ++t)
    if (is_fork(sc.tools[t].kind) && t != ia && t != ic) single_fork_cut(ctx, s, t);
  if (ia < 0 || ic < 0) {
    if (ia >= 0) single_fork_cut(ctx, s, ia);
    if (ic >= 0) single_fork_cut(ctx, s, ic);
    return false;
  }
  ToolState& A = s.tools[ia];
  ToolState& B = s.tools[ic];
  const Vec3 dA = tool_axis(A), dB = tool_axis(B);
  const double angle = det::rad2deg(det::acos(std::clamp(dot(dA, dB), -1.0, 1.0)));
  A.extra[kExtraAngleDeg] = angle;
  B.extra[kExtraAngleDeg] = angle;
  Vec3 u = dA + dB;
  u = norm(u) > 1e-9 ? normalized(u) : dA;
  const Vec3 cA = fork_centre(ctx, s, ia), cB = fork_centre(ctx, s, ic);
  const Plane pl = plane_from(cA, u, cB - cA);
  if (pl.ok) {
    const Vec3 blade = (cA + cB) * 0.5;
    if (A.flags & kToolInserted)
      A.extra[kExtraJc] =
          cut_link_near_blade(ctx, s, static_cast<int>(A.extra[kExtraLimb]), pl.point, pl.normal, blade, u);
    if (B.flags & kToolInserted)
      B.extra[kExtraJc] =
          cut_link_near_blade(ctx, s, static_cast<int>(B.extra[kExtraLimb]), pl.point, pl.normal, blade, u);
  }

  // Lock / unlock.
  double rmax = 0;
  for (const LimbLayout& l : ctx.limbs) rmax = std::max(rmax, l.radius);
  const Vec3 heel = B.position - A.position;
  const double heel_offset = dot(heel, u);
  const double lateral = norm(perpendicular(heel, u));
  const bool locked = B.flags & kToolLocked;
  const double a_max = locked ? kUnlockAngleDeg : kLockAngleDeg;
  const double h_max = locked ? kUnlockHeelOffset : kLockHeelOffset;
  const double l_max = 2 * rmax + (locked ? kUnlockLateralMargin : kLockLateralMargin);
  const double j_max = locked ? kUnlockJawAbove : kLockJawBelow;
  std::string why;
  if (!(angle < a_max)) why = "forks not parallel";
  else if (!(std::fabs(heel_offset) < h_max)) why = "heels not aligned";
  else if (!(lateral < l_max)) why = "forks too far apart";
  else if (!(B.jaw < j_max)) why = "stapler opened";
  StaplerPose geo;
  geo.angle_deg = event_round(angle, kEventDegSteps);
  geo.heel_offset_mm = event_round(mm(heel_offset), kEventMmSteps);
  geo.lateral_mm = event_round(mm(lateral), kEventMmSteps);
  geo.jaw = event_round(B.jaw, kEventJawSteps);
  if (!locked && why.empty()) {
    set_flag(A, kToolLocked, true);
    set_flag(B, kToolLocked, true);
    A.extra[kExtraLockStep] = static_cast<double>(s.step);
    B.extra[kExtraLockStep] = static_cast<double>(s.step);
    ev.push_back({s.step, LockEvent{geo}});
  } else if (locked && !why.empty()) {
    set_flag(A, kToolLocked, false);
    set_flag(B, kToolLocked, false);
    ev.push_back({s.step, UnlockEvent{geo, why}});
  }

  // Fire on the rising edge of the button.
  const bool pressed = B.buttons & kFireButton;
  const bool edge = pressed && !(B.flags & kToolButtonHeld);
  set_flag(B, kToolButtonHeld, pressed);
  if (!edge) return false;
  const bool ins_a = A.flags & kToolInserted, ins_b = B.flags & kToolInserted;
  const int la = static_cast<int>(A.extra[kExtraLimb]), lb = static_cast<int>(B.extra[kExtraLimb]);
  const int nA = static_cast<int>(A.extra[kExtraLayers]), nB = static_cast<int>(B.extra[kExtraLayers]);
  const int Lc = std::min(nA, nB);
  const int jA = static_cast<int>(A.extra[kExtraJc]), jB = static_cast<int>(B.extra[kExtraJc]);
  std::string refuse;
  if (!(B.flags & kToolLocked)) refuse = "stapler not locked";
  else if (B.flags & kToolFired) refuse = "cartridge already fired";
  else if (!ins_a) refuse = "anvil fork not inserted in a limb";
  else if (!ins_b) refuse = "cartridge fork not inserted in a limb";
  else if (la == lb) refuse = "both forks are in the same limb";
  else if (Lc < 1) refuse = "no layer covered by both forks";
  else if (jA < 0 || jB < 0) refuse = "the cutting plane does not cross the open end of both limbs";
  const double depth_a = event_round(A.extra[kExtraDepthMm], kEventMmSteps);
  const double depth_b = event_round(B.extra[kExtraDepthMm], kEventMmSteps);
  if (!refuse.empty()) {
    ev.push_back({s.step, FireRefusedEvent{geo.angle_deg, depth_a, depth_b, nA, nB, refuse}});
    return false;
  }
  FireEvent p;
  p.angle_deg = geo.angle_deg;
  p.depth_anvil_mm = depth_a;
  p.depth_cartridge_mm = depth_b;
  p.layers_anvil = nA;
  p.layers_cartridge = nB;
  p.layers_cut = Lc;
  p.limb_a = sc.limbs[la].name;
  p.limb_b = sc.limbs[lb].name;
  p.jc_a = jA;
  p.jc_b = jB;
  // What scoring needs at the fire (issue 13): see sim/event.hpp FireEvent.
  p.heel_offset_mm = geo.heel_offset_mm;
  p.lateral_mm = geo.lateral_mm;
  p.jaw = geo.jaw;
  p.lock_step = static_cast<int64_t>(B.extra[kExtraLockStep]);
  const int amA = sc.limbs[la].antimesenteric, amB = sc.limbs[lb].antimesenteric;
  p.am_a = amA;
  p.am_b = amB;
  p.dj_a = event_round(circular_offset(jA, amA, ctx.limbs[la].per_layer), kEventLinkSteps);
  p.dj_b = event_round(circular_offset(jB, amB, ctx.limbs[lb].per_layer), kEventLinkSteps);
  ev.push_back({s.step, std::move(p)});
  set_flag(A, kToolFired, true);
  set_flag(B, kToolFired, true);
  if (fire) {
    fire->limb_a = la;
    fire->limb_b = lb;
    fire->layers_cut = Lc;
    fire->jc_a = jA;
    fire->jc_b = jB;
  }
  return true;
}

}  // namespace

// Per step, after apply_input: every forceps in tool order, then the stapler.
bool update_tools(const ToolContext& ctx, State& s, Events& ev, FireRequest* fire) {
  for (ToolState& t : s.tools)
    if (t.extra.size() != kExtraCount) init_tool_extra(t);  // a hand-made or foreign state
  for (int t = 0; t < static_cast<int>(ctx.scene.tools.size()); ++t)
    if (ctx.scene.tools[t].kind == ToolKind::Forceps) update_forceps(ctx, s, t, ev);
  return update_stapler(ctx, s, ev, fire);
}

}  // namespace sim
