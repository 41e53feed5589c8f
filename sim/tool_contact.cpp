// Tool contact (issue 3; paper 5.3: particles are rigid spheres, tools carry capsule / box colliders).
// After the integrator and the table contact, every free particle (a sphere of its limb's particle
// radius), in particle order, is tested against every tool in tool order:
//   - forceps jaw capsules: a particle closer than jaw radius + particle radius to a jaw's segment is
//     put on the capsule's inflated surface along the closest-point direction, and takes the jaw's
//     surface velocity along that direction: the tool's linear velocity plus the sweep of an opening
//     or closing jaw, estimated as the part of the push that the particle's own motion into the jaw
//     does not explain, per dt, capped at kMaxJawSweepSpeed (so the push of a rotating jaw is an
//     impulse and a tool force, not a position change with no force). The jaws push only
//     from the outside: a particle between the two jaws (within their length, on the inner side of a
//     jaw's centre line) is not pushed by that jaw, so tissue that the jaws close on stays between
//     them to be grasped. Particles grasped by a forceps do not collide with that forceps.
//   - fork inside a lumen (ToolState flag kToolInserted), the wall of that limb: it stays outside
//     the fork. For a particle, and for three points (u = 1/4, 1/2,
//     3/4) of every stretch in-layer link, with the wall's current outward normal n there (the
//     counter-clockwise ring tangent crossed with the limb axis): if the ray from the point along n
//     meets the fork's box inflated by r, starting within kOutsideReach, the point moves to where the
//     ray leaves the box (a link moves both ends). So a fork in the lumen pushes the wall outwards,
//     lifts a collapsed wall (the soft default limbs lie flat on the table) over itself, and does not
//     slip through the gaps between particles: with soft links and spheres alone a particle slides
//     off an edge of the 4 mm fork and the fork passes between two particles; and the tip slides
//     between the walls of a collapsed lumen instead of bulldozing the wall ahead of it.
//     A fork in a lumen does not touch the particles of other limbs (they lie outside that wall;
//     there is no contact between limbs).
//   - the stapler's clamp: on the faces of its two forks that face each other, the contact distance
//     is reduced so that the two walls clamped between them keep the tissue contact's reach
//     (thickness + margin) between them (see Clamp below); a fork's other faces keep the particle
//     radius.
//   - fork boxes otherwise: the box inflated by the particle radius (a rounded box). A centre outside the core
//     box goes along the closest-point direction to distance r; a centre inside the core box leaves
//     through a face of the inflated box: the face it entered through this step (swept test, from
//     its and the tool's previous positions x - v dt, the tool's orientation taken as constant over
//     the step), else, for a particle of the limb the fork is inserted in, the nearest face whose
//     normal does not point towards the limb axis (a fork in the lumen pushes the wall outwards),
//     else the nearest face.
// Each push removes the particle's velocity into the collider relative to the tool's linear
// velocity, and Coulomb friction takes off relative tangential velocity in proportion to the normal
// velocity removed (coefficients kForcepsFriction for the toothed jaws, kForkFriction for the smooth
// forks: more and the forks drag the wall draped over them into the limb as they are inserted); the
// impulse m * dv, divided by dt, is the contact force on the tool. ToolState::force is
// the total force the tissue applies to the tool: the anchor springs of its grasps (at the end of the
// step) plus these contact forces, summed in particle order. Rotation of a tool within a step is not
// modelled in the relative velocity of the forks (a jaw's sweep is estimated from its push, above).
// Returns the number of particles a collider moved.
#include <algorithm>
#include <cmath>

#include "sim/detmath.hpp"
#include "sim/forces.hpp"
#include "sim/tool_geometry.hpp"

namespace sim {

namespace {

// Contact response of a point moving with velocity v against a tool moving with tool_v, pushed out
// along n: the inward relative normal velocity is removed, and Coulomb friction (coefficient mu)
// takes off relative tangential velocity in proportion to the normal velocity removed (as the table
// contact does). Returns the velocity change (zero when the point already moves away).
Vec3 contact_dv(const Vec3& v, const Vec3& n, const Vec3& tool_v, double mu) {
  const Vec3 rel = v - tool_v;
  const double vn = dot(rel, n);
  if (!(vn < 0)) return {};
  const Vec3 rt = rel - n * vn;
  const double tn = norm(rt);
  const double keep = tn > mu * -vn ? 1.0 - mu * -vn / tn : 0.0;
  return (tool_v + rt * keep) - v;
}

// Particles a collider moved this step (World::step counts them as tool work in its energy check).
struct Moved {
  std::vector<uint8_t> flag;
  size_t count = 0;
  void set(State& s, uint32_t p, const Vec3& x) {
    const Vec3& o = s.x[p];
    if (o.x != x.x || o.y != x.y || o.z != x.z) {
      if (!flag[p]) ++count;
      flag[p] = 1;
    }
    s.x[p] = x;
  }
};

void remove_inward(State& s, uint32_t p, const Vec3& n, const Vec3& tool_v, double mu, double dt, Vec3& tool_force) {
  const Vec3 dv = contact_dv(s.v[p], n, tool_v, mu);
  s.v[p] += dv;
  tool_force -= dv * (s.mass[p] / dt);  // the impulse on the particle is m dv; the tool gets the opposite
}

// Slab test of the segment from `from` to `to` (box-local, centred) against the box of half extents
// `ext`: the face (axis, sign) through which it enters. Returns false when `from` is already inside.
bool entry_face(const Vec3& from, const Vec3& to, const Vec3& ext, int* axis, double* sign) {
  bool outside = false;
  double t_enter = -1;
  for (int k = 0; k < 3; ++k) {
    const double d = to[k] - from[k];
    double t;
    double sg;
    if (from[k] > ext[k]) {
      outside = true;
      if (!(d < 0)) continue;
      t = (ext[k] - from[k]) / d;
      sg = 1;
    } else if (from[k] < -ext[k]) {
      outside = true;
      if (!(d > 0)) continue;
      t = (-ext[k] - from[k]) / d;
      sg = -1;
    } else {
      continue;
    }
    if (t > t_enter) {
      t_enter = t;
      *axis = k;
      *sign = sg;
    }
  }
  return outside && t_enter >= 0;
}

// A fork inside the lumen of limb l keeps that limb's wall outside itself. For a point q of the
// wall (a particle, or a point of a stretch in-layer link), with the wall's
// current outward normal n at q: cast the ray q + t n, t >= 0; if it meets the fork's box inflated by
// the particle radius, starting within kOutsideReach (the point is inside the box, or the fork lies
// just outside the wall, i.e. it has slipped through), q is moved to where the ray leaves the box.
// So the fork pushes the wall outwards, lifts a collapsed wall over itself, and never slips through
// a gap between two particles. This holds around the tip too (the inflated box includes the
// rounded end): the tip slides between the walls of a collapsed lumen instead of pushing the wall
// ahead of it. Returns the push distance (0: no push).
constexpr double kOutsideReach = 1e-3;  // m: a step of a fork at 1 m/s; more lets folds of a collapsed wall wind around it

double outside_push(const Vec3& q, const Vec3& n, const Box& b, const Vec3& ext) {
  const Quat qi = conj(b.q);
  const Vec3 centre = b.centre_local();
  const Vec3 o = rotate(qi, q - b.origin) - centre;
  const Vec3 dir = rotate(qi, n);
  double t0 = -1e300, t1 = 1e300;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(dir[k]) < 1e-12) {
      if (std::fabs(o[k]) >= ext[k]) return 0;
      continue;
    }
    double ta = (-ext[k] - o[k]) / dir[k], tb = (ext[k] - o[k]) / dir[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 <= t1) || !(t1 > 0) || !(t0 < kOutsideReach)) return 0;
  return t1;
}

// Outward normal of limb l's wall at particle p = p(i, j): cross(x(i, j+1) - x(i, j-1), axis), the
// counter-clockwise ring tangent turned outwards (paper 3.1.1 / 3.1.4 orientation).
Vec3 wall_normal(const State& s, const LimbLayout& lay, uint32_t p) {
  const uint32_t k = p - lay.first_particle;
  const int i = static_cast<int>(k) / lay.per_layer, j = static_cast<int>(k) % lay.per_layer;
  return normalized(cross(s.x[lay.particle(i, j + 1)] - s.x[lay.particle(i, j - 1)], lay.axis));
}

bool push_outside(State& s, uint32_t p, const LimbLayout& lay, const Box& b, const Vec3& ext, const Vec3& tool_v,
                  double mu, double dt, Vec3& tool_force, Moved& moved) {
  const Vec3 n = wall_normal(s, lay, p);
  if (!(norm2(n) > 0)) return false;
  const double t = outside_push(s.x[p], n, b, ext);
  if (!(t > 0)) return false;
  moved.set(s, p, s.x[p] + n * t);
  remove_inward(s, p, n, tool_v, mu, dt, tool_force);
  return true;
}

// The same for the point q = (1 - u) x_a + u x_b of the in-layer link (a, b) (counter-clockwise, so
// its outward normal is cross(x_b - x_a, axis)): both ends move, in proportion to u (pinned ends not
// at all), so that q leaves the box; the inward velocity of q is removed the same way.
void push_link_outside(State& s, uint32_t pa, uint32_t pb, double u, const Vec3& axis, const Box& b, const Vec3& ext,
                       const Vec3& tool_v, double mu, double dt, Vec3& tool_force, Moved& moved) {
  const Vec3 n = normalized(cross(s.x[pb] - s.x[pa], axis));
  if (!(norm2(n) > 0)) return;
  const Vec3 q = s.x[pa] * (1 - u) + s.x[pb] * u;
  const double push = outside_push(q, n, b, ext);
  if (!(push > 0)) return;
  const double wa = s.inv_mass[pa] > 0 ? 1 - u : 0, wb = s.inv_mass[pb] > 0 ? u : 0;
  const double W = (1 - u) * wa + u * wb;
  if (!(W > 0)) return;
  moved.set(s, pa, s.x[pa] + n * (push * wa / W));
  moved.set(s, pb, s.x[pb] + n * (push * wb / W));
  const Vec3 dv = contact_dv(s.v[pa] * (1 - u) + s.v[pb] * u, n, tool_v, mu);
  const Vec3 dva = dv * (wa / W), dvb = dv * (wb / W);
  s.v[pa] += dva;
  s.v[pb] += dvb;
  tool_force -= (dva * s.mass[pa] + dvb * s.mass[pb]) / dt;
}

// World-space bounding box (centre c, half extents h) of a collider's reach, for the broadphase.
struct Bounds {
  Vec3 c, h;
  bool all = false;   // test everything (a tool orientation too far from a unit quaternion)
  bool none = false;  // nothing to test (no collider of this kind)
  // Written as "not provably far", so that a NaN coordinate goes to the narrow phase as before.
  bool near(const Vec3& x) const {
    if (none) return false;
    return all || !(std::fabs(x.x - c.x) >= h.x || std::fabs(x.y - c.y) >= h.y || std::fabs(x.z - c.z) >= h.z);
  }
  // Does the segment [a, b] come near (both ends beyond one face of the bounds: no)?
  bool near_segment(const Vec3& a, const Vec3& b) const {
    if (none) return false;
    if (all) return true;
    for (int k = 0; k < 3; ++k) {
      const double hi = c[k] + h[k], lo = c[k] - h[k];
      if ((a[k] >= hi && b[k] >= hi) || (a[k] <= lo && b[k] <= lo)) return false;
    }
    return true;
  }
  // Does the box [lo, hi] come near?
  bool near_box(const Vec3& lo, const Vec3& hi) const {
    if (none) return false;
    if (all) return true;
    for (int k = 0; k < 3; ++k)
      if (lo[k] >= c[k] + h[k] || hi[k] <= c[k] - h[k]) return false;
    return true;
  }
};

bool finite_bounds(const Bounds& b) { return finite(b.c) && finite(b.h); }

// Margin over the rounding of the narrow phase (coordinates of magnitude up to `scale`).
double bounds_margin(double scale) { return 1e-6 + 1e-9 * scale; }

// A box inflated by `grow` (particle radius + reach): a point that the narrow phase (local frame,
// |local_k| < half_k + grow) can touch lies within these world bounds.
Bounds box_bounds(const Box& b, double grow) {
  Bounds o;
  const double qn2 = b.q.w * b.q.w + b.q.x * b.q.x + b.q.y * b.q.y + b.q.z * b.q.z;
  if (!(std::fabs(qn2 - 1) < 1e-10)) {
    o.all = true;
    return o;
  }
  o.c = b.origin + rotate(b.q, b.centre_local());
  const Vec3 cols[3] = {rotate(b.q, Vec3{1, 0, 0}), rotate(b.q, Vec3{0, 1, 0}), rotate(b.q, Vec3{0, 0, 1})};
  const double margin = bounds_margin(std::fabs(b.origin.x) + std::fabs(b.origin.y) + std::fabs(b.origin.z) +
                                      2 * (b.half.x + b.half.y + b.half.z) + grow);
  for (int j = 0; j < 3; ++j) {
    double h = margin;
    for (int k = 0; k < 3; ++k) h += std::fabs(cols[k][j]) * (b.half[k] + grow);
    o.h[j] = h;
  }
  return o;
}

// Capsules (world segments) grown by `grow` (particle radius): bounds of all of them.
Bounds capsule_bounds(const std::vector<Capsule>& caps, double grow) {
  Bounds o;
  if (caps.empty()) {
    o.none = true;
    return o;
  }
  Vec3 lo = caps[0].a, hi = caps[0].a;
  double rad = 0, scale = 0;
  for (const Capsule& c : caps) {
    for (const Vec3& e : {c.a, c.b})
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], e[k]);
        hi[k] = std::max(hi[k], e[k]);
        scale = std::max(scale, std::fabs(e[k]));
      }
    rad = std::max(rad, c.radius);
  }
  const double m = bounds_margin(scale + rad + grow);
  o.c = (lo + hi) * 0.5;
  o.h = (hi - lo) * 0.5 + Vec3{rad + grow + m, rad + grow + m, rad + grow + m};
  return o;
}

// The stapler's clamp (issue 12). The two forks of the stapler (the scene's first anvil and first
// cartridge) side by side clamp the walls of the two limbs between their facing faces: each fork's
// own wall outside it, the two walls against each other. A fork pushes a particle to its face
// inflated by the particle radius r, so facing faces a gap g apart leave g - 2 r between the two
// walls; when that is less than the tissue contact's reach r_c + margin (sim/tissue_contact.hpp),
// the two position projections press the walls into each other and the penalty contact between
// them, a force in the next integrator step, cannot hold them apart against a projection after it.
// So on the facing face a fork's contact distance is c = clamp((g - (r_c + margin)) / 2, 0, r)
// instead of r: the clamped walls keep the tissue contact's reach between them and the
// compression of the clamp is taken between each jaw and its wall (the particle's sphere is
// pressed up to r - c into the jaw). The rounded-box shape is kept: the facing face of the core box
// moves in by r - c and the core is inflated by r as everywhere else.
struct Clamp {
  int axis = -1;     // tool-local axis (1: width, 2: thickness) of the facing face; -1: no clamp
  double sign = 0;   // which face of that axis faces the other fork
  double gap = 0;    // m, between the facing faces (negative: they overlap)
};

// Local axis k of a box in the world.
Vec3 box_axis(const Box& b, int k) {
  Vec3 e;
  e[k] = 1;
  return rotate(b.q, e);
}

// The face of fork box b that faces box o, when they lie side by side (separated across their
// length, overlapping along it and along the third axis).
Clamp facing_face(const Box& b, const Box& o) {
  Clamp c;
  const Vec3 oc = o.origin + rotate(o.q, o.centre_local());
  const Vec3 d = rotate(conj(b.q), oc - b.origin) - b.centre_local();
  double gap[3];
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = box_axis(b, k);
    double support = 0;  // half extent of o along e
    for (int j = 0; j < 3; ++j) support += std::fabs(dot(e, box_axis(o, j))) * o.half[j];
    gap[k] = std::fabs(d[k]) - b.half[k] - support;
  }
  int k = 1;
  if (gap[2] > gap[1]) k = 2;
  if (!(gap[0] < 0) || !(gap[3 - k] < 0)) return c;  // not side by side
  if (!finite(d)) return c;
  c.axis = k;
  c.sign = d[k] >= 0 ? 1.0 : -1.0;
  c.gap = gap[k];
  return c;
}

// The core box whose inflation by r puts the facing face c = clamp((gap - reach) / 2, 0, r) from
// the jaw (reach: the tissue contact's r_c + margin); b itself when the clamp leaves r.
Box clamped_box(const Box& b, const Clamp& c, double r, double reach) {
  if (c.axis < 0) return b;
  const double keep = std::clamp(0.5 * (c.gap - reach), 0.0, r);
  const double in = std::min(r - keep, b.half[c.axis]);
  if (!(in > 0)) return b;
  Box o = b;
  o.half[c.axis] -= 0.5 * in;
  o.origin -= box_axis(b, c.axis) * (c.sign * 0.5 * in);
  return o;
}

}  // namespace

size_t resolve_tool_contacts(const ToolContext& ctx, State& s) {
  const Scene& sc = ctx.scene;
  const double dt = sc.dt;
  const size_t nt = std::min(sc.tools.size(), s.tools.size());
  std::vector<Vec3> force(nt);

  // Anchor springs: the force on the tool is the opposite of the force on the particle.
  for (const AnchorSpring& a : s.anchors) {
    if (a.tool >= nt) continue;
    const Vec3 d = anchor_target(s, a) - s.x[a.particle];
    const Vec3 dv = anchor_target_velocity(s, a) - s.v[a.particle];
    force[a.tool] -= d * a.stiffness + dv * a.damping;
  }

  std::vector<ToolColliders> col(nt);
  std::vector<std::vector<char>> held(nt);
  std::vector<int> inserted_limb(nt, -1);
  std::vector<double> sn(nt, 0), cs(nt, 1), mu(nt, kForkFriction);
  for (size_t t = 0; t < nt; ++t) {
    col[t] = tool_colliders(sc.tools[t], s.tools[t]);
    if (sc.tools[t].kind == ToolKind::Forceps) {
      mu[t] = kForcepsFriction;
      det::sincos(forceps_half_angle(s.tools[t].jaw), &sn[t], &cs[t]);
      held[t].assign(s.x.size(), 0);
      for (const AnchorSpring& a : s.anchors)
        if (a.tool == t) held[t][a.particle] = 1;
    } else if ((s.tools[t].flags & kToolInserted) && !(s.tools[t].flags & kToolFired) &&
               s.tools[t].extra.size() > kExtraLimb) {
      // After the fire the two lumens are one channel: the one-limb lumen rule no longer applies and
      // the fork meets every particle as a plain rounded box.
      inserted_limb[t] = static_cast<int>(s.tools[t].extra[kExtraLimb]);
    }
  }

  // The stapler's clamp: the facing faces of its two forks.
  std::vector<Clamp> clamp(nt);
  {
    int ia = -1, ic = -1;
    for (size_t t = 0; t < nt; ++t) {
      if (sc.tools[t].kind == ToolKind::StaplerAnvil && ia < 0) ia = static_cast<int>(t);
      if (sc.tools[t].kind == ToolKind::StaplerCartridge && ic < 0) ic = static_cast<int>(t);
    }
    const bool tissue_contact = sc.contact.present && sc.contact.stiffness > 0;
    if (tissue_contact && ia >= 0 && ic >= 0 && !col[ia].boxes.empty() && !col[ic].boxes.empty()) {
      clamp[ia] = facing_face(col[ia].boxes[0], col[ic].boxes[0]);
      clamp[ic] = facing_face(col[ic].boxes[0], col[ia].boxes[0]);
    }
  }
  // The tissue contact's reach r_c + margin for a particle of radius r.
  auto reach_of = [&](double r) { return (sc.contact.thickness >= 0 ? sc.contact.thickness : r) + sc.contact.margin; };
  // Box bi of tool t as a particle of radius r meets it (the clamp's facing face: only box 0).
  auto contact_box = [&](size_t t, size_t bi, double r) {
    const Box& b = col[t].boxes[bi];
    return bi == 0 ? clamped_box(b, clamp[t], r, reach_of(r)) : b;
  };

  Moved moved;
  moved.flag.assign(s.x.size(), 0);

  double rmax = 0;
  for (double r : ctx.particle_radius) rmax = std::max(rmax, r);
  std::vector<Bounds> cap_bounds(nt);
  std::vector<std::vector<Bounds>> box_bounds_of(nt);
  for (size_t t = 0; t < nt; ++t) {
    cap_bounds[t] = capsule_bounds(col[t].capsules, rmax);
    for (const Box& b : col[t].boxes) box_bounds_of[t].push_back(box_bounds(b, rmax + kOutsideReach));
    // A non-finite tool pose (never from validated input) gets the narrow phase everywhere.
    cap_bounds[t].all |= !finite_bounds(cap_bounds[t]);
    for (Bounds& bb : box_bounds_of[t]) bb.all |= !finite_bounds(bb);
  }

  // One particle against the jaw capsules of tool t.
  auto capsules = [&](uint32_t p, size_t t) {
    const ToolSpec& spec = sc.tools[t];
    const ToolState& ts = s.tools[t];
    const double r = ctx.particle_radius[p];
    for (size_t c = 0; c < col[t].capsules.size(); ++c) {
      const Capsule& cap = col[t].capsules[c];
      const Vec3 q = closest_on_segment(cap.a, cap.b, s.x[p]);
      const Vec3 d = s.x[p] - q;
      const double reach = cap.radius + r;
      const double dist2 = norm2(d);
      if (!(dist2 < reach * reach)) continue;
      if (spec.kind == ToolKind::Forceps) {
        // Jaw c = 0 is the upper jaw (+z), 1 the lower; only its outer side pushes.
        const Vec3 pl = tool_to_local(ts, s.x[p]);
        if (pl.x >= 0 && pl.x <= spec.length * cs[t]) {
          const double side = c == 0 ? -pl.x * sn[t] + pl.z * cs[t] : -pl.x * sn[t] - pl.z * cs[t];
          if (c == 0 ? side < 0 : side <= 0) continue;
        }
      }
      const double dist = std::sqrt(dist2);
      Vec3 n;
      if (dist > 0) n = d / dist;
      else n = c == 0 ? tool_up(ts) : -tool_up(ts);
      // The jaw's surface velocity along n: the tool's linear velocity, plus the sweep of the jaw
      // (its opening or closing, the tool's rotation: not in ts.velocity), estimated from the part
      // of the penetration that the particle's own motion into the jaw over the step does not
      // explain, capped at kMaxJawSweepSpeed (a jump of the jaw between samples is not a motion).
      const double explained = std::max(0.0, -dot(s.v[p] - ts.velocity, n)) * dt;
      const double sweep = std::clamp((reach - dist - explained) / dt, 0.0, kMaxJawSweepSpeed);
      moved.set(s, p, q + n * reach);
      remove_inward(s, p, n, ts.velocity + n * sweep, mu[t], dt, force[t]);
    }
  };
  // One particle against the fork box b of tool t.
  auto box = [&](uint32_t p, size_t t, size_t bi) {
    const ToolState& ts = s.tools[t];
    const double r = ctx.particle_radius[p];
    const Box b = contact_box(t, bi, r);
    const Vec3 centre = b.centre_local();
    const Vec3 ext = b.half + Vec3{r, r, r};
    const int lim = inserted_limb[t];
    const bool own = lim >= 0 && lim < static_cast<int>(ctx.limbs.size()) && ctx.particle_limb[p] == lim;
    if (own && push_outside(s, p, ctx.limbs[lim], b, ext, ts.velocity, mu[t], dt, force[t], moved)) return;
    const Vec3 lc = rotate(conj(b.q), s.x[p] - b.origin) - centre;
    if (std::fabs(lc.x) >= ext.x || std::fabs(lc.y) >= ext.y || std::fabs(lc.z) >= ext.z) return;
    const Vec3 core{std::clamp(lc.x, -b.half.x, b.half.x), std::clamp(lc.y, -b.half.y, b.half.y),
                    std::clamp(lc.z, -b.half.z, b.half.z)};
    const Vec3 out = lc - core;
    const double o2 = norm2(out);
    Vec3 nl, lnew;
    if (o2 > 0) {
      if (!(o2 < r * r)) return;  // in a corner of the inflated box, outside the rounded one
      nl = out / std::sqrt(o2);
      lnew = core + nl * r;
    } else {
      int axis = -1;
      double sign = 1;
      // Swept: where was the particle, relative to the tool, at the start of the step?
      const Vec3 prev_world = (s.x[p] - s.v[p] * dt) - (b.origin - ts.velocity * dt);
      const Vec3 lp = rotate(conj(b.q), prev_world) - centre;
      if (!entry_face(lp, lc, ext, &axis, &sign)) {
        // Nearest face, restricted (for the wall of the limb the fork is in) to faces that do not
        // point into the lumen.
        Vec3 outward;
        if (own) outward = wall_normal(s, ctx.limbs[lim], p);
        double best = 1e300, best_any = 1e300;
        int axis_any = 0;
        double sign_any = 1;
        for (int k = 0; k < 3; ++k)
          for (int sg = 1; sg >= -1; sg -= 2) {
            const double pen = ext[k] - sg * lc[k];
            Vec3 e;
            e[k] = sg;
            if (pen < best_any) { best_any = pen; axis_any = k; sign_any = sg; }
            if (own && dot(rotate(b.q, e), outward) < 0) continue;
            if (pen < best) { best = pen; axis = k; sign = sg; }
          }
        if (axis < 0) { axis = axis_any; sign = sign_any; }
      }
      nl = Vec3{};
      nl[axis] = sign;
      lnew = lc;
      lnew[axis] = sign * ext[axis];
    }
    moved.set(s, p, b.origin + rotate(b.q, lnew + centre));
    remove_inward(s, p, rotate(b.q, nl), ts.velocity, mu[t], dt, force[t]);
  };

  // Groups of kGroup consecutive particles: when the group's bounding box (taken before any of them
  // moves; a particle moves only when it is itself processed) is near no collider, none of them is.
  constexpr uint32_t kGroup = 16;
  const uint32_t np = static_cast<uint32_t>(s.x.size());
  for (uint32_t g0 = 0; g0 < np; g0 += kGroup) {
    const uint32_t g1 = std::min(np, g0 + kGroup);
    Vec3 lo = s.x[g0], hi = s.x[g0];
    bool nonfinite = false;
    for (uint32_t p = g0; p < g1; ++p) {
      const Vec3& x = s.x[p];
      nonfinite |= !finite(x);
      lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
      hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
    }
    bool any = nonfinite;
    for (size_t t = 0; t < nt && !any; ++t) {
      any = cap_bounds[t].near_box(lo, hi);
      for (const Bounds& bb : box_bounds_of[t]) any = any || bb.near_box(lo, hi);
    }
    if (!any) continue;
    for (uint32_t p = g0; p < g1; ++p) {
      if (s.inv_mass[p] == 0) continue;
      for (size_t t = 0; t < nt; ++t) {
        if (!held[t].empty() && held[t][p]) continue;
        if (cap_bounds[t].near(s.x[p])) capsules(p, t);
        // A fork in a lumen touches only the wall around it: other limbs' tissue lies outside that wall.
        if (inserted_limb[t] >= 0 && ctx.particle_limb[p] != inserted_limb[t]) continue;
        for (size_t bi = 0; bi < col[t].boxes.size(); ++bi)
          if (box_bounds_of[t][bi].near(s.x[p])) box(p, t, bi);
      }
    }
  }
  // Forks in a lumen: the stretch in-layer links of that limb stay outside the fork too. Pushing a
  // link may push one of its particles into the fork sideways, so links and that limb's particles
  // take kLumenRounds alternating passes, particles last.
  constexpr double kLinkSamples[3] = {0.25, 0.5, 0.75};
  constexpr int kLumenRounds = 2;
  for (size_t t = 0; t < nt; ++t) {
    const int lim = inserted_limb[t];
    if (lim < 0 || lim >= static_cast<int>(ctx.limbs.size())) continue;
    const LimbLayout& lay = ctx.limbs[lim];
    for (int round = 0; round < kLumenRounds; ++round)
      for (size_t bi = 0; bi < col[t].boxes.size(); ++bi) {
        const Bounds& bb = box_bounds_of[t][bi];
        for (uint32_t li = lay.first_link; li < s.links.size(); ++li) {
          const Link& l = s.links[li];
          if (!l.alive || l.ring != 1 || l.kind != LinkKind::InLayer) continue;
          if (ctx.particle_limb[l.a] != lim || ctx.particle_limb[l.b] != lim) continue;
          // The samples lie on the segment; a sample that does not move leaves it as it is.
          if (!bb.near_segment(s.x[l.a], s.x[l.b])) continue;
          const double r = 0.5 * (ctx.particle_radius[l.a] + ctx.particle_radius[l.b]);
          const Box b = contact_box(t, bi, r);
          const Vec3 ext = b.half + Vec3{r, r, r};
          for (double u : kLinkSamples)
            push_link_outside(s, l.a, l.b, u, lay.axis, b, ext, s.tools[t].velocity, mu[t], dt, force[t], moved);
        }
        for (uint32_t p = lay.first_particle; p < lay.first_particle + lay.particle_count(); ++p)
          if (s.inv_mass[p] > 0 && bb.near(s.x[p])) box(p, t, bi);
      }
  }
  for (size_t t = 0; t < nt; ++t) s.tools[t].force = force[t];
  return moved.count;
}

}  // namespace sim
