// The welded limb meshes a session stores (table limb_meshes, format version 3): the vertex and
// index arrays the simulator used, as exact doubles, so a replay never runs the mesh importer.
//   data = vertex_count x (x, y, z) IEEE-754 float64, then triangle_count x (a, b, c) uint32, all
//          little endian; size = 24 vertex_count + 12 triangle_count bytes
//   digest = bytes_digest(data) (record/checkpoint_codec.hpp)
#pragma once
#include <cstdint>
#include <string>

#include "sim/mesh.hpp"

namespace record {

std::string encode_welded_mesh(const sim::TriMesh& m);
// Throws sim::InputError(file, field, ...) when the size does not match the counts.
sim::TriMesh decode_welded_mesh(const std::string& data, int64_t vertex_count, int64_t triangle_count,
                                const std::string& file, const std::string& field);

}  // namespace record
