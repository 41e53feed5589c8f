// Grid-linked particles construction (paper 3.1-3.2): an L x C grid of particles in layers along
// the limb, in-layer and cross-layer links for rings 1..K, and particle-quads. Two constructions
// (LimbSpec::construction, issue 17):
//   straight     the paper's 3.2.1: layers equally spaced along the local z axis between the mesh's
//                bounding-box ends, each a circle of radius max(W/2, H/2) around the box's centre;
//   medial_axis  (default) layer centres equally spaced (arc length) on a centreline fitted to the
//                mesh (sim/medial_axis.hpp), layer planes normal to it, frames carried along it by
//                double reflection (rotation minimising, so j = 0 stays on one side), and particle j
//                of layer i at the mesh surface: the ray from the layer centre in direction
//                cos(2 pi j / C) bottom_i + sin(2 pi j / C) side_i, cast within the layer plane.
//                On a straight circular tube the two agree to the mesh's chord sagitta.
#pragma once
#include <cstdint>
#include <vector>

#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

// Where one limb's original grid lives in the global arrays (fixed after construction; the join
// appends new links and quads after all limbs' own).
struct LimbLayout {
  uint32_t first_particle = 0;
  int layers = 0, per_layer = 0, rings = 0;
  uint32_t first_quad = 0;     // quads Q(i, j), i in [0, L-2], j in [0, C-1]
  uint32_t first_link = 0, link_count = 0;
  // Geometry at construction, world frame.
  Vec3 origin;   // centre of layer 0
  Vec3 axis;     // unit, from layer 0 towards layer L-1
  Vec3 bottom;   // unit, from the axis to particle j = 0
  Vec3 side;     // cross(axis, bottom): particle j sits at angle 2 pi j / C from bottom towards side
  // On a curved limb these are the chord frame (origin = centre of layer 0, axis towards the centre of
  // layer L-1, bottom = layer 0's bottom made perpendicular to the axis); radius is the largest
  // particle distance from its layer centre, layer_spacing the arc length between layer centres.
  double radius = 0;       // m
  double layer_spacing = 0;  // m
  GridConstruction construction = GridConstruction::MedialAxis;
  // Per layer at construction, world frame: centre, unit tangent (towards layer L-1), unit bottom
  // (direction of particle j = 0) and side = tangent x bottom. Particle j of layer i sits at angle
  // 2 pi j / C from bottom_i towards side_i: the antimesenteric index is defined on this frame.
  std::vector<Vec3> layer_centre, layer_tangent, layer_bottom, layer_side;

  uint32_t particle(int i, int j) const {
    const int c = per_layer;
    j %= c;
    if (j < 0) j += c;
    return first_particle + static_cast<uint32_t>(i * c + j);
  }
  uint32_t quad(int i, int j) const {
    const int c = per_layer;
    j %= c;
    if (j < 0) j += c;
    return first_quad + static_cast<uint32_t>(i * c + j);
  }
  uint32_t particle_count() const { return static_cast<uint32_t>(layers * per_layer); }
  uint32_t quad_count() const { return static_cast<uint32_t>((layers - 1) * per_layer); }
};

// Expected counts for an L x C x K grid (tests compare against these closed forms).
uint32_t expected_in_layer_links(int L, int C, int K);
uint32_t expected_cross_layer_links(int L, int C, int K);

// Appends one limb's particles, links and quads to the state. `local_mesh` is the limb's mesh in
// its own frame (axis along z); the placement of `spec` maps it into the world.
LimbLayout build_limb(const LimbSpec& spec, const TriMesh& local_mesh, uint16_t limb_index, State& s);
// How many times build_limb ran in this process (sim::Model::compile is its only caller outside
// tests): lets a test prove that restoring a checkpoint builds no grid.
uint64_t build_limb_calls();

// How far the particles of a limb lie from its mesh surface at rest (world_mesh: the rest mesh in the
// world frame, the state at rest), mm. Brute force: for reports and tests, not for the step.
struct GridFit {
  double max_mm = 0, rms_mm = 0;
};
GridFit grid_fit(const State& s, const LimbLayout& lay, const TriMesh& world_mesh);

// For every particle, the quads that share it (alive quads only, in index order; paper 3.2.3).
std::vector<std::vector<uint32_t>> particle_quads(const State& s);

// Outward normal of a quad, (p1 - p0) x (p3 - p0) (not normalised).
Vec3 quad_normal(const State& s, const Quad& q);

}  // namespace sim
