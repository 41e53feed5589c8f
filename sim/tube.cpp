#include "sim/tube.hpp"

#include <cmath>
#include <string>

#include "sim/detmath.hpp"
#include "sim/error.hpp"
#include "sim/rng.hpp"

namespace sim {

namespace {

// RNG streams: one per kind of jitter, so changing one kind leaves the others' draws alone.
constexpr uint64_t kStreamRingZ = 1;
constexpr uint64_t kStreamRingAngle = 2;
constexpr uint64_t kStreamNoise = 3;

// Uniform in the open interval (-1, 1): the +0.5 keeps both ends out, so jittered rings stay
// strictly ordered even at irregularity 1.
double open_symmetric(const CounterRng& r, uint64_t counter) {
  const double u = (static_cast<double>(r.at(counter) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  return 2.0 * u - 1.0;
}
double unit(const CounterRng& r, uint64_t counter) {
  return static_cast<double>(r.at(counter) >> 11) * (1.0 / 9007199254740992.0);
}

// Smooth relative radial noise: a few low-order waves around and along the tube, normalised so
// that |f| <= 1 everywhere.
struct RadialNoise {
  static constexpr int kModes = 6;
  int around[kModes];
  double along[kModes], amp[kModes], phase[kModes];
  double amp_sum = 0;

  explicit RadialNoise(uint64_t seed) {
    const CounterRng r(seed, kStreamNoise);
    for (int k = 0; k < kModes; ++k) {
      around[k] = 1 + k % 3;                           // 1, 2, 3 lobes around
      along[k] = 0.5 + 2.5 * unit(r, 3 * k);           // 0.5 .. 3 waves along the length
      amp[k] = 0.5 + 0.5 * unit(r, 3 * k + 1);
      phase[k] = 2.0 * det::kPi * unit(r, 3 * k + 2);
      amp_sum += amp[k];
    }
  }
  // angle in radians, s = z / length in [0, 1].
  double operator()(double angle, double s) const {
    double f = 0;
    for (int k = 0; k < kModes; ++k) f += amp[k] * det::cos(around[k] * angle + 2.0 * det::kPi * along[k] * s + phase[k]);
    return f / amp_sum;
  }
};

// The tube's axis at height z: its point and the ring's in-plane directions (+x and +y when straight).
struct Axis {
  Vec3 c, n, b;  // point, ring angle 0 direction, ring angle 90 degrees direction (tangent x n)
};
Axis axis_at(const TubeParams& p, double z) {
  if (p.bend == TubeParams::Bend::None) return {Vec3{0, 0, z}, Vec3{1, 0, 0}, Vec3{0, 1, 0}};
  const double d = p.bend_offset, L = p.length;
  double x = 0, dxdz = 0;
  if (p.bend == TubeParams::Bend::Arc) {
    // Circle through (0, 0) and (0, L) with its highest point at (|d|, L / 2).
    const double ad = std::fabs(d), sg = d < 0 ? -1.0 : 1.0;
    const double R = (0.25 * L * L + ad * ad) / (2 * ad);
    const double u = z - 0.5 * L, w = std::sqrt(std::max(0.0, R * R - u * u));
    x = sg * (ad - R + w);
    dxdz = w > 0 ? -sg * u / w : 0.0;
  } else {
    double sn, cs;
    det::sincos(det::kPi * z / L, &sn, &cs);
    x = 0.5 * d * (1 - cs);
    dxdz = 0.5 * d * det::kPi / L * sn;
  }
  double sp = 0, cp = 1;
  if (p.bend_direction_deg != 0) det::sincos(det::deg2rad(p.bend_direction_deg), &sp, &cp);
  const Vec3 t = normalized(Vec3{dxdz * cp, dxdz * sp, 1});
  // Ring angle 0 along local x made normal to the tangent (so an ellipse's major axis stays along x).
  const Vec3 n = normalized(Vec3{1, 0, 0} - t * t.x);
  return {Vec3{x * cp, x * sp, z}, n, cross(t, n)};
}

void check(bool ok, const char* field, const std::string& what) {
  if (!ok) throw InputError("", std::string("tube.") + field, what);
}

}  // namespace

TriMesh make_tube(const TubeParams& p) {
  check(std::isfinite(p.length) && p.length > 0, "length", "expected a positive length");
  check(std::isfinite(p.diameter) && p.diameter > 0, "diameter", "expected a positive diameter");
  check(p.segments_around >= 3, "segments_around", "expected at least 3 vertices per ring");
  check(p.segments_along >= 1, "segments_along", "expected at least 1 segment along");
  check(p.segments_around <= 1 << 15 && p.segments_along <= 1 << 15, "segments",
        "expected at most 32768 segments each way");
  check(std::isfinite(p.irregularity) && p.irregularity >= 0 && p.irregularity <= 1, "irregularity",
        "expected a value in [0, 1]");
  check(std::isfinite(p.radius_noise) && p.radius_noise >= 0 && p.radius_noise < 0.5, "radius_noise",
        "expected a value in [0, 0.5)");

  check(!(p.capped && p.capped_far), "capped_far", "capped already closes both ends");
  check(std::isfinite(p.bend_offset) && std::fabs(p.bend_offset) <= p.length, "bend_offset",
        "expected an offset no larger than the length");
  check(p.bend == TubeParams::Bend::None || p.bend_offset != 0, "bend_offset", "a bent tube needs a non-zero offset");
  check(std::isfinite(p.bend_direction_deg) && std::fabs(p.bend_direction_deg) <= 360, "bend_direction_deg",
        "expected degrees in [-360, 360]");
  check(std::isfinite(p.aspect) && p.aspect > 0.1 && p.aspect <= 1, "aspect", "expected a value in (0.1, 1]");
  check(p.lobes >= 2 && p.lobes <= 12, "lobes", "expected 2 to 12 lobes");
  check(std::isfinite(p.lobe_depth) && p.lobe_depth >= 0 && p.lobe_depth <= 0.3, "lobe_depth",
        "expected a value in [0, 0.3]");

  const int n = p.segments_around, m = p.segments_along;
  const double r0 = 0.5 * p.diameter;
  const CounterRng rz(p.seed, kStreamRingZ), ra(p.seed, kStreamRingAngle);
  const RadialNoise noise(p.seed);

  TriMesh t;
  t.vertices.reserve(static_cast<size_t>(n) * (m + 1) + 2);
  for (int i = 0; i <= m; ++i) {
    // Ring i: z jittered by up to half a cell (end rings fixed), angle offset by up to half a cell.
    // Neighbouring jitters differ by less than 2 half-cells, so z stays strictly increasing.
    double zi = p.length;
    if (i < m) zi = i == 0 ? 0.0 : p.length * (i + 0.5 * p.irregularity * open_symmetric(rz, i)) / m;
    const double offset = 0.5 * p.irregularity * open_symmetric(ra, i);
    const double s = zi / p.length;
    const Axis ax = axis_at(p, zi);
    for (int k = 0; k < n; ++k) {
      const double angle = (k + offset) * (2.0 * det::kPi / n);
      double sn, cs;
      det::sincos(angle, &sn, &cs);
      double r = p.radius_noise > 0 ? r0 * (1.0 + p.radius_noise * noise(angle, s)) : r0;
      double ca = cs, sa = sn;
      if (p.section == TubeParams::Section::Ellipse) {
        sa = p.aspect * sn;
      } else if (p.section == TubeParams::Section::Lobed) {
        double ls, lc;
        det::sincos(p.lobes * angle, &ls, &lc);
        r *= 1.0 + p.lobe_depth * lc;
      }
      if (p.bend == TubeParams::Bend::None)
        t.vertices.push_back({r * ca, r * sa, zi});
      else
        t.vertices.push_back(ax.c + ax.n * (r * ca) + ax.b * (r * sa));
    }
  }

  // Cell (i, k): a = (i, k), b = (i, k+1), c = (i+1, k+1), d = (i+1, k). Angles grow
  // counter-clockwise about +z, so (a, b, c) and (a, c, d) face outward.
  auto id = [n](int i, int k) { return static_cast<uint32_t>(i * n + (k % n)); };
  t.triangles.reserve(static_cast<size_t>(2) * n * m + (p.capped ? 2 * n : 0));
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < n; ++k) {
      const uint32_t a = id(i, k), b = id(i, k + 1), c = id(i + 1, k + 1), d = id(i + 1, k);
      t.triangles.push_back({a, b, c});
      t.triangles.push_back({a, c, d});
    }

  if (p.capped) {
    // Fans around a centre vertex on the axis: the bottom faces -z, the top +z.
    const uint32_t bottom = static_cast<uint32_t>(t.vertices.size());
    t.vertices.push_back(axis_at(p, 0.0).c);
    const uint32_t top = static_cast<uint32_t>(t.vertices.size());
    t.vertices.push_back(axis_at(p, p.length).c);
    for (int k = 0; k < n; ++k) t.triangles.push_back({bottom, id(0, k + 1), id(0, k)});
    for (int k = 0; k < n; ++k) t.triangles.push_back({top, id(m, k), id(m, k + 1)});
  } else if (p.capped_far) {
    const uint32_t top = static_cast<uint32_t>(t.vertices.size());
    t.vertices.push_back(axis_at(p, p.length).c);
    for (int k = 0; k < n; ++k) t.triangles.push_back({top, id(m, k), id(m, k + 1)});
  }
  return t;
}

}  // namespace sim
