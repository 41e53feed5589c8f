#include "sim/mesh_topology.hpp"

#include <algorithm>
#include <numeric>

namespace sim {

namespace {

// Union-find whose root is always the smallest index of its set (so results do not depend on the
// order of the unions).
struct MinUnionFind {
  std::vector<uint32_t> parent;
  explicit MinUnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent[b] = a;
    else parent[a] = b;
  }
};

// One directed use of an undirected edge {lo, hi} by corner `corner` of triangle `tri`.
struct EdgeUse {
  uint32_t lo, hi, tri;
  uint8_t corner;   // the edge runs from corner to corner + 1
  bool forward;     // lo -> hi in the triangle's order
};

}  // namespace

int MeshTopology::genus() const {
  if (components != 1 || !orientable || !manifold()) return -1;
  const long twice = 2 - euler - static_cast<long>(boundary_loops);
  return twice >= 0 && twice % 2 == 0 ? static_cast<int>(twice / 2) : -1;
}

MeshTopology analyze_topology(const TriMesh& m) {
  MeshTopology t;
  const size_t nv = m.vertices.size(), nf = m.triangles.size();
  t.faces = nf;
  std::vector<uint8_t> used(nv, 0);
  for (const Tri& f : m.triangles)
    for (uint32_t v : f) used[v] = 1;
  for (uint8_t u : used) (u ? t.vertices : t.unreferenced_vertices) += 1;

  std::vector<EdgeUse> uses;
  uses.reserve(3 * nf);
  for (uint32_t f = 0; f < nf; ++f) {
    const Tri& tr = m.triangles[f];
    if (tr[0] == tr[1] || tr[1] == tr[2] || tr[2] == tr[0]) ++t.degenerate_triangles;
    for (uint8_t c = 0; c < 3; ++c) {
      const uint32_t a = tr[c], b = tr[(c + 1) % 3];
      if (a == b) continue;
      uses.push_back({std::min(a, b), std::max(a, b), f, c, a < b});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    if (x.lo != y.lo) return x.lo < y.lo;
    if (x.hi != y.hi) return x.hi < y.hi;
    if (x.tri != y.tri) return x.tri < y.tri;
    return x.corner < y.corner;
  });

  MinUnionFind corners(3 * nf), boundary(nv), parts(nv);
  // Triangles sharing a two-use edge, for the orientation search: (tri, other tri, same direction).
  std::vector<std::vector<std::pair<uint32_t, bool>>> adjacent(nf);
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
    ++t.edges;
    const size_t n = j - i;
    if (n == 1) {
      ++t.boundary_edges;
      boundary.unite(uses[i].lo, uses[i].hi);
    } else if (n == 2) {
      const EdgeUse &e1 = uses[i], &e2 = uses[i + 1];
      const bool same = e1.forward == e2.forward;
      if (same) ++t.misoriented_edges;
      adjacent[e1.tri].push_back({e2.tri, same});
      adjacent[e2.tri].push_back({e1.tri, same});
      // The corners at lo (and at hi) of the two triangles belong to one fan piece.
      auto corner_of = [&](const EdgeUse& e, uint32_t v) {
        const Tri& tr = m.triangles[e.tri];
        for (uint32_t c = 0; c < 3; ++c)
          if (tr[c] == v) return 3 * e.tri + c;
        return 3 * e.tri;
      };
      corners.unite(corner_of(e1, e1.lo), corner_of(e2, e1.lo));
      corners.unite(corner_of(e1, e1.hi), corner_of(e2, e1.hi));
    } else {
      ++t.nonmanifold_edges;
    }
    i = j;
  }
  t.euler = static_cast<long>(t.vertices) - static_cast<long>(t.edges) + static_cast<long>(t.faces);

  // Boundary loops: components of the boundary-edge graph.
  std::vector<uint8_t> on_boundary(nv, 0);
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
    if (j - i == 1) on_boundary[uses[i].lo] = on_boundary[uses[i].hi] = 1;
    i = j;
  }
  for (uint32_t v = 0; v < nv; ++v)
    if (on_boundary[v] && boundary.find(v) == v) ++t.boundary_loops;

  // Fan pieces per vertex: distinct corner roots.
  std::vector<std::pair<uint32_t, uint32_t>> vr;  // (vertex, corner root)
  vr.reserve(3 * nf);
  for (uint32_t f = 0; f < nf; ++f)
    for (uint32_t c = 0; c < 3; ++c) vr.push_back({m.triangles[f][c], corners.find(3 * f + c)});
  std::sort(vr.begin(), vr.end());
  vr.erase(std::unique(vr.begin(), vr.end()), vr.end());
  for (size_t i = 0; i < vr.size();) {
    size_t j = i;
    while (j < vr.size() && vr[j].first == vr[i].first) ++j;
    if (j - i > 1) ++t.nonmanifold_vertices;
    i = j;
  }

  // Components over shared vertices.
  for (const Tri& f : m.triangles) {
    parts.unite(f[0], f[1]);
    parts.unite(f[1], f[2]);
  }
  for (uint32_t v = 0; v < nv; ++v)
    if (used[v] && parts.find(v) == v) ++t.components;

  // Orientability: two-colour the triangles by "flipped or not" so that every shared edge is
  // traversed in opposite directions.
  t.orientable = t.edge_manifold();
  if (t.orientable) {
    std::vector<int8_t> flip(nf, -1);
    std::vector<uint32_t> queue;
    for (uint32_t seed = 0; seed < nf && t.orientable; ++seed) {
      if (flip[seed] >= 0) continue;
      flip[seed] = 0;
      queue.assign(1, seed);
      for (size_t q = 0; q < queue.size() && t.orientable; ++q) {
        const uint32_t f = queue[q];
        for (const auto& [g, same] : adjacent[f]) {
          const int8_t want = static_cast<int8_t>(same ? 1 - flip[f] : flip[f]);
          if (flip[g] < 0) {
            flip[g] = want;
            queue.push_back(g);
          } else if (flip[g] != want) {
            t.orientable = false;
            break;
          }
        }
      }
    }
  }
  return t;
}

std::vector<uint32_t> weld_map(const std::vector<Vec3>& positions, double tol) {
  const uint32_t n = static_cast<uint32_t>(positions.size());
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return positions[a].x != positions[b].x ? positions[a].x < positions[b].x : a < b;
  });
  MinUnionFind uf(n);
  const double tol2 = tol * tol;
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3& p = positions[order[i]];
    for (uint32_t j = i + 1; j < n && positions[order[j]].x - p.x <= tol; ++j)
      if (norm2(positions[order[j]] - p) <= tol2) uf.unite(order[i], order[j]);
  }
  std::vector<uint32_t> map(n);
  for (uint32_t v = 0; v < n; ++v) map[v] = uf.find(v);
  return map;
}

TriMesh weld_vertices(const TriMesh& m, double tol) {
  const std::vector<uint32_t> map = weld_map(m.vertices, tol);
  TriMesh out;
  out.vertices = m.vertices;
  out.triangles.reserve(m.triangles.size());
  for (const Tri& f : m.triangles) out.triangles.push_back({map[f[0]], map[f[1]], map[f[2]]});
  return out;
}

TriMesh concatenate(const std::vector<const TriMesh*>& meshes) {
  TriMesh out;
  for (const TriMesh* m : meshes) {
    const uint32_t base = static_cast<uint32_t>(out.vertices.size());
    out.vertices.insert(out.vertices.end(), m->vertices.begin(), m->vertices.end());
    for (const Tri& f : m->triangles) out.triangles.push_back({f[0] + base, f[1] + base, f[2] + base});
  }
  return out;
}

}  // namespace sim
