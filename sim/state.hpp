// The world state: everything that changes while a session runs, topology included (DESIGN.md
// section 1, "model vs state"). The scene (sim/scene.hpp) never changes after load. Everything
// here is hashed (state_hash in sim/serialize.cpp, over the lanes of sim/hash.hpp) and serialised
// (sim/serialize.cpp); arrays keep creation
// order and removed elements are flagged dead, never erased, so indices stay stable.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/mesh.hpp"
#include "sim/vec3.hpp"

namespace sim {

// A damped spring between two particles (paper 3.1.2). Owned by the particle with the smaller
// (i, j) index when both are in one limb.
enum class LinkKind : uint8_t {
  InLayer = 0,     // same layer i, particle indices j and j + ring (wrapping)
  CrossLayer = 1,  // same j, layers i and i + ring
  Seam = 2,        // built by the join: in-layer link between the two limbs (paper 4.1.2 A)
  Shear = 3,       // a diagonal of a particle-quad: in-plane shear resistance (sim/shear.hpp)
};
struct Link {
  uint32_t a = 0, b = 0;
  double rest = 0;       // rest length, m
  double stiffness = 0;  // N/m
  double damping = 0;    // N s/m, along the link direction
  uint16_t ring = 1;     // 1 = stretch, >= 2 = bending (paper 3.1.3)
  LinkKind kind = LinkKind::InLayer;
  bool alive = true;
};

// Particle-quad (paper 3.1.4): p[0..3] = (p_ij, p_i,j+1, p_i+1,j+1, p_i+1,j), counter-clockwise
// seen from outside, so (p1 - p0) x (p3 - p0) points out of the tube.
enum QuadFlags : uint8_t {
  kQuadAlive = 1,
  kQuadPartiallySplit = 2,  // keeps its binding but holds the split end (paper 4.1.1 B)
  kQuadSeamTop = 4,         // created by the join (paper 4.1.2 B)
  kQuadSeamBottom = 8,
};
struct Quad {
  std::array<uint32_t, 4> p{};
  uint16_t limb = 0;  // limb whose mesh built it (seam quads: limb A)
  uint8_t flags = kQuadAlive;
  bool alive() const { return flags & kQuadAlive; }
};

// Particle-cube (paper 4.1.2, Figure 4d): the eight particles of the two partially-split quads.
struct Cube {
  std::array<uint32_t, 8> p{};  // p[0..3] from limb A's quad, p[4..7] from limb B's
};

// Where a mesh vertex sits on the particle surface (paper 3.3 + a normal offset, issue 2).
enum class BindKind : uint8_t { Quad = 0, CubeEnd = 1 };
struct Binding {
  BindKind kind = BindKind::Quad;
  uint32_t element = 0;  // quad or cube index
  double u = 0, v = 0;   // paper's u (cross-layer, 0..1) and v (in-layer, 0..1)
  double h = 0;          // offset along the interpolated surface normal, m (0 for CubeEnd)
};

// One skinned mesh: topology and bindings change with split and join, so they live in the state.
struct SkinnedMesh {
  std::vector<Binding> bindings;  // one per vertex
  std::vector<Tri> triangles;
};

// Bending element across the edge two alive particle-quads share (sim/bending.hpp): the dihedral
// angle between the triangles (edge, midpoint of each quad's far edge).
struct Hinge {
  std::array<uint32_t, 6> p{};   // edge e0, e1 (in quad[0]'s order), quad[0]'s far pair, quad[1]'s far pair
  std::array<uint32_t, 2> quad{};
  double rest = 0;       // rest value of psi = 2 tan(theta / 2), theta the signed dihedral angle
  double stiffness = 0;  // N m: E = k/2 (psi - rest)^2
  double damping = 0;    // N m s: force -c (dpsi/dt) grad psi
  bool alive = true;
};

// A zero-rest-length spring from a particle to a point moving with a tool (grasps).
struct AnchorSpring {
  uint32_t particle = 0;
  uint16_t tool = 0;
  Vec3 local;             // anchor point in the tool frame, m
  double stiffness = 0;   // N/m
  double damping = 0;     // N s/m
};

// Kinematic state of one tool (pose from the haptic input). The tools issue adds its own fields.
struct ToolState {
  Vec3 position;       // m, world
  Quat orientation;
  Vec3 velocity;       // m/s, from the last two applied poses
  double jaw = 1.0;    // 0 closed .. 1 open
  uint32_t buttons = 0;
  int64_t last_sample_time_us = -1;  // device time of the last applied sample
  Vec3 force;          // N, force the tissue applies to the tool this step
  uint32_t flags = 0;  // tool-specific (grasping, inserted, locked, fired ...)
  std::vector<double> extra;  // tool-specific numbers (insertion depths, cut index ...)
};

struct State {
  int64_t step = 0;  // t = step * dt, never accumulated

  // Particles (structure of arrays).
  std::vector<Vec3> x, v;
  std::vector<double> inv_mass;  // 0 = pinned
  std::vector<double> mass;

  std::vector<Link> links;
  std::vector<Quad> quads;
  std::vector<Cube> cubes;
  std::vector<Hinge> hinges;
  std::vector<SkinnedMesh> meshes;  // one per limb
  std::vector<AnchorSpring> anchors;
  std::vector<ToolState> tools;

  // Warm start of the implicit solver, part of the state by rule 6: the velocity change of the last
  // step (warm_dv) and of the step before it (warm_dv_prev); the solver starts from the linear
  // extrapolation 2 warm_dv - warm_dv_prev (sim/integrator_implicit.cpp).
  std::vector<Vec3> warm_dv;
  std::vector<Vec3> warm_dv_prev;

  uint64_t topology_version = 0;  // bumped by every change to links, quads, cubes, hinges or bindings

  // Cache of topology_hash() (not state: derived from the fields above, keyed by the version).
  struct TopologyHashCache {
    bool valid = false;
    uint64_t version = 0;
    uint64_t hash = 0;
  };
  mutable TopologyHashCache topology_hash_cache;
};

}  // namespace sim
