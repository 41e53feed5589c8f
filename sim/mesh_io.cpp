#include "sim/mesh_io.hpp"

#include <assimp/BaseImporter.h>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/version.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <numeric>
#include <sstream>

#include "sim/budget.hpp"
#include "sim/error.hpp"
#include "sim/input_file.hpp"
#include "sim/mesh_limits.hpp"

namespace sim {

namespace {

constexpr const char* kReadable = "expected .obj, .stl or .ply";
constexpr const char* kWritable = "expected .obj or .ply";

// Lower-case extension of the file name (after the last '.' of the last path component).
std::string extension_of(const std::string& name) {
  const size_t slash = name.find_last_of("/\\");
  const size_t dot = name.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = name.substr(dot + 1);
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

bool readable_extension(const std::string& e) { return e == "obj" || e == "stl" || e == "ply"; }

void check_readable_extension(const std::string& name) {
  const std::string e = extension_of(name);
  if (e.empty()) throw InputError(name, "", std::string("the file name has no extension: ") + kReadable);
  if (!readable_extension(e))
    throw InputError(name, "", "unsupported mesh format \"." + e + "\": " + kReadable);
}

// Leaves only the OBJ, STL and PLY readers registered, so no other parser ever sees our bytes
// (assimp falls back to content sniffing with every registered reader when the hint fails).
void restrict_importers(Assimp::Importer& imp) {
  std::vector<Assimp::BaseImporter*> keep;
  for (const char* e : {"obj", "stl", "ply"}) {
    Assimp::BaseImporter* b = imp.GetImporter(e);
    if (!b) throw std::runtime_error(std::string("assimp was built without the .") + e + " importer");
    keep.push_back(b);
  }
  for (size_t i = imp.GetImporterCount(); i-- > 0;) {
    Assimp::BaseImporter* b = imp.GetImporter(i);
    if (std::find(keep.begin(), keep.end(), b) != keep.end()) continue;
    // UnregisterLoader hands ownership back without deleting.
    if (imp.UnregisterLoader(b) != AI_SUCCESS) throw std::runtime_error("assimp: cannot unregister an importer");
    delete b;
  }
  if (imp.GetImporterCount() != keep.size()) throw std::runtime_error("assimp: importer restriction failed");
}

Vec3 bbox_lo(const std::vector<Vec3>& v) {
  Vec3 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity()};
  for (const Vec3& p : v)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]);
  return lo;
}
Vec3 bbox_hi(const std::vector<Vec3>& v) {
  Vec3 hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
          -std::numeric_limits<double>::infinity()};
  for (const Vec3& p : v)
    for (int k = 0; k < 3; ++k) hi[k] = std::max(hi[k], p[k]);
  return hi;
}

// Keeps only vertices some triangle uses, in their original order.
TriMesh drop_unreferenced(const TriMesh& m) {
  std::vector<uint32_t> map(m.vertices.size(), UINT32_MAX);
  for (const Tri& t : m.triangles)
    for (uint32_t i : t) map[i] = 0;
  TriMesh out;
  for (size_t i = 0; i < m.vertices.size(); ++i)
    if (map[i] == 0) {
      map[i] = static_cast<uint32_t>(out.vertices.size());
      out.vertices.push_back(m.vertices[i]);
    }
  out.triangles.reserve(m.triangles.size());
  for (const Tri& t : m.triangles) out.triangles.push_back({map[t[0]], map[t[1]], map[t[2]]});
  return out;
}

}  // namespace

TriMesh weld(const TriMesh& m, double tol) {
  if (!std::isfinite(tol) || tol < 0) throw InputError("", "weld tolerance", "expected a finite value >= 0");
  const size_t n = m.vertices.size();
  for (size_t i = 0; i < n; ++i)
    if (!finite(m.vertices[i])) throw InputError("", "vertices[" + std::to_string(i) + "]", "non-finite coordinate");
  for (size_t t = 0; t < m.triangles.size(); ++t)
    for (uint32_t i : m.triangles[t])
      if (i >= n) throw InputError("", "triangles[" + std::to_string(t) + "]", "vertex index out of range");

  // rep[i]: the lowest-index vertex i is merged into. Representatives are visited in index order
  // and keep their own coordinates, so the result depends only on the input order.
  std::vector<uint32_t> rep(n, UINT32_MAX);
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  if (tol == 0) {
    auto less = [&](uint32_t a, uint32_t b) {
      const Vec3 &p = m.vertices[a], &q = m.vertices[b];
      if (p.x != q.x) return p.x < q.x;
      if (p.y != q.y) return p.y < q.y;
      if (p.z != q.z) return p.z < q.z;
      return a < b;
    };
    std::sort(order.begin(), order.end(), less);
    for (size_t k = 0; k < n; ++k) {
      const uint32_t i = order[k];
      const bool same = k > 0 && m.vertices[order[k - 1]] == m.vertices[i];
      rep[i] = same ? rep[order[k - 1]] : i;
    }
  } else if (n > 0) {
    // Uniform grid with cells >= tol: any two vertices within tol lie in neighbouring cells. The
    // floor on the cell size keeps cell indices below 2^41 whatever tol is.
    const Vec3 lo = bbox_lo(m.vertices), hi = bbox_hi(m.vertices);
    const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    const double cell = std::max(tol, extent * (1.0 / 1099511627776.0));
    using Key = std::array<int64_t, 3>;
    std::vector<Key> key(n);
    for (size_t i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) key[i][k] = static_cast<int64_t>(std::floor((m.vertices[i][k] - lo[k]) / cell));
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key[a] != key[b] ? key[a] < key[b] : a < b; });
    const double tol2 = tol * tol;
    for (uint32_t i = 0; i < n; ++i) {
      if (rep[i] != UINT32_MAX) continue;
      rep[i] = i;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const Key c{key[i][0] + dx, key[i][1] + dy, key[i][2] + dz};
            auto first = std::lower_bound(order.begin(), order.end(), c, [&](uint32_t a, const Key& k) { return key[a] < k; });
            for (auto it = first; it != order.end() && key[*it] == c; ++it) {
              const uint32_t j = *it;
              if (rep[j] == UINT32_MAX && norm2(m.vertices[j] - m.vertices[i]) <= tol2) rep[j] = i;
            }
          }
    }
  }

  TriMesh out;
  std::vector<uint32_t> index(n, UINT32_MAX);
  for (uint32_t i = 0; i < n; ++i)
    if (rep[i] == i) {
      index[i] = static_cast<uint32_t>(out.vertices.size());
      out.vertices.push_back(m.vertices[i]);
    }
  out.triangles.reserve(m.triangles.size());
  for (const Tri& t : m.triangles) {
    const Tri w{index[rep[t[0]]], index[rep[t[1]]], index[rep[t[2]]]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;  // collapsed by the weld
    out.triangles.push_back(w);
  }
  return out;
}

std::string importer_version() {
  char rev[32];
  std::snprintf(rev, sizeof rev, "%x", aiGetVersionRevision());
  return "assimp " + std::to_string(aiGetVersionMajor()) + "." + std::to_string(aiGetVersionMinor()) + "." +
         std::to_string(aiGetVersionPatch()) + " (revision " + rev + ")";
}

std::vector<std::string> mesh_import_extensions() {
  Assimp::Importer imp;
  restrict_importers(imp);
  std::string list;  // "*.obj;*.ply;..."
  imp.GetExtensionList(list);
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ';')) {
    if (item.rfind("*.", 0) == 0) item = item.substr(2);
    for (char& c : item) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (!item.empty()) out.push_back(item);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

TriMesh load_mesh_from_memory(const std::string& bytes, const std::string& name, double scale) {
  check_readable_extension(name);
  if (!std::isfinite(scale) || scale <= 0) throw InputError(name, "scale", "expected a positive, finite scale");
  if (bytes.empty()) throw InputError(name, "", "the file is empty");
  const std::string ext = extension_of(name);
  check_mesh_limits(bytes, name, ext);  // sizes and declared counts before assimp allocates from them

  Assimp::Importer imp;
  restrict_importers(imp);
  const aiScene* sc = imp.ReadFileFromMemory(bytes.data(), bytes.size(),
                                             aiProcess_Triangulate | aiProcess_JoinIdenticalVertices, ext.c_str());
  if (!sc)
    throw InputError(name, "", "cannot read the file as ." + ext + ": " + clean_importer_message(imp.GetErrorString(), name));

  // All meshes of the file merged, in file order; points and lines are ignored.
  TriMesh raw;
  for (unsigned mi = 0; mi < sc->mNumMeshes; ++mi) {
    const aiMesh* am = sc->mMeshes[mi];
    const uint32_t base = static_cast<uint32_t>(raw.vertices.size());
    for (unsigned vi = 0; vi < am->mNumVertices; ++vi) {
      const aiVector3D& a = am->mVertices[vi];
      const Vec3 p{static_cast<double>(a.x) * scale, static_cast<double>(a.y) * scale, static_cast<double>(a.z) * scale};
      if (!finite(p))
        throw InputError(name, "mesh " + std::to_string(mi) + ", vertex " + std::to_string(vi),
                         "non-finite coordinate");
      raw.vertices.push_back(p);
    }
    for (unsigned fi = 0; fi < am->mNumFaces; ++fi) {
      const aiFace& f = am->mFaces[fi];
      if (f.mNumIndices != 3) continue;
      Tri t{};
      for (int k = 0; k < 3; ++k) {
        if (f.mIndices[k] >= am->mNumVertices)
          throw InputError(name, "mesh " + std::to_string(mi) + ", face " + std::to_string(fi), "vertex index out of range");
        t[k] = base + f.mIndices[k];
      }
      raw.triangles.push_back(t);
    }
  }
  if (raw.triangles.empty()) throw InputError(name, "", "the file holds no triangles");

  // STL repeats every corner: weld what is closer than a millionth of the bounding-box diagonal,
  // far below any real edge, far above float noise (1e-7 relative).
  const Vec3 lo = bbox_lo(raw.vertices), hi = bbox_hi(raw.vertices);
  const double tol = 1e-6 * norm(hi - lo);
  TriMesh out = drop_unreferenced(weld(raw, tol));
  if (out.triangles.empty()) throw InputError(name, "", "the file holds only degenerate triangles");
  return out;
}

TriMesh load_mesh(const std::string& path, double scale) {
  check_readable_extension(path);
  // Regular files only, size-checked before reading (a FIFO, /dev/zero: a message, not a hang).
  return load_mesh_from_memory(read_input_file(path, budget::kMaxMeshFileBytes, "mesh"), path, scale);
}

void save_mesh(const std::string& path, const std::vector<NamedMesh>& meshes, double scale) {
  const std::string ext = extension_of(path);
  // OBJ without a .mtl beside it; PLY as ASCII (readable and diffable; assimp stores floats
  // either way, so binary would not be more exact).
  std::string format;
  if (ext == "obj") format = "objnomtl";
  else if (ext == "ply") format = "ply";
  else throw InputError(path, "", "unsupported output format \"." + ext + "\": " + kWritable);
  if (!std::isfinite(scale) || scale <= 0) throw InputError(path, "scale", "expected a positive, finite scale");
  if (meshes.empty()) throw InputError(path, "meshes", "nothing to write");

  auto scene = std::make_unique<aiScene>();
  scene->mRootNode = new aiNode("root");
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial()};
  const unsigned count = static_cast<unsigned>(meshes.size());
  scene->mNumMeshes = count;
  scene->mMeshes = new aiMesh*[count]();
  scene->mRootNode->mNumChildren = count;
  scene->mRootNode->mChildren = new aiNode*[count]();
  for (unsigned i = 0; i < count; ++i) {
    const std::string field = "meshes[" + std::to_string(i) + "]";
    const TriMesh* m = meshes[i].mesh;
    const size_t nlines = meshes[i].lines ? meshes[i].lines->size() : 0;
    if (!m || m->vertices.empty() || (m->triangles.empty() && nlines == 0)) throw InputError(path, field, "empty mesh");
    // OBJ group names end at white space.
    std::string name = meshes[i].name.empty() ? "mesh" + std::to_string(i) : meshes[i].name;
    for (char& c : name)
      if (std::isspace(static_cast<unsigned char>(c))) c = '_';

    aiMesh* am = new aiMesh();
    scene->mMeshes[i] = am;
    am->mName = aiString(name);
    am->mMaterialIndex = 0;
    am->mPrimitiveTypes = (m->triangles.empty() ? 0u : static_cast<unsigned>(aiPrimitiveType_TRIANGLE)) |
                          (nlines ? static_cast<unsigned>(aiPrimitiveType_LINE) : 0u);
    am->mNumVertices = static_cast<unsigned>(m->vertices.size());
    am->mVertices = new aiVector3D[am->mNumVertices];
    for (size_t v = 0; v < m->vertices.size(); ++v) {
      const Vec3 p = m->vertices[v] * scale;
      if (!finite(p) || std::fabs(p.x) > 3e38 || std::fabs(p.y) > 3e38 || std::fabs(p.z) > 3e38)
        throw InputError(path, field + ".vertices[" + std::to_string(v) + "]", "coordinate not representable");
      am->mVertices[v] = aiVector3D(static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z));
    }
    am->mNumFaces = static_cast<unsigned>(m->triangles.size() + nlines);
    am->mFaces = new aiFace[am->mNumFaces];
    for (size_t e = 0; e < nlines; ++e) {
      aiFace& face = am->mFaces[m->triangles.size() + e];
      face.mNumIndices = 2;
      face.mIndices = new unsigned[2];
      for (int k = 0; k < 2; ++k) {
        if ((*meshes[i].lines)[e][k] >= am->mNumVertices)
          throw InputError(path, field + ".lines[" + std::to_string(e) + "]", "vertex index out of range");
        face.mIndices[k] = (*meshes[i].lines)[e][k];
      }
    }
    for (size_t f = 0; f < m->triangles.size(); ++f) {
      aiFace& face = am->mFaces[f];
      face.mNumIndices = 3;
      face.mIndices = new unsigned[3];
      for (int k = 0; k < 3; ++k) {
        if (m->triangles[f][k] >= am->mNumVertices)
          throw InputError(path, field + ".triangles[" + std::to_string(f) + "]", "vertex index out of range");
        face.mIndices[k] = m->triangles[f][k];
      }
    }
    aiNode* node = new aiNode(name);
    node->mParent = scene->mRootNode;
    scene->mRootNode->mChildren[i] = node;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{i};
  }

  Assimp::Exporter ex;
  const aiExportDataBlob* blob = ex.ExportToBlob(scene.get(), format, 0);
  if (!blob) throw InputError(path, "", std::string("export failed: ") + ex.GetErrorString());

  // Written beside the target and renamed, so a failure never leaves a half-written mesh.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path, "", "cannot open the file for writing");
    out.write(static_cast<const char*>(blob->data), static_cast<std::streamsize>(blob->size));
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw InputError(path, "", "write error");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(path, "", "cannot replace the file: " + ec.message());
  }
}

}  // namespace sim
