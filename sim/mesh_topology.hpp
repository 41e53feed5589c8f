// Topology of a triangle mesh, for checking what split and join produce (and any other mesh):
// Euler characteristic, boundary loops, edge- and vertex-manifoldness, orientation, connected
// components, plus vertex welding so that two meshes that share a seam can be checked as one
// surface. Everything is computed from sorted edge lists and union-find, in a deterministic order.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sim/mesh.hpp"
#include "sim/vec3.hpp"

namespace sim {

struct MeshTopology {
  size_t vertices = 0;               // vertices used by at least one triangle
  size_t unreferenced_vertices = 0;  // in the vertex array but used by no triangle (ignored below)
  size_t edges = 0;                  // undirected edges
  size_t faces = 0;                  // triangles, degenerate ones included
  long euler = 0;                    // V - E + F over the referenced vertices
  size_t boundary_edges = 0;         // edges used by exactly one triangle
  size_t boundary_loops = 0;         // connected components of the boundary edges
  size_t nonmanifold_edges = 0;      // edges used by three or more triangles
  size_t nonmanifold_vertices = 0;   // vertices whose triangle fan falls apart into several pieces
  size_t misoriented_edges = 0;      // two-triangle edges traversed in the same direction by both
  size_t degenerate_triangles = 0;   // a vertex index repeated in one triangle
  size_t components = 0;             // connected components (triangles sharing a vertex)
  bool orientable = false;           // an orientation exists (edge-manifold meshes only)

  bool edge_manifold() const { return nonmanifold_edges == 0 && degenerate_triangles == 0; }
  bool manifold() const { return edge_manifold() && nonmanifold_vertices == 0; }
  bool consistently_oriented() const { return misoriented_edges == 0; }
  // Genus of a connected, orientable, manifold surface: chi = 2 - 2g - b. -1 if not applicable.
  int genus() const;
};

MeshTopology analyze_topology(const TriMesh& m);

// Index map of a weld: vertices closer than `tol` (Euclidean, transitively) get the smallest index
// of their cluster. A sweep over the vertices sorted by x (ties by index), so O(n log n) for
// well-separated meshes.
std::vector<uint32_t> weld_map(const std::vector<Vec3>& positions, double tol);

// The mesh with every triangle's vertices replaced by their cluster representative (the vertex
// array is kept, so non-representatives become unreferenced). Triangles are kept even if they
// become degenerate, so that analyze_topology reports them.
TriMesh weld_vertices(const TriMesh& m, double tol);

// Vertices and triangles of several meshes in one (indices offset, order kept).
TriMesh concatenate(const std::vector<const TriMesh*>& meshes);

}  // namespace sim
