// A scene rebuilt from a session (issue 11): the scene JSON with the meshes the simulator used,
// taken verbatim as welded arrays (exact doubles, record/mesh_data.hpp), so the replaying machine's
// mesh importer (assimp) is never called. The importer runs only when a scene is loaded from its
// files (sim::load_scene, sim::parse_scene); what it produced is what a session stores.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "sim/mesh.hpp"
#include "sim/scene.hpp"

namespace sim {

// The welded mesh of one limb whose mesh is a file, in the limb's own frame (metres, after units_mm),
// exactly as Scene::local_meshes held it when the session was recorded.
struct LimbMesh {
  uint32_t limb = 0;   // index in Scene::limbs
  std::string path;    // the mesh file as written in the scene (MeshBlob::path)
  TriMesh mesh;
};

// The scene's limb meshes that came from files (generated tubes are rebuilt from their parameters).
std::vector<LimbMesh> file_limb_meshes(const Scene& sc);

// Parses `json_text` like parse_scene, but every limb with a mesh file takes its mesh from `welded`
// (one entry per such limb, naming the same file) instead of importing it; `files` are the session's
// copies of the mesh files, kept in Scene::mesh_blobs (for excerpts and re-recording) but not read.
// Throws InputError naming `file_for_errors` and the limb when an entry is missing, names another
// file, or is not a valid mesh (non-finite vertex, index out of range, no triangles, over budget).
Scene parse_scene_embedded(const std::string& json_text, const std::string& file_for_errors,
                           const std::vector<MeshBlob>& files, const std::vector<LimbMesh>& welded);

}  // namespace sim
