// Generated tube meshes (`staplesim mesh tube`): an open cylinder along +z from z = 0 to length,
// optionally irregular so that the mesh's vertex rings do not line up with the particle layers.
#pragma once
#include <cstdint>

#include "sim/mesh.hpp"

namespace sim {

struct TubeParams {
  double length = 0.12;        // m
  double diameter = 0.03;      // m
  int segments_around = 48;    // vertices per ring
  int segments_along = 64;     // rings - 1
  double irregularity = 0.0;   // 0 = regular; 1 = ring spacing and angular jitter of half a cell
  double radius_noise = 0.0;   // relative radial noise (0.02 = 2 %)
  uint64_t seed = 1;
  bool capped = false;         // close both ends with a fan around a centre vertex
};

TriMesh make_tube(const TubeParams& p);

}  // namespace sim
