#include "sim/grid.hpp"

#include <algorithm>
#include <limits>

#include "sim/detmath.hpp"
#include "sim/error.hpp"

namespace sim {

namespace {
// In-layer ring r links: every particle j owns (j, j + r mod C). When 2r == C the chord j -> j + r
// and j + r -> j are the same link, so only j < r own it; when 2r > C the ring is ring C - r again.
int in_layer_links_per_layer(int C, int r) {
  if (2 * r < C) return C;
  if (2 * r == C) return C / 2;
  return 0;
}
}  // namespace

uint32_t expected_in_layer_links(int L, int C, int K) {
  uint32_t n = 0;
  for (int r = 1; r <= K; ++r) n += static_cast<uint32_t>(L * in_layer_links_per_layer(C, r));
  return n;
}

uint32_t expected_cross_layer_links(int L, int C, int K) {
  uint32_t n = 0;
  for (int r = 1; r <= K; ++r) n += static_cast<uint32_t>(C * std::max(0, L - r));
  return n;
}

LimbLayout build_limb(const LimbSpec& spec, const TriMesh& local_mesh, uint16_t limb_index, State& s) {
  if (spec.layers < 2) throw InputError("", "limbs[" + spec.name + "].grid.layers", "need at least 2 layers");
  if (spec.per_layer < 3)
    throw InputError("", "limbs[" + spec.name + "].grid.particles_per_layer", "need at least 3 particles per layer");
  if (spec.rings < 1) throw InputError("", "limbs[" + spec.name + "].grid.rings", "need at least 1 ring");
  if (local_mesh.vertices.empty()) throw InputError("", "limbs[" + spec.name + "].mesh", "mesh has no vertices");

  // Axis-aligned bounding box of the mesh in its own frame (the limb axis is local z; paper 3.2.1).
  Vec3 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity()};
  Vec3 hi = -lo;
  for (const Vec3& p : local_mesh.vertices)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  const double W = hi.x - lo.x, H = hi.y - lo.y;
  const double r = std::max(W / 2, H / 2);
  const double cx = 0.5 * (lo.x + hi.x), cy = 0.5 * (lo.y + hi.y);
  const int L = spec.layers, C = spec.per_layer, K = spec.rings;
  const double dz = (hi.z - lo.z) / (L - 1);

  LimbLayout lay;
  lay.first_particle = static_cast<uint32_t>(s.x.size());
  lay.layers = L;
  lay.per_layer = C;
  lay.rings = K;
  lay.radius = r;
  lay.layer_spacing = dz;
  lay.origin = spec.position + rotate(spec.orientation, Vec3{cx, cy, lo.z});
  lay.axis = rotate(spec.orientation, Vec3{0, 0, 1});
  lay.bottom = rotate(spec.orientation, Vec3{0, -1, 0});
  lay.side = cross(lay.axis, lay.bottom);

  // Particles p(i, j): centre o_i on the axis, j = 0 at the bottom, counter-clockwise about +z.
  const double m = spec.mass / (L * C);
  std::vector<bool> pinned(L, false);
  for (int i : spec.pinned_layers)
    if (i >= 0 && i < L) pinned[i] = true;
  std::vector<double> sn(C), cs(C);
  for (int j = 0; j < C; ++j) det::sincos_turn(j, C, &sn[j], &cs[j]);
  for (int i = 0; i < L; ++i) {
    for (int j = 0; j < C; ++j) {
      const Vec3 local{cx + r * sn[j], cy - r * cs[j], lo.z + dz * i};
      s.x.push_back(spec.position + rotate(spec.orientation, local));
      s.v.push_back({});
      s.mass.push_back(m);
      s.inv_mass.push_back(pinned[i] ? 0.0 : 1.0 / m);
    }
  }

  // Links, each owned by its smaller-index particle, in particle order; per particle: in-layer
  // rings 1..K, then cross-layer rings 1..K.
  lay.first_link = static_cast<uint32_t>(s.links.size());
  auto add = [&](uint32_t a, uint32_t b, int ring, LinkKind kind) {
    Link l;
    l.a = a;
    l.b = b;
    l.rest = norm(s.x[b] - s.x[a]);
    const SpringMaterial& mat = ring == 1 ? spec.stretch : spec.bend;
    l.stiffness = mat.stiffness;
    l.damping = mat.damping;
    l.ring = static_cast<uint16_t>(ring);
    l.kind = kind;
    s.links.push_back(l);
  };
  for (int i = 0; i < L; ++i)
    for (int j = 0; j < C; ++j) {
      for (int rr = 1; rr <= K; ++rr) {
        if (2 * rr > C || (2 * rr == C && j >= rr)) continue;
        add(lay.particle(i, j), lay.particle(i, j + rr), rr, LinkKind::InLayer);
      }
      for (int rr = 1; rr <= K; ++rr)
        if (i + rr < L) add(lay.particle(i, j), lay.particle(i + rr, j), rr, LinkKind::CrossLayer);
    }
  lay.link_count = static_cast<uint32_t>(s.links.size()) - lay.first_link;

  // Particle-quads Q(i, j) = (p_ij, p_i,j+1, p_i+1,j+1, p_i+1,j).
  lay.first_quad = static_cast<uint32_t>(s.quads.size());
  for (int i = 0; i + 1 < L; ++i)
    for (int j = 0; j < C; ++j) {
      Quad q;
      q.p = {lay.particle(i, j), lay.particle(i, j + 1), lay.particle(i + 1, j + 1), lay.particle(i + 1, j)};
      q.limb = limb_index;
      s.quads.push_back(q);
    }
  s.warm_dv.resize(s.x.size());
  return lay;
}

std::vector<std::vector<uint32_t>> particle_quads(const State& s) {
  std::vector<std::vector<uint32_t>> out(s.x.size());
  for (uint32_t q = 0; q < s.quads.size(); ++q) {
    if (!s.quads[q].alive()) continue;
    for (uint32_t p : s.quads[q].p) out[p].push_back(q);
  }
  return out;
}

Vec3 quad_normal(const State& s, const Quad& q) {
  return cross(s.x[q.p[1]] - s.x[q.p[0]], s.x[q.p[3]] - s.x[q.p[0]]);
}

}  // namespace sim
