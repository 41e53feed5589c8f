// Camera math of the renderer: view and projection matrices in double on the CPU (uploaded as
// float), column-major like GL. Internal to replay/.
#pragma once
#include <array>

#include "replay/render.hpp"

namespace replay::detail {

using Mat4 = std::array<double, 16>;  // m[col * 4 + row]

Mat4 mul(const Mat4& a, const Mat4& b);

struct CameraBasis {
  sim::Vec3 f, s, u;  // forward, right, up (orthonormal)
};
// Throws std::invalid_argument when the camera's up is parallel to its view direction.
CameraBasis basis(const Camera& cam);
Mat4 look_at(const Camera& cam, const CameraBasis& b);
Mat4 perspective(double fov_y_deg, double aspect, double n, double fa);

}  // namespace replay::detail
