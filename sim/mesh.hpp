// An indexed triangle mesh (positions in metres inside the simulator).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "sim/vec3.hpp"

namespace sim {

using Tri = std::array<uint32_t, 3>;

struct TriMesh {
  std::vector<Vec3> vertices;
  std::vector<Tri> triangles;
};

}  // namespace sim
