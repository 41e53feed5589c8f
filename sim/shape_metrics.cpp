#include "sim/shape_metrics.hpp"

#include <algorithm>
#include <cmath>

#include "sim/detmath.hpp"

namespace sim {

std::vector<LayerShape> layer_shapes(const State& s, const LimbLayout& lay) {
  std::vector<LayerShape> out(lay.layers);
  // Horizontal direction across the limb: the limb axis (layer 0 -> last layer, now) turned 90 deg.
  for (int i = 0; i < lay.layers; ++i) {
    Vec3 c;
    for (int j = 0; j < lay.per_layer; ++j) c += s.x[lay.particle(i, j)];
    c = c / lay.per_layer;
    const int i2 = i + 1 < lay.layers ? i + 1 : i, i1 = i + 1 < lay.layers ? i : i - 1;
    Vec3 c1, c2;
    for (int j = 0; j < lay.per_layer; ++j) {
      c1 += s.x[lay.particle(i1, j)];
      c2 += s.x[lay.particle(i2, j)];
    }
    Vec3 ax = c2 - c1;
    ax.z = 0;
    Vec3 across = normalized(Vec3{-ax.y, ax.x, 0});
    if (norm2(across) == 0) across = {0, 1, 0};
    Vec3 va;
    double zlo = 1e300, zhi = -1e300, wlo = 1e300, whi = -1e300;
    for (int j = 0; j < lay.per_layer; ++j) {
      const Vec3 a = s.x[lay.particle(i, j)] - c, b = s.x[lay.particle(i, j + 1)] - c;
      va += cross(a, b);
      zlo = std::min(zlo, a.z);
      zhi = std::max(zhi, a.z);
      const double w = dot(a, across);
      wlo = std::min(wlo, w);
      whi = std::max(whi, w);
    }
    out[i].area = 0.5 * norm(va);
    out[i].height = zhi - zlo;
    out[i].width = whi - wlo;
  }
  return out;
}

QuadShape quad_shape(const State& s, const std::vector<LimbLayout>& limbs) {
  QuadShape r;
  double min_cos_angle = -1;  // cos of the smallest angle is the largest cos
  for (const LimbLayout& lay : limbs)
    for (int i = 0; i + 1 < lay.layers; ++i) {
      Vec3 c;
      for (int j = 0; j < lay.per_layer; ++j) c += s.x[lay.particle(i, j)] + s.x[lay.particle(i + 1, j)];
      c = c / (2.0 * lay.per_layer);
      for (int j = 0; j < lay.per_layer; ++j) {
        const Quad& q = s.quads[lay.quad(i, j)];
        if (!q.alive() || (q.flags & kQuadPartiallySplit)) continue;
        ++r.quads;
        for (int k = 0; k < 4; ++k) {
          const Vec3 a = s.x[q.p[(k + 1) & 3]] - s.x[q.p[k]], b = s.x[q.p[(k + 3) & 3]] - s.x[q.p[k]];
          const double la = norm(a), lb = norm(b);
          if (la > 0 && lb > 0) min_cos_angle = std::max(min_cos_angle, dot(a, b) / (la * lb));
        }
        const Vec3 qc = (s.x[q.p[0]] + s.x[q.p[1]] + s.x[q.p[2]] + s.x[q.p[3]]) * 0.25;
        const Vec3 n = cross(s.x[q.p[2]] - s.x[q.p[0]], s.x[q.p[3]] - s.x[q.p[1]]);
        if (dot(n, qc - c) < 0) ++r.inverted;
      }
    }
  r.min_corner_deg = det::rad2deg(det::acos(std::clamp(min_cos_angle, -1.0, 1.0)));
  return r;
}

}  // namespace sim
