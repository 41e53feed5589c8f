#include "sim/mesh_limits.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <sstream>
#include <vector>

#include "sim/budget.hpp"
#include "sim/error.hpp"

namespace sim {

namespace {

// Bytes of one PLY scalar type (0: unknown).
int ply_type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

void check_ply(const std::string& bytes, const std::string& name) {
  // The header: ASCII lines up to "end_header", at most 64 KiB.
  constexpr size_t kMaxHeader = 64 * 1024;
  const size_t end = bytes.find("end_header");
  if (end == std::string::npos || end > kMaxHeader)
    throw InputError(name, "header", "a PLY header must end with end_header within the first 64 KiB");
  size_t body = bytes.find('\n', end);
  body = body == std::string::npos ? bytes.size() : body + 1;
  const int64_t body_bytes = static_cast<int64_t>(bytes.size() - body);

  struct Element {
    std::string name;
    int64_t count = 0;
    int64_t min_bytes = 0;  // least bytes one element takes in the body
    int line = 0;
  };
  std::vector<Element> elements;
  bool binary = false, have_format = false;
  std::istringstream in(bytes.substr(0, end));
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    const std::string where = "header line " + std::to_string(line_no);
    if (word == "format") {
      std::string f;
      ls >> f;
      if (f == "ascii") binary = false;
      else if (f == "binary_little_endian" || f == "binary_big_endian") binary = true;
      else throw InputError(name, where, "unknown PLY format \"" + f.substr(0, 40) + "\"");
      have_format = true;
    } else if (word == "element") {
      Element e;
      std::string count;
      ls >> e.name >> count;
      uint64_t n = 0;
      const auto r = std::from_chars(count.data(), count.data() + count.size(), n);
      if (count.empty() || r.ec != std::errc() || r.ptr != count.data() + count.size())
        throw InputError(name, where, "element \"" + e.name.substr(0, 40) + "\": count \"" + count.substr(0, 40) +
                                          "\" is not a non-negative integer");
      if (n > static_cast<uint64_t>(budget::kMaxMeshElements))
        throw InputError(name, where, "element \"" + e.name.substr(0, 40) + "\" declares " + count +
                                          " entries, over the budget of " + std::to_string(budget::kMaxMeshElements));
      e.count = static_cast<int64_t>(n);
      e.line = line_no;
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw InputError(name, where, "property before any element");
      std::string type;
      ls >> type;
      int64_t least = 0;
      if (type == "list") {
        std::string count_type;
        ls >> count_type;
        least = binary ? ply_type_size(count_type) : 2;  // the list's length ("0 ")
      } else {
        least = binary ? ply_type_size(type) : 2;  // a value and a separator
      }
      if (binary && least == 0) throw InputError(name, where, "unknown PLY property type \"" + type.substr(0, 40) + "\"");
      elements.back().min_bytes += least;
    }
  }
  if (!have_format) throw InputError(name, "header", "PLY header without a format line");
  int64_t need = 0;
  for (const Element& e : elements) {
    // count <= 2e7, min_bytes <= 64 KiB: no overflow.
    need += e.count * e.min_bytes;
    if (need > body_bytes)
      throw InputError(name, "header line " + std::to_string(e.line),
                       "element \"" + e.name.substr(0, 40) + "\" declares " + std::to_string(e.count) +
                           " entries; the elements declared so far need at least " + std::to_string(need) +
                           " bytes, the file holds " + std::to_string(body_bytes) + " after its header");
  }
}

void check_stl(const std::string& bytes, const std::string& name) {
  // ASCII STL ("solid ..." and text, as assimp decides it from the first 500 bytes) has no counts.
  // A binary STL is an 80-byte header, a 32-bit triangle count and 50 bytes per triangle; assimp
  // allocates from the count.
  bool ascii = bytes.compare(0, 5, "solid") == 0;
  for (size_t i = 0; ascii && i < std::min<size_t>(bytes.size(), 500); ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    ascii = std::isprint(c) || std::isspace(c);
  }
  if (ascii) return;
  if (bytes.size() < 84)
    throw InputError(name, "header", "cannot read the file as .stl: a binary STL needs at least 84 bytes (header and triangle count), the file has " +
                                         std::to_string(bytes.size()));
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + 80;
  const uint32_t n = uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
  if (n > budget::kMaxMeshElements)
    throw InputError(name, "triangle count", "cannot read the file as .stl: " + std::to_string(n) +
                                                 " triangles, over the budget of " +
                                                 std::to_string(budget::kMaxMeshElements));
  const uint64_t need = 84 + uint64_t{50} * n;
  if (need > bytes.size())
    throw InputError(name, "triangle count", "cannot read the file as .stl: the binary STL header declares " + std::to_string(n) + " triangles (" +
                                                 std::to_string(need) + " bytes), the file has " +
                                                 std::to_string(bytes.size()));
}

}  // namespace

void check_mesh_limits(const std::string& bytes, const std::string& name, const std::string& ext) {
  if (static_cast<int64_t>(bytes.size()) > budget::kMaxMeshFileBytes)
    throw InputError(name, "", "the mesh file has " + std::to_string(bytes.size()) + " bytes, more than the budget of " +
                                   std::to_string(budget::kMaxMeshFileBytes >> 20) + " MiB");
  if (ext == "ply") {
    if (bytes.compare(0, 3, "ply") != 0) throw InputError(name, "header", "a PLY file starts with \"ply\"");
    check_ply(bytes, name);
  } else if (ext == "stl") {
    check_stl(bytes, name);
  }
}

std::string clean_importer_message(const std::string& msg, const std::string& name) {
  static const std::string kMagic = "$$$___magic___$$$";
  std::string out = msg;
  for (size_t at; (at = out.find(kMagic)) != std::string::npos;) {
    size_t e = at + kMagic.size();
    if (e < out.size() && out[e] == '.')
      while (e < out.size() && (std::isalnum(static_cast<unsigned char>(out[e])) || out[e] == '.')) ++e;
    out.replace(at, e - at, name);
  }
  return out;
}

}  // namespace sim
