#include "sim/skinning.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "sim/error.hpp"

namespace sim {

namespace {

// (u, v) within this of [0, 1]^2 counts as containing the vertex's projection; the binding then
// stores the clamped values, which moves the rest position by at most 1e-9 of an edge.
constexpr double kInsideTol = 1e-9;

struct Surface {
  Vec3 w;  // Algorithm 1 point
  Vec3 n;  // unit outward normal of the interpolating triangle (zero if it is degenerate)
};

// Algorithm 1 on quad (p0, p1, p2, p3) = (p_ij, p_i,j+1, p_i+1,j+1, p_i+1,j); u runs p0 -> p3
// (cross-layer), v runs p0 -> p1 (in-layer).
Surface algorithm1(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, double u, double v) {
  if (u + v <= 1) {
    const Vec3 a = p3 - p0, b = p1 - p0;
    return {p0 + u * a + v * b, normalized(cross(b, a))};
  }
  const Vec3 c = p1 - p2, d = p3 - p2;
  return {p2 + (1 - u) * c + (1 - v) * d, normalized(cross(d, c))};
}

Surface algorithm1(const State& s, const std::array<uint32_t, 4>& p, double u, double v) {
  return algorithm1(s.x[p[0]], s.x[p[1]], s.x[p[2]], s.x[p[3]], u, v);
}

// Least-squares coefficients (s, t) of x - o = s a + t b in the plane of (a, b).
bool plane_coords(const Vec3& x, const Vec3& o, const Vec3& a, const Vec3& b, double* s, double* t) {
  const Vec3 d = x - o;
  const double aa = dot(a, a), ab = dot(a, b), bb = dot(b, b);
  const double det = aa * bb - ab * ab;
  if (!(det > 0)) return false;
  const double ad = dot(a, d), bd = dot(b, d);
  *s = (bb * ad - ab * bd) / det;
  *t = (aa * bd - ab * ad) / det;
  return true;
}

struct Fit {
  double u = 0, v = 0, h = 0;
  double dist = 0;      // |x - w|: distance to the clamped surface point
  double err = 0;       // |x - (w + h n)|: what the binding cannot reproduce
  bool inside = false;  // the projection lies in the quad (within kInsideTol)
};

// Projects x onto the triangle of quad p that Algorithm 1 would use, clamps (u, v) to [0, 1] and
// takes h as the normal component of what is left.
Fit fit_quad(const State& s, const std::array<uint32_t, 4>& p, const Vec3& x, double v_lo = 0, double v_hi = 1,
             bool clamp_u = true) {
  const Vec3 &p0 = s.x[p[0]], &p1 = s.x[p[1]], &p2 = s.x[p[2]], &p3 = s.x[p[3]];
  Fit f;
  double a, b;
  bool have = false;
  if (plane_coords(x, p0, p3 - p0, p1 - p0, &a, &b) && a + b <= 1) {
    f.u = a;
    f.v = b;
    f.inside = a >= -kInsideTol && b >= -kInsideTol;
    have = true;
  } else if (plane_coords(x, p2, p1 - p2, p3 - p2, &a, &b)) {
    // Second triangle: x - p2 = (1 - u)(p1 - p2) + (1 - v)(p3 - p2).
    f.u = 1 - a;
    f.v = 1 - b;
    f.inside = f.u <= 1 + kInsideTol && f.v <= 1 + kInsideTol && f.u + f.v >= 1 - kInsideTol;
    have = true;
  }
  if (!have) {  // degenerate quad: bind to its first corner, never preferred
    f.u = f.v = 0;
    f.inside = false;
  }
  if (clamp_u) f.u = std::clamp(f.u, 0.0, 1.0);
  f.v = std::clamp(f.v, v_lo, v_hi);
  // h from the very triangle skin_vertex will pick for the stored (u, v).
  const Surface sf = algorithm1(p0, p1, p2, p3, f.u, f.v);
  const Vec3 r = x - sf.w;
  f.h = dot(sf.n, r);
  f.dist = have ? norm(r) : std::numeric_limits<double>::infinity();
  f.err = norm(r - f.h * sf.n);
  return f;
}

}  // namespace

SkinnedMesh bind_mesh(const TriMesh& world_mesh, const State& s, const LimbLayout& limb) {
  if (static_cast<size_t>(limb.first_quad) + limb.quad_count() > s.quads.size())
    throw InputError("", "limb layout", "quads out of range of the state");
  for (size_t i = 0; i < world_mesh.vertices.size(); ++i)
    if (!finite(world_mesh.vertices[i]))
      throw InputError("", "mesh.vertices[" + std::to_string(i) + "]", "non-finite coordinate");

  // Axial span of every alive quad of the limb (paper 3.3.1: candidates are the quads whose span
  // along the axis contains the vertex), sorted by its low end for a binary search.
  struct Span {
    double lo, hi;
    uint32_t quad;
  };
  std::vector<Span> spans;
  double longest = 0;
  for (uint32_t k = 0; k < limb.quad_count(); ++k) {
    const uint32_t q = limb.first_quad + k;
    if (!s.quads[q].alive()) continue;
    Span sp{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), q};
    for (uint32_t p : s.quads[q].p) {
      if (p >= s.x.size()) throw InputError("", "quads[" + std::to_string(q) + "]", "particle index out of range");
      const double t = dot(limb.axis, s.x[p]);
      sp.lo = std::min(sp.lo, t);
      sp.hi = std::max(sp.hi, t);
    }
    longest = std::max(longest, sp.hi - sp.lo);
    spans.push_back(sp);
  }
  if (spans.empty()) throw InputError("", "limb", "no alive particle-quad to bind the mesh to");
  std::sort(spans.begin(), spans.end(),
            [](const Span& a, const Span& b) { return a.lo != b.lo ? a.lo < b.lo : a.quad < b.quad; });
  // On a curved limb the quads' walls are tilted against the chord axis, so a vertex off its quad by h
  // projects up to |h| outside the quad's axial span: a band of a quarter layer keeps the right quad
  // among the candidates (the containment test, not the band, decides).
  const double axial_tol = std::max(1e-6 * std::max(longest, limb.layer_spacing),
                                    limb.construction == GridConstruction::MedialAxis ? 0.25 * limb.layer_spacing : 0.0);

  SkinnedMesh out;
  out.triangles = world_mesh.triangles;
  out.bindings.resize(world_mesh.vertices.size());
  for (size_t i = 0; i < world_mesh.vertices.size(); ++i) {
    const Vec3& x = world_mesh.vertices[i];
    const double t = dot(limb.axis, x);
    // Spans with lo in [t - tol - longest, t + tol] are the only ones that can contain t.
    auto first = std::lower_bound(spans.begin(), spans.end(), t - axial_tol - longest,
                                  [](const Span& sp, double value) { return sp.lo < value; });
    bool found = false;
    Fit best;
    uint32_t best_q = 0;
    for (auto it = first; it != spans.end() && it->lo <= t + axial_tol; ++it) {
      if (it->hi < t - axial_tol) continue;
      const Fit f = fit_quad(s, s.quads[it->quad].p, x);
      if (!f.inside) continue;
      const double ah = std::fabs(f.h), bh = std::fabs(best.h);
      if (!found || ah < bh || (ah == bh && it->quad < best_q)) {
        best = f;
        best_q = it->quad;
        found = true;
      }
    }
    if (!found) {
      // No quad contains the projection (beyond the end layers, or in the wedge outside a convex
      // edge when the mesh bulges past the particle circle). Take the nearest quads (distance to
      // their clamped point, within rounding of the smallest: the two quads of an edge tie), and
      // among them the one that reproduces the vertex best, then the lower index. Its h is the
      // normal part of what is left; the tangential rest cannot be represented.
      std::vector<std::pair<uint32_t, Fit>> fits;
      fits.reserve(spans.size());
      double nearest = std::numeric_limits<double>::infinity();
      for (const Span& sp : spans) {
        fits.emplace_back(sp.quad, fit_quad(s, s.quads[sp.quad].p, x));
        nearest = std::min(nearest, fits.back().second.dist);
      }
      // On a medial-axis grid the end rows are tilted against a cap: a cap vertex is represented
      // best (h along the normal, nothing tangential left) by a quad somewhat farther than the
      // nearest, so the band is wider there.
      const double band = limb.construction == GridConstruction::MedialAxis
                              ? 2 * nearest + 0.1 * limb.layer_spacing
                              : nearest * (1 + 1e-9) + 1e-15;
      double best_err = 0;
      for (const auto& [q, f] : fits) {
        if (!(f.dist <= band)) continue;
        const double err = f.err;
        if (!found || err < best_err || (err == best_err && q < best_q)) {
          best = f;
          best_q = q;
          best_err = err;
          found = true;
        }
      }
      if (!found) {  // every quad degenerate: the first one
        best = fits.front().second;
        best_q = fits.front().first;
      }
    }
    Binding& b = out.bindings[i];
    b.kind = BindKind::Quad;
    b.element = best_q;
    b.u = best.u;
    b.v = best.v;
    b.h = best.h;
  }
  return out;
}

Binding fit_to_quad(const State& s, uint32_t q, const Vec3& x, double v_lo, double v_hi) {
  const Fit f = fit_quad(s, s.quads[q].p, x, v_lo, v_hi);
  Binding b;
  b.kind = BindKind::Quad;
  b.element = q;
  b.u = f.u;
  b.v = f.v;
  b.h = f.h;
  return b;
}

Binding fit_to_quad_unclamped(const State& s, uint32_t q, const Vec3& x) {
  // Two candidates, each in the plane of one Algorithm 1 triangle and stored so that skin_vertex picks
  // that very triangle (u + v <= 1: the first, u + v > 1: the second); a point whose projection falls
  // on the other triangle's side of the diagonal (a folded quad) is put on the diagonal. The one that
  // reproduces x best wins (ties: the first).
  const std::array<uint32_t, 4>& p = s.quads[q].p;
  const Vec3 &p0 = s.x[p[0]], &p1 = s.x[p[1]], &p2 = s.x[p[2]], &p3 = s.x[p[3]];
  Binding best;
  best.kind = BindKind::Quad;
  best.element = q;
  double best_err = std::numeric_limits<double>::infinity();
  auto consider = [&](double u, double v) {
    const Surface sf = algorithm1(p0, p1, p2, p3, u, v);
    const Vec3 r = x - sf.w;
    const double h = dot(sf.n, r);
    const double err = norm(r - h * sf.n);
    if (err < best_err) {
      best_err = err;
      best.u = u;
      best.v = v;
      best.h = h;
    }
  };
  double a, b;
  if (plane_coords(x, p0, p3 - p0, p1 - p0, &a, &b)) {
    if (a + b > 1) {
      const double d = 0.5 * (a + b - 1);
      a -= d;
      b = 1 - a;
    }
    consider(a, b);
  }
  if (plane_coords(x, p2, p1 - p2, p3 - p2, &a, &b) && (1 - a) + (1 - b) > 1) consider(1 - a, 1 - b);
  if (!(best_err < std::numeric_limits<double>::infinity())) return fit_to_quad(s, q, x);  // degenerate quad
  return best;
}

Vec3 skin_vertex(const State& s, const Binding& b) {
  if (b.kind == BindKind::CubeEnd) {
    // Paper 4.2.2: the split end is the average of the two partially-split quads' end points.
    const Cube& c = s.cubes[b.element];
    const Vec3 a = algorithm1(s.x[c.p[0]], s.x[c.p[1]], s.x[c.p[2]], s.x[c.p[3]], b.u, b.v).w;
    const Vec3 d = algorithm1(s.x[c.p[4]], s.x[c.p[5]], s.x[c.p[6]], s.x[c.p[7]], b.u, b.v).w;
    return 0.5 * (a + d);
  }
  const Surface sf = algorithm1(s, s.quads[b.element].p, b.u, b.v);
  return sf.w + b.h * sf.n;
}

void skin(const State& s, const SkinnedMesh& m, std::vector<Vec3>& out) {
  out.resize(m.bindings.size());
  for (size_t i = 0; i < m.bindings.size(); ++i) out[i] = skin_vertex(s, m.bindings[i]);
}

}  // namespace sim
