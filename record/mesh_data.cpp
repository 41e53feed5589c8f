#include "record/mesh_data.hpp"

#include <cstring>

#include "sim/error.hpp"

namespace record {

namespace {

void put_u64(std::string& out, uint64_t v) {
  char b[8];
  for (int k = 0; k < 8; ++k) b[k] = static_cast<char>((v >> (8 * k)) & 0xFF);
  out.append(b, 8);
}
void put_u32(std::string& out, uint32_t v) {
  char b[4];
  for (int k = 0; k < 4; ++k) b[k] = static_cast<char>((v >> (8 * k)) & 0xFF);
  out.append(b, 4);
}
uint64_t get_u64(const unsigned char* p) {
  uint64_t v = 0;
  for (int k = 0; k < 8; ++k) v |= static_cast<uint64_t>(p[k]) << (8 * k);
  return v;
}
uint32_t get_u32(const unsigned char* p) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v |= static_cast<uint32_t>(p[k]) << (8 * k);
  return v;
}
double as_double(uint64_t bits) {
  double d;
  std::memcpy(&d, &bits, 8);
  return d;
}
uint64_t bits_of(double d) {
  uint64_t v;
  std::memcpy(&v, &d, 8);
  return v;
}

}  // namespace

std::string encode_welded_mesh(const sim::TriMesh& m) {
  std::string out;
  out.reserve(24 * m.vertices.size() + 12 * m.triangles.size());
  for (const sim::Vec3& p : m.vertices) {
    put_u64(out, bits_of(p.x));
    put_u64(out, bits_of(p.y));
    put_u64(out, bits_of(p.z));
  }
  for (const sim::Tri& t : m.triangles)
    for (uint32_t v : t) put_u32(out, v);
  return out;
}

sim::TriMesh decode_welded_mesh(const std::string& data, int64_t vertex_count, int64_t triangle_count,
                                const std::string& file, const std::string& field) {
  // Counts are checked before anything is allocated from them (the file is untrusted).
  if (vertex_count < 0 || triangle_count < 0 || vertex_count > (int64_t{1} << 40) || triangle_count > (int64_t{1} << 40) ||
      static_cast<int64_t>(data.size()) != 24 * vertex_count + 12 * triangle_count)
    throw sim::InputError(file, field,
                          "holds " + std::to_string(data.size()) + " bytes, expected 24 x " + std::to_string(vertex_count) +
                              " vertices + 12 x " + std::to_string(triangle_count) + " triangles");
  sim::TriMesh m;
  m.vertices.resize(static_cast<size_t>(vertex_count));
  m.triangles.resize(static_cast<size_t>(triangle_count));
  const auto* p = reinterpret_cast<const unsigned char*>(data.data());
  for (sim::Vec3& v : m.vertices) {
    v.x = as_double(get_u64(p));
    v.y = as_double(get_u64(p + 8));
    v.z = as_double(get_u64(p + 16));
    p += 24;
  }
  for (sim::Tri& t : m.triangles)
    for (uint32_t& i : t) {
      i = get_u32(p);
      p += 4;
    }
  return m;
}

}  // namespace record
