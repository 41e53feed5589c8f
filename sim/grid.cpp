#include "sim/grid.hpp"

#include <atomic>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "sim/detmath.hpp"
#include "sim/error.hpp"
#include "sim/medial_axis.hpp"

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

namespace {
std::atomic<uint64_t> g_build_limb_calls{0};
}  // namespace

uint64_t build_limb_calls() { return g_build_limb_calls.load(std::memory_order_relaxed); }

LimbLayout build_limb(const LimbSpec& spec, const TriMesh& local_mesh, uint16_t limb_index, State& s) {
  g_build_limb_calls.fetch_add(1, std::memory_order_relaxed);
  if (spec.layers < 2) throw InputError("", "limbs[" + spec.name + "].grid.layers", "need at least 2 layers");
  if (spec.per_layer < 3)
    throw InputError("", "limbs[" + spec.name + "].grid.particles_per_layer", "need at least 3 particles per layer");
  if (spec.rings < 1) throw InputError("", "limbs[" + spec.name + "].grid.rings", "need at least 1 ring");
  if (local_mesh.vertices.empty()) throw InputError("", "limbs[" + spec.name + "].mesh", "mesh has no vertices");

  const int L = spec.layers, C = spec.per_layer, K = spec.rings;
  LimbLayout lay;
  lay.first_particle = static_cast<uint32_t>(s.x.size());
  lay.layers = L;
  lay.per_layer = C;
  lay.rings = K;
  lay.construction = spec.construction;
  std::vector<double> sn(C), cs(C);
  for (int j = 0; j < C; ++j) det::sincos_turn(j, C, &sn[j], &cs[j]);
  // Particle positions in the limb's own frame, layer by layer, and the per-layer frames.
  std::vector<Vec3> local(static_cast<size_t>(L) * C);
  std::vector<Vec3> centre(L), tangent(L), bottom(L);
  if (spec.construction == GridConstruction::Straight) {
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
    const double dz = (hi.z - lo.z) / (L - 1);
    lay.radius = r;
    lay.layer_spacing = dz;
    // Particles p(i, j): centre o_i on the axis, j = 0 at the bottom, counter-clockwise about +z.
    for (int i = 0; i < L; ++i) {
      centre[i] = Vec3{cx, cy, lo.z + dz * i};
      tangent[i] = Vec3{0, 0, 1};
      bottom[i] = Vec3{0, -1, 0};
      for (int j = 0; j < C; ++j) local[static_cast<size_t>(i) * C + j] = Vec3{cx + r * sn[j], cy - r * cs[j], lo.z + dz * i};
    }
  } else {
    const std::string field = "limbs[" + spec.name + "].mesh";
    const Centreline cl = fit_centreline(local_mesh, L, field);
    const std::vector<Vec3> nrm = rotation_minimising_normals(cl, Vec3{0, -1, 0});
    lay.layer_spacing = cl.length / (L - 1);
    // End layers lie in the plane of an open end's rim or of a cap: their rays start a hair inside.
    const double eps = 1e-3 * lay.layer_spacing;
    double rmax = 0;
    std::vector<double> rho(C);
    double prev_mean = -1;
    for (int i = 0; i < L; ++i) {
      centre[i] = cl.centre[i];
      tangent[i] = cl.tangent[i];
      bottom[i] = nrm[i];
      const Vec3 side = cross(tangent[i], bottom[i]);
      const Vec3 o = centre[i] + tangent[i] * (i == 0 ? eps : i == L - 1 ? -eps : 0.0);
      double sum = 0;
      int hits = 0;
      std::vector<Vec3> hit(C);
      for (int j = 0; j < C; ++j) {
        const Vec3 d = bottom[i] * cs[j] + side * sn[j];
        rho[j] = ray_cast(local_mesh, o, d);
        hit[j] = centre[i] + d * rho[j];  // in the layer plane (o is at most eps off it)
        // A ray that leaves through an open end (the end layer's plane and the rim are not quite
        // parallel) is cast again from a little further in, and its hit brought back into the layer
        // plane along the tangent (the wall runs along the tangent there).
        for (int k = 1; rho[j] <= 0 && k <= 10; ++k)
          for (double sg : {1.0, -1.0}) {
            if ((i == 0 && sg < 0) || (i == L - 1 && sg > 0) || rho[j] > 0) continue;
            const Vec3 o2 = o + tangent[i] * (sg * 0.05 * k * lay.layer_spacing);
            rho[j] = ray_cast(local_mesh, o2, d);
            if (rho[j] > 0) hit[j] = centre[i] + d * rho[j];
          }
        if (rho[j] > 0) {
          sum += rho[j];
          ++hits;
        }
      }
      if (hits == 0 && prev_mean < 0)
        throw InputError("", field, "medial-axis construction: no ray from layer " + std::to_string(i) +
                                        "'s centre meets the mesh; use \"construction\": \"straight\"");
      // A ray that misses (a hole in the mesh) takes its layer's mean distance.
      const double mean = hits > 0 ? sum / hits : prev_mean;
      prev_mean = mean;
      for (int j = 0; j < C; ++j) {
        const double r = rho[j] > 0 ? rho[j] : mean;
        rmax = std::max(rmax, r);
        local[static_cast<size_t>(i) * C + j] = rho[j] > 0 ? hit[j] : centre[i] + (bottom[i] * cs[j] + side * sn[j]) * r;
      }
    }
    lay.radius = rmax;
  }

  // World frame: per layer, then the chord frame.
  for (int i = 0; i < L; ++i) {
    lay.layer_centre.push_back(spec.position + rotate(spec.orientation, centre[i]));
    lay.layer_tangent.push_back(rotate(spec.orientation, tangent[i]));
    lay.layer_bottom.push_back(rotate(spec.orientation, bottom[i]));
    lay.layer_side.push_back(cross(lay.layer_tangent[i], lay.layer_bottom[i]));
  }
  lay.origin = lay.layer_centre[0];
  if (spec.construction == GridConstruction::Straight) {
    lay.axis = rotate(spec.orientation, Vec3{0, 0, 1});
    lay.bottom = rotate(spec.orientation, Vec3{0, -1, 0});
  } else {
    lay.axis = normalized(lay.layer_centre[L - 1] - lay.layer_centre[0]);
    Vec3 b = lay.layer_bottom[0] - lay.axis * dot(lay.layer_bottom[0], lay.axis);
    lay.bottom = norm(b) > 1e-9 ? normalized(b) : lay.layer_bottom[0];
  }
  lay.side = cross(lay.axis, lay.bottom);

  const double m = spec.mass / (L * C);
  std::vector<bool> pinned(L, false);
  for (int i : spec.pinned_layers)
    if (i >= 0 && i < L) pinned[i] = true;
  for (int i = 0; i < L; ++i) {
    for (int j = 0; j < C; ++j) {
      s.x.push_back(spec.position + rotate(spec.orientation, local[static_cast<size_t>(i) * C + j]));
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
  s.warm_dv_prev.resize(s.x.size());
  return lay;
}

GridFit grid_fit(const State& s, const LimbLayout& lay, const TriMesh& world_mesh) {
  GridFit f;
  double sum2 = 0;
  for (uint32_t k = 0; k < lay.particle_count(); ++k) {
    const double d = distance_to_mesh(world_mesh, s.x[lay.first_particle + k]);
    f.max_mm = std::max(f.max_mm, 1e3 * d);
    sum2 += 1e6 * d * d;
  }
  f.rms_mm = lay.particle_count() > 0 ? std::sqrt(sum2 / lay.particle_count()) : 0.0;
  return f;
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
