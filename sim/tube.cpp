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
    for (int k = 0; k < n; ++k) {
      const double angle = (k + offset) * (2.0 * det::kPi / n);
      double sn, cs;
      det::sincos(angle, &sn, &cs);
      const double r = p.radius_noise > 0 ? r0 * (1.0 + p.radius_noise * noise(angle, s)) : r0;
      t.vertices.push_back({r * cs, r * sn, zi});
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
    t.vertices.push_back({0, 0, 0});
    const uint32_t top = static_cast<uint32_t>(t.vertices.size());
    t.vertices.push_back({0, 0, p.length});
    for (int k = 0; k < n; ++k) t.triangles.push_back({bottom, id(0, k + 1), id(0, k)});
    for (int k = 0; k < n; ++k) t.triangles.push_back({top, id(m, k), id(m, k + 1)});
  }
  return t;
}

}  // namespace sim
