// Limits on a mesh file before assimp sees it (sim/mesh_io.cpp): assimp allocates from the counts a
// header declares (a 175-byte PLY claiming 1e9 vertices grows to gigabytes), so the counts of PLY
// and binary STL headers are read here by a bounded reader of our own and checked against the
// file's size: every declared element needs at least a few bytes of the file.
#pragma once
#include <string>

namespace sim {

// Throws InputError(name, field, ...) when `bytes` exceeds budget::kMaxMeshFileBytes, or a PLY or
// binary STL header declares more elements than budget::kMaxMeshElements or than the file can hold.
// `ext` is the lower-case extension ("ply", "stl", "obj").
void check_mesh_limits(const std::string& bytes, const std::string& name, const std::string& ext);

// An importer's message with its internal names (assimp reads from memory as
// "$$$___magic___$$$.<ext>") replaced by the file's name.
std::string clean_importer_message(const std::string& msg, const std::string& name);

}  // namespace sim
