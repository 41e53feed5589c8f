// The limb's medial axis (issue 17): a centreline fitted to a tube-like mesh, rotation-minimising
// frames along it, and ray casts within a layer plane to the mesh surface. Used by the
// "medial_axis" grid construction (sim/grid.cpp). Only + - * / sqrt, fixed orders (DESIGN.md 3).
#pragma once
#include <string>
#include <vector>

#include "sim/mesh.hpp"

namespace sim {

// One planar cross-section of a mesh.
struct Section {
  bool complete = false;  // the cut edges close up (every cut edge shared by two cut triangles)
  Vec3 centroid;          // perimeter centroid (length-weighted segment midpoints)
  double reach = 0;       // largest distance of a section point from the centroid
  double perimeter = 0;
};

// Section of `m` by the plane through p with unit normal n, keeping only the triangles whose cut
// points lie within `reach` of p (other parts of a strongly bent tube may cross the same plane).
Section cut_section(const TriMesh& m, const Vec3& p, const Vec3& n, double reach);

// Centreline of a tube-like mesh whose nominal axis is +z of its frame, from the end nearer
// z = min to the other: section centroids marched along the axis from mid-length (each plane normal
// to the local direction of the centreline), ended at the mesh's extent along the last direction,
// smoothed, and resampled at `points` equally spaced (arc length) centres with unit tangents.
struct Centreline {
  std::vector<Vec3> centre, tangent;
  double length = 0;  // arc length
};
// Throws InputError(field) when the mesh has no closed cross-section at mid-length.
Centreline fit_centreline(const TriMesh& m, int points, const std::string& field);

// Frames along the centreline by double reflection (Wang et al. 2008, rotation minimising): the
// first normal is `ref` made perpendicular to the first tangent; normal[i] is perpendicular to
// tangent[i] and turns as little as possible from one centre to the next.
std::vector<Vec3> rotation_minimising_normals(const Centreline& c, const Vec3& ref);

// Distance along the ray o + t d (t > 0) to the nearest triangle of m, or a negative value if the
// ray hits none. Moller-Trumbore, both faces.
double ray_cast(const TriMesh& m, const Vec3& o, const Vec3& d);

// Distance from p to the nearest point of the mesh surface (brute force; for fit reports and tests).
double distance_to_mesh(const TriMesh& m, const Vec3& p);

}  // namespace sim
