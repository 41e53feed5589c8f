#include "sim/mesh_limits.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <cstring>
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

struct PlyProperty {
  bool list = false;
  std::string type, count_type, name;
};

// Reads the values of a PLY body one at a time: whitespace-separated numbers (ascii) or packed
// scalars (binary, either byte order). Running out of data or a token that is not a number is an
// InputError naming the element and property.
class PlyBody {
 public:
  PlyBody(const std::string& b, size_t at, bool binary, bool big_endian, const std::string& name)
      : b_(b), at_(at), binary_(binary), big_(big_endian), name_(name) {}
  double value(const std::string& type, const std::string& where) {
    if (binary_) {
      const int n = ply_type_size(type);
      if (n == 0 || b_.size() - at_ < static_cast<size_t>(n)) throw InputError(name_, where, "the file ends inside the data");
      unsigned char raw[8];
      for (int i = 0; i < n; ++i) raw[i] = static_cast<unsigned char>(b_[at_ + (big_ ? n - 1 - i : i)]);
      at_ += static_cast<size_t>(n);
      uint64_t u = 0;
      for (int i = n - 1; i >= 0; --i) u = u << 8 | raw[i];
      const bool is_signed = type == "char" || type == "int8" || type == "short" || type == "int16" || type == "int" || type == "int32";
      if (type == "float" || type == "float32") {
        float f;
        const uint32_t w = static_cast<uint32_t>(u);
        std::memcpy(&f, &w, 4);
        return f;
      }
      if (type == "double" || type == "float64") {
        double d;
        std::memcpy(&d, &u, 8);
        return d;
      }
      if (is_signed) {
        const int bits = 8 * n;
        const int64_t v = static_cast<int64_t>(u << (64 - bits)) >> (64 - bits);
        return static_cast<double>(v);
      }
      return static_cast<double>(u);
    }
    while (at_ < b_.size() && std::isspace(static_cast<unsigned char>(b_[at_]))) ++at_;
    const size_t start = at_;
    while (at_ < b_.size() && !std::isspace(static_cast<unsigned char>(b_[at_]))) ++at_;
    if (start == at_) throw InputError(name_, where, "the file ends inside the data");
    const std::string tok = b_.substr(start, std::min<size_t>(at_ - start, 64));
    char* e = nullptr;
    const double v = std::strtod(tok.c_str(), &e);
    if (at_ - start > 64 || e != tok.c_str() + tok.size())
      throw InputError(name_, where, "\"" + tok.substr(0, 40) + "\" is not a number");
    return v;
  }

 private:
  const std::string& b_;
  size_t at_;
  bool binary_, big_;
  const std::string& name_;
};

void check_ply(const std::string& bytes, const std::string& name) {
  // The header: ASCII lines up to "end_header", at most 64 KiB.
  constexpr size_t kMaxHeader = 64 * 1024;
  // end_header on a line of its own (not inside another word of the header).
  size_t end = std::string::npos;
  for (size_t at = bytes.find("end_header"); at != std::string::npos && at <= kMaxHeader; at = bytes.find("end_header", at + 1)) {
    const size_t after = at + 10;
    const bool line_start = at > 0 && bytes[at - 1] == '\n';
    const bool line_end = after == bytes.size() || bytes[after] == '\n' || bytes[after] == '\r';
    if (line_start && line_end) {
      end = at;
      break;
    }
  }
  if (end == std::string::npos)
    throw InputError(name, "header", "a PLY header must end with a line end_header within the first 64 KiB");
  size_t body = bytes.find('\n', end);
  body = body == std::string::npos ? bytes.size() : body + 1;
  const int64_t body_bytes = static_cast<int64_t>(bytes.size() - body);

  struct Element {
    std::string name;
    int64_t count = 0;
    int64_t min_bytes = 0;  // least bytes one element takes in the body
    int line = 0;
    std::vector<PlyProperty> props;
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
      std::string count, extra;
      ls >> e.name >> count;
      if (ls >> extra) throw InputError(name, where, "an element line is \"element NAME COUNT\", not \"" + line.substr(0, 60) + "\"");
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
      PlyProperty pp;
      if (type == "list") {
        std::string count_type;
        ls >> count_type >> pp.type >> pp.name;
        pp.list = true;
        pp.count_type = count_type;
        least = binary ? ply_type_size(count_type) : 2;  // the list's length ("0 ")
        if (binary && ply_type_size(pp.type) == 0) least = 0;
      } else {
        pp.type = type;
        ls >> pp.name;
        least = binary ? ply_type_size(type) : 2;  // a value and a separator
      }
      if (ply_type_size(pp.type) == 0 || (pp.list && ply_type_size(pp.count_type) == 0))
        throw InputError(name, where, "unknown PLY property type in \"" + line.substr(0, 60) + "\"");
      elements.back().min_bytes += least;
      elements.back().props.push_back(pp);
    }
  }
  if (!have_format) throw InputError(name, "header", "PLY header without a format line");
  // What assimp's reader assumes: vertices with scalar x, y, z; faces with a vertex index list.
  for (const Element& e : elements) {
    auto has = [&](const char* p, bool list) {
      for (const PlyProperty& pp : e.props)
        if (pp.name == p && pp.list == list) return true;
      return false;
    };
    const std::string where = "header line " + std::to_string(e.line);
    if (e.name == "vertex" && !(has("x", false) && has("y", false) && has("z", false)))
      throw InputError(name, where, "the vertex element needs scalar properties x, y and z");
    if (e.name == "face" && !(has("vertex_indices", true) || has("vertex_index", true)))
      throw InputError(name, where, "the face element needs a list property vertex_indices (or vertex_index)");
  }
  const bool big_endian = bytes.find("binary_big_endian") < end;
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
  // The body, walked as the header declares it, before assimp sees it: assimp's PLY reader and
  // post-processing assume well-formed face lists (a face of fewer than 3 indices or an index out of
  // range makes Debian's libassimp abort() in an ai_assert).
  PlyBody rd(bytes, body, binary, big_endian, name);
  int64_t vertices = 0;
  for (const Element& e : elements)
    if (e.name == "vertex") vertices = e.count;
  for (const Element& e : elements) {
    const bool face = e.name == "face";
    for (int64_t i = 0; i < e.count; ++i) {
      for (const PlyProperty& pp : e.props) {
        const std::string where = e.name.substr(0, 40) + " " + std::to_string(i) + ", property " + pp.name.substr(0, 40);
        if (!pp.list) {
          rd.value(pp.type, where);
          continue;
        }
        const double n = rd.value(pp.count_type, where);
        const bool indices = face && (pp.name == "vertex_indices" || pp.name == "vertex_index");
        if (!(n >= 0 && n <= 1024 && n == static_cast<double>(static_cast<int64_t>(n))))
          throw InputError(name, where, "a list length must be an integer in [0, 1024], not " + std::to_string(n));
        if (indices && n < 3)
          throw InputError(name, where, "a face needs at least 3 vertex indices, this one has " +
                                            std::to_string(static_cast<int64_t>(n)));
        for (int64_t k = 0; k < static_cast<int64_t>(n); ++k) {
          const double v = rd.value(pp.type, where);
          if (indices && !(v >= 0 && v < static_cast<double>(vertices) && v == static_cast<double>(static_cast<int64_t>(v))))
            throw InputError(name, where, "vertex index " + std::to_string(v) + " is not an integer in [0, " +
                                              std::to_string(vertices) + ")");
        }
      }
    }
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
