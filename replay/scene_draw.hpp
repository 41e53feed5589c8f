// What a replay frame shows: both skinned intestine meshes (tissue material, normals recomputed per
// frame by the renderer), the tools at their recorded poses (metal), the table, and after the join
// the staple line highlighted (Frame::lines: one polyline per side of the seam through the seam
// links' midpoints, first the hidden-part pass, then the visible-part pass). Only called for frames
// that are written: skinning happens here.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "replay/render.hpp"
#include "sim/world.hpp"

namespace replay {

// Geometry of one frame; owns the arrays the Frame points into.
struct FrameGeometry {
  std::vector<std::vector<sim::Vec3>> positions;
  std::vector<std::vector<sim::Tri>> triangles;
  std::vector<std::vector<sim::Vec3>> lines;
  Frame frame;
};

// The named camera of the scene, or (empty name) the scene's first camera, or a default view that
// frames the limbs. Throws sim::InputError naming the camera if `name` is not in the scene.
Camera camera_for(const sim::Scene& sc, const std::string& name);

// Colours of the staple line: where tissue hides it (drawn 2 px wide without the depth test) and
// where it is in view (4 px, depth-tested, on top).
inline constexpr std::array<float, 3> kStapleLineHidden{0.08f, 0.42f, 0.20f};
inline constexpr std::array<float, 3> kStapleLineVisible{0.15f, 0.95f, 0.35f};

// Builds the frame for the world's current state; `overlay` is drawn top-left.
void build_frame(const sim::World& w, const Camera& cam, const std::string& overlay, FrameGeometry* out);

// "idle", "grasping", "inserting", "locked", "fired" from the tool states.
std::string phase_of(const sim::World& w);

}  // namespace replay
