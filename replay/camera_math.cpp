// View and projection matrices (replay/camera_math.hpp). Rendering only: libm is fine here, nothing
// feeds the simulation state.
#include "replay/camera_math.hpp"

#include <cmath>
#include <stdexcept>

namespace replay::detail {

Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + rr] * b[c * 4 + k];
      r[c * 4 + rr] = s;
    }
  return r;
}

CameraBasis basis(const Camera& cam) {
  const sim::Vec3 f = sim::normalized(cam.target - cam.eye);
  sim::Vec3 s = sim::cross(f, cam.up);
  if (sim::norm(s) < 1e-12) throw std::invalid_argument("render: camera up is parallel to the view direction");
  s = sim::normalized(s);
  return {f, s, sim::cross(s, f)};
}

Mat4 look_at(const Camera& cam, const CameraBasis& b) {
  const auto& [f, s, u] = b;
  return {s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
          -sim::dot(s, cam.eye), -sim::dot(u, cam.eye), sim::dot(f, cam.eye), 1};
}

Mat4 perspective(double fov_y_deg, double aspect, double n, double fa) {
  const double t = 1.0 / std::tan(fov_y_deg * 3.14159265358979323846 / 360.0);
  Mat4 m{};
  m[0] = t / aspect;
  m[5] = t;
  m[10] = (fa + n) / (n - fa);
  m[11] = -1;
  m[14] = 2 * fa * n / (n - fa);
  return m;
}

}  // namespace replay::detail
