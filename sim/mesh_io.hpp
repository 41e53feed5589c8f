// Mesh files through assimp (only at scene load: a session replays from the welded arrays it
// embeds, never through the importer): OBJ, STL and PLY in (only those importers registered), triangulated
// and welded; OBJ and PLY out. Coordinates are converted by `scale` (file units -> metres on load,
// metres -> file units on save).
#pragma once
#include <string>
#include <vector>

#include "sim/mesh.hpp"

namespace sim {

// Throws InputError naming the file on a missing, unreadable, empty or non-triangle mesh.
TriMesh load_mesh(const std::string& path, double scale = 1.0);
// The same from bytes already in memory; `name` (its extension picks the format) is used in errors.
TriMesh load_mesh_from_memory(const std::string& bytes, const std::string& name, double scale = 1.0);

// Writes one or more meshes (one assimp mesh each, named) to .obj or .ply, chosen by extension.
struct NamedMesh {
  std::string name;
  const TriMesh* mesh = nullptr;
  // Optional line segments (vertex index pairs into mesh->vertices), written as line primitives
  // (OBJ "l"); a mesh may then have no triangles (e.g. the particle grid).
  const std::vector<std::array<uint32_t, 2>>* lines = nullptr;
};
void save_mesh(const std::string& path, const std::vector<NamedMesh>& meshes, double scale = 1.0);

// Merges vertices closer than tol (exact duplicates with tol = 0), drops degenerate triangles.
TriMesh weld(const TriMesh& m, double tol);

// The importer linked into this build, "assimp MAJOR.MINOR.PATCH (revision HEX)" from
// aiGetVersionMajor/Minor/Patch/Revision (recorded in a session's build fingerprint; a replay does not
// use it: a session holds the welded arrays the importer produced, record/mesh_data.hpp).
std::string importer_version();

// File extensions the restricted importer accepts, lower case, sorted (lets tests prove that only
// the OBJ, STL and PLY readers are registered).
std::vector<std::string> mesh_import_extensions();

}  // namespace sim
