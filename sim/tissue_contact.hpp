// Tissue contact (issue 12; paper 5.3 and 6.1): every particle is a sphere, every alive particle-quad
// (two triangles (p0, p1, p2), (p0, p2, p3)) a collider; a particle closer than the contact
// thickness r_c to a quad that is not its own neighbourhood (the quad has the particle, or a
// particle linked to it by a ring-1 link, as a corner) is pushed off by a penalty
//   phi = d - (r_c + margin) < 0, d = |x_p - c| to the closest point c = sum w_i x_i of the nearer
//   triangle (the margin keeps a resting contact outside the thickness r_c),
//   E = k/2 phi^2, g = dphi/dx = (n, -w_0 n, -w_1 n, -w_2 n), n = (x_p - c) / d,
// with a dashpot c along n. Same limb (self contact, non-neighbours) and other limbs alike, the seam
// quads and the partially split quads of the particle-cube included. The terms enter every
// integrator as forces (sim/force_terms.hpp): implicitly with their Jacobian in the implicit solve.
// The table is part of the same model: a penalty on every free particle below height + its radius
// + margin, with regularised Coulomb friction.
// Broadphase: a uniform grid over the particles (cell side = half the longest rest ring-1 link
// + 2 (r_c + margin), doubled while the grid would exceed 8 cells per particle); the quads'
// inflated bounding boxes are binned by counting sort in quad order into the cells they overlap;
// each particle, in index order, tests the quads of its own cell in index order (bounding box,
// bounding sphere, neighbourhood, then the two triangles). So the contact list is ordered by
// (particle, quad): a pure function of the state, no hashing, no pointer order. The broadphase runs
// with an extra skin and its pairs are kept (a Verlet list) until a particle has moved 0.4 skin
// (tissue_contact.cpp says why that cannot change a contact); at rest it runs rarely.
// The neighbour lists (from the alive ring-1 links) are cached per topology version.
#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "sim/force_terms.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

class Parallel;

struct ContactStats {
  int tissue = 0;       // sphere-quad contacts this step
  int table = 0;        // particles on the table
  int candidates = 0;   // particle-quad pairs tested in the narrow phase
  double min_phi = 0;   // most negative phi (m): deepest penetration of the contact thickness
};

class TissueContact {
 public:
  // Appends the table and tissue contact terms at the state's positions.
  // `rest`: the rest positions (the model's initial state). With them a particle and a quad of the
  // same limb that lie within the contact distance in the rest shape are never a contact pair: they
  // are the same stretch of wall (on a fine grid, spacing under half the contact distance, they
  // would otherwise be in self-contact at rest). Without them only a particle's own quads and its
  // ring-1 neighbours' are left out.
  void terms(const Scene& sc, const State& s, const std::vector<double>& radius, const std::vector<uint16_t>& limb,
             ForceTerms& out, ContactStats* stats, const std::vector<Vec3>* rest = nullptr, Parallel* par = nullptr);

 private:
  void neighbours(const State& s);
  // Rebuilds pairs_: (particle, quad) pairs passing the broadphase with quads inflated by `infl`.
  void build_pairs(const State& s, const std::vector<uint16_t>& limb, double infl, bool self,
                   const std::vector<Vec3>* rest, const std::vector<double>& rc);
  uint64_t nb_version_ = ~uint64_t{0};
  size_t nb_links_ = 0, nb_n_ = 0;
  std::vector<uint32_t> nb_start_, nb_;
  double rest_max_ = 0;  // longest rest length of an alive ring-1 link
  // Broadphase scratch: alive quads' inflated boxes, and per grid cell the quads overlapping it.
  struct QuadBox {
    Vec3 lo, hi, c;  // inflated bounding box, bounding-sphere centre
    double r2 = 0;   // squared bounding-sphere radius (inflated)
    uint32_t quad = 0;
    int32_t c0[3] = {0, 0, 0}, c1[3] = {0, 0, 0};  // cell range
  };
  std::vector<QuadBox> qbox_;
  std::vector<uint32_t> cell_start_, cell_items_, cell_of_;
  // Verlet list (tissue_contact.cpp): candidate pairs in (particle, quad) order, the positions and
  // topology they were built at. A cache only: the contacts never depend on it.
  std::vector<std::pair<uint32_t, uint32_t>> pairs_;
  std::vector<Vec3> x_ref_;
  size_t list_n_ = ~size_t{0}, list_quads_ = 0;
  uint64_t list_version_ = 0;
  double list_rc_ = 0;
  bool list_self_ = false;
  bool list_rest_ = false;
  std::vector<double> rc_;  // per particle: contact distance (thickness or radius, + margin)
  std::vector<Stencil> tail_;  // the second half's contacts with two threads (appended after the first's)
};

// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5):
// barycentric weights w (sum 1) and the squared distance.
double closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, double w[3]);

// Smallest distance between a particle and a quad outside its neighbourhood, per kind (same limb,
// other limb), for bench shape and tests. Brute force (no broadphase), m; infinity when none.
struct SurfaceGaps {
  double same_limb = 0, other_limb = 0;
};
SurfaceGaps surface_gaps(const State& s, const std::vector<uint16_t>& limb);

}  // namespace sim
