#include "sim/medial_axis.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>

#include "sim/error.hpp"

namespace sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Vec3 perp(const Vec3& v, const Vec3& u) { return v - u * dot(v, u); }

// Point of the polyline at arc length s (clamped), with cumulative lengths acc.
Vec3 at_length(const std::vector<Vec3>& p, const std::vector<double>& acc, double s) {
  if (s <= 0) return p.front();
  if (s >= acc.back()) return p.back();
  const size_t k = static_cast<size_t>(std::upper_bound(acc.begin(), acc.end(), s) - acc.begin());  // acc[k-1] <= s < acc[k]
  const double seg = acc[k] - acc[k - 1];
  const double w = seg > 0 ? (s - acc[k - 1]) / seg : 0.0;
  return p[k - 1] + (p[k] - p[k - 1]) * w;
}

// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double den = va + vb + vc;
  if (!(den != 0)) return a;
  return a + ab * (vb / den) + ac * (vc / den);
}

}  // namespace

Section cut_section(const TriMesh& m, const Vec3& p, const Vec3& n, double reach) {
  Section s;
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  Vec3 weighted;
  const double reach2 = reach * reach;
  double far2 = 0;
  std::vector<Vec3> points;
  for (const Tri& f : m.triangles) {
    double d[3];
    bool above[3];
    for (int k = 0; k < 3; ++k) {
      d[k] = dot(m.vertices[f[k]] - p, n);
      above[k] = d[k] >= 0;
    }
    if (above[0] == above[1] && above[1] == above[2]) continue;
    Vec3 q[2];
    std::pair<uint32_t, uint32_t> e[2];
    int nq = 0;
    for (int k = 0; k < 3 && nq < 2; ++k) {
      const int l = (k + 1) % 3;
      if (above[k] == above[l]) continue;
      const Vec3 &a = m.vertices[f[k]], &b = m.vertices[f[l]];
      q[nq] = a + (b - a) * (d[k] / (d[k] - d[l]));
      e[nq] = {std::min(f[k], f[l]), std::max(f[k], f[l])};
      ++nq;
    }
    if (nq != 2) continue;
    if (dot(q[0] - p, q[0] - p) > reach2 || dot(q[1] - p, q[1] - p) > reach2) continue;
    const double len = norm(q[1] - q[0]);
    weighted += (q[0] + q[1]) * (0.5 * len);
    s.perimeter += len;
    edges.push_back(e[0]);
    edges.push_back(e[1]);
    points.push_back(q[0]);
  }
  if (edges.empty() || !(s.perimeter > 0)) return s;
  std::sort(edges.begin(), edges.end());
  bool closed = edges.size() % 2 == 0;
  for (size_t k = 0; closed && k < edges.size(); k += 2)
    closed = edges[k] == edges[k + 1] && (k + 2 >= edges.size() || edges[k + 2] != edges[k]);
  s.complete = closed;
  s.centroid = weighted / s.perimeter;
  for (const Vec3& q : points) far2 = std::max(far2, dot(q - s.centroid, q - s.centroid));
  s.reach = std::sqrt(far2);
  return s;
}

namespace {

// Section centroids from c0 along direction t0, one every h, each plane normal to the direction of
// the last step, until a section no longer closes; then the mesh's extent along the last direction.
std::vector<Vec3> march(const TriMesh& m, Vec3 c, Vec3 t, double R, double h, int max_steps) {
  std::vector<Vec3> out;
  for (int k = 0; k < max_steps; ++k) {
    const Vec3 q = c + t * h;
    const Section s = cut_section(m, q, t, 1.5 * R + h);
    if (!s.complete) break;
    const Vec3 step = s.centroid - c;
    const double sl = norm(step);
    if (!(sl > 0.25 * h)) break;
    const Vec3 tn = step / sl;
    if (dot(tn, t) < 0.7) break;  // a kink: not a tube any more
    c = s.centroid;
    t = tn;
    R = s.reach;
    out.push_back(c);
  }
  // The end: the mesh's extent along the last direction (an open end's rim, or a cap), so the end
  // layer's plane does not cut through the rim.
  double e = 0;
  const double lim2 = (1.5 * R) * (1.5 * R);
  for (const Vec3& v : m.vertices) {
    const Vec3 d = v - c;
    const double a = dot(d, t);
    if (!(a > 0)) continue;
    const Vec3 pp = d - t * a;
    if (dot(pp, pp) > lim2) continue;
    e = std::max(e, a);
  }
  if (e > 1e-9 * h) out.push_back(c + t * e);
  return out;
}

}  // namespace

Centreline fit_centreline(const TriMesh& m, int points, const std::string& field) {
  if (points < 2) throw InputError("", field, "need at least 2 layers");
  double lo = kInf, hi = -kInf;
  for (const Vec3& v : m.vertices) {
    lo = std::min(lo, v.z);
    hi = std::max(hi, v.z);
  }
  if (!(hi > lo)) throw InputError("", field, "the mesh has no extent along its z axis");
  const double len = hi - lo;
  const double h = len / (4.0 * (points - 1));
  const Vec3 Z{0, 0, 1};
  const double zm = 0.5 * (lo + hi);
  const Section s0 = cut_section(m, Vec3{0, 0, zm}, Z, kInf);
  if (!s0.complete)
    throw InputError("", field,
                     "medial-axis construction: the mesh has no closed cross-section across z at mid-length "
                     "(not a tube along its z axis); use \"construction\": \"straight\"");
  Vec3 c0 = s0.centroid, t0 = Z;
  double R = s0.reach;
  {
    const Section a = cut_section(m, c0 - Z * h, Z, 1.5 * R + h), b = cut_section(m, c0 + Z * h, Z, 1.5 * R + h);
    if (a.complete && b.complete && norm(b.centroid - a.centroid) > 0) t0 = normalized(b.centroid - a.centroid);
    const Section r = cut_section(m, c0, t0, 1.5 * R + h);
    if (r.complete) {
      c0 = r.centroid;
      R = r.reach;
    }
  }
  const int max_steps = 16 * points + 64;
  const std::vector<Vec3> fwd = march(m, c0, t0, R, h, max_steps);
  const std::vector<Vec3> bwd = march(m, c0, -t0, R, h, max_steps);
  std::vector<Vec3> p(bwd.rbegin(), bwd.rend());
  p.push_back(c0);
  p.insert(p.end(), fwd.begin(), fwd.end());
  // Smoothing of the interior points ([1 2 1] / 4, twice; the end points stay at the mesh's ends).
  for (int pass = 0; pass < 2 && p.size() >= 3; ++pass) {
    std::vector<Vec3> q = p;
    for (size_t k = 1; k + 1 < p.size(); ++k) q[k] = (p[k - 1] + p[k] * 2.0 + p[k + 1]) * 0.25;
    p.swap(q);
  }
  std::vector<double> acc(p.size(), 0.0);
  for (size_t k = 1; k < p.size(); ++k) acc[k] = acc[k - 1] + norm(p[k] - p[k - 1]);
  Centreline c;
  c.length = acc.back();
  if (!(c.length > 0)) throw InputError("", field, "medial-axis construction: the centreline has no length");
  // Derivative at an end of the parabola through the three points nearest it (second order, so
  // the end layer's plane follows a bent limb's rim instead of the last chord).
  auto end_tangent = [&](size_t a, size_t b, size_t c2) {
    const double a0 = acc[a], a1 = acc[b], a2 = acc[c2];
    const Vec3 d = p[a] * ((2 * a0 - a1 - a2) / ((a0 - a1) * (a0 - a2))) + p[b] * ((a0 - a2) / ((a1 - a0) * (a1 - a2))) +
                   p[c2] * ((a0 - a1) / ((a2 - a0) * (a2 - a1)));
    return d;
  };
  const size_t np = p.size();
  for (int i = 0; i < points; ++i) {
    const double si = i == points - 1 ? c.length : c.length * i / (points - 1);
    c.centre.push_back(i == 0 ? p.front() : i == points - 1 ? p.back() : at_length(p, acc, si));
    Vec3 d = at_length(p, acc, std::min(c.length, si + h)) - at_length(p, acc, std::max(0.0, si - h));
    if (np >= 3 && i == 0) d = end_tangent(0, 1, 2);
    if (np >= 3 && i == points - 1) d = end_tangent(np - 1, np - 2, np - 3);  // d/ds: still towards the far end
    c.tangent.push_back(norm(d) > 0 ? normalized(d) : t0);
  }
  return c;
}

std::vector<Vec3> rotation_minimising_normals(const Centreline& c, const Vec3& ref) {
  const size_t n = c.centre.size();
  std::vector<Vec3> r(n);
  Vec3 r0 = perp(ref, c.tangent[0]);
  if (!(norm(r0) > 1e-9)) r0 = perp(Vec3{1, 0, 0}, c.tangent[0]);
  r[0] = normalized(r0);
  for (size_t i = 0; i + 1 < n; ++i) {
    const Vec3 v1 = c.centre[i + 1] - c.centre[i];
    const double c1 = dot(v1, v1);
    Vec3 rl = r[i], tl = c.tangent[i];
    if (c1 > 0) {
      rl = r[i] - v1 * (2.0 / c1 * dot(v1, r[i]));
      tl = c.tangent[i] - v1 * (2.0 / c1 * dot(v1, c.tangent[i]));
    }
    const Vec3 v2 = c.tangent[i + 1] - tl;
    const double c2 = dot(v2, v2);
    Vec3 next = c2 > 0 ? rl - v2 * (2.0 / c2 * dot(v2, rl)) : rl;
    next = perp(next, c.tangent[i + 1]);  // remove rounding drift
    r[i + 1] = normalized(next);
  }
  return r;
}

double ray_cast(const TriMesh& m, const Vec3& o, const Vec3& d) {
  double best = -1;
  for (const Tri& f : m.triangles) {
    const Vec3 &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
    const Vec3 e1 = b - a, e2 = c - a;
    const Vec3 pv = cross(d, e2);
    const double det = dot(e1, pv);
    if (det == 0) continue;
    const double inv = 1.0 / det;
    const Vec3 tv = o - a;
    const double u = dot(tv, pv) * inv;
    // A little slack on the barycentric tests, so that a ray through a shared edge or vertex does
    // not slip between the triangles (it then hits the same wall twice, at the same distance).
    constexpr double kSlack = 1e-9;
    if (u < -kSlack || u > 1 + kSlack) continue;
    const Vec3 qv = cross(tv, e1);
    const double v = dot(d, qv) * inv;
    if (v < -kSlack || u + v > 1 + kSlack) continue;
    const double t = dot(e2, qv) * inv;
    if (t > 0 && (best < 0 || t < best)) best = t;
  }
  return best;
}

double distance_to_mesh(const TriMesh& m, const Vec3& p) {
  double best = kInf;
  for (const Tri& f : m.triangles) {
    const Vec3 q = closest_on_triangle(p, m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]);
    best = std::min(best, dot(q - p, q - p));
  }
  return std::sqrt(best);
}

}  // namespace sim
