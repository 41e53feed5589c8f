// Generated tube meshes (`staplesim mesh tube`): an open cylinder along +z from z = 0 to length,
// optionally irregular so that the mesh's vertex rings do not line up with the particle layers,
// optionally bent (its axis an arc or an S-curve in the x-z plane), with an elliptic or lobed
// cross-section, and closed at both ends or at the far end only (issue 17). Every ring lies in the
// plane normal to the bent axis at its z; angle 0 points along the axis normal in the x-z plane
// (+x when straight), angles grow counter-clockwise about the axis.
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
  bool capped_far = false;     // close the far end (z = length) only
  enum class Bend : uint8_t { None = 0, Arc = 1, S = 2 };
  Bend bend = Bend::None;
  // m, along +x: Arc = a circular arc through both end centres with this sagitta (largest offset, at
  // mid-length); S = x(z) = offset (1 - cos(pi z / length)) / 2, straight at both ends, the far end
  // offset by this much.
  double bend_offset = 0;
  double bend_direction_deg = 0;  // direction of the offset about +z from +x (90: along +y)
  enum class Section : uint8_t { Circle = 0, Ellipse = 1, Lobed = 2 };
  Section section = Section::Circle;
  double aspect = 0.7;         // ellipse: minor / major axis (major = diameter, along the axis normal)
  int lobes = 3;               // lobed: r(a) = r0 (1 + lobe_depth cos(lobes a))
  double lobe_depth = 0.1;
};

TriMesh make_tube(const TubeParams& p);

}  // namespace sim
