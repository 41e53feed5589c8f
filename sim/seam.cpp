// The seam: where each seam parameter t sits (a seam quad, or the cube near the split end), the
// merge of the two limbs' parameters, and the conforming seam (each limb's seam edges split at the
// other limb's seam points, so the two meshes share every seam position: watertight, no
// T-junctions, and coincident in motion because the shared points have identical bindings).
#include <algorithm>
#include <tuple>

#include "sim/skinning.hpp"
#include "sim/split_join.hpp"

namespace sim::sj {

namespace {
constexpr double kConverge = 0.05;  // fraction of the slit in the partially split quad
constexpr double kBand = 0.1;       // half-width of the band, in the cube's v (x 0.5)
}  // namespace

Binding seam_binding(const State& s, const Cut& cut, const SeamElements& se, SeamSide side, double t) {
  Binding b;
  b.h = 0;
  if (se.Lc >= 2 && t < se.Lc - 1) {
    const int row = std::clamp(static_cast<int>(t), 0, se.Lc - 2);
    b.kind = BindKind::Quad;
    b.element = se.quad[side][row];
    b.u = std::clamp(t - row, 0.0, 1.0);
    b.v = 0.5;
    if (!cut.seam_at_cut) return b;
    // Centre of the four cut particles, layer row and row + 1, at u.
    const LimbLayout &A = *cut.lay[0], &B = *cut.lay[1];
    auto centre = [&](int i) {
      return (s.x[A.particle(i, cut.jc[0])] + s.x[A.particle(i, cut.jc[0] + 1)] + s.x[B.particle(i, cut.jc[1])] +
              s.x[B.particle(i, cut.jc[1] + 1)]) *
             0.25;
    };
    const Vec3 target = centre(row) * (1 - b.u) + centre(row + 1) * b.u;
    const Vec3 w = skin_vertex(s, b);  // h = 0: the point on the seam quad
    const std::array<uint32_t, 4>& p = s.quads[b.element].p;
    // Normal of the triangle skin_vertex uses at (u, 0.5), as in skinning.cpp's Algorithm 1.
    const Vec3 n = b.u + b.v <= 1 ? cross(s.x[p[1]] - s.x[p[0]], s.x[p[3]] - s.x[p[0]])
                                  : cross(s.x[p[3]] - s.x[p[2]], s.x[p[1]] - s.x[p[2]]);
    if (norm(n) > 0) b.h = dot(target - w, normalized(n));
    return b;
  }
  // Between the last cut layer and the split end the two seams run through the cube's virtual
  // joined quad. At u = 0 they continue the seam quads (v = 1 top, v = 0 bottom: the seam links'
  // midpoints); within the first kConverge of the slit they close in to a band of kBand around the
  // mid line v = 0.5 (the middle between the two limbs' cut lines, where the limbs' walls stay in
  // the partially split quads), and the band closes linearly at the split end (end_u, 0.5). A seam
  // that stayed at the seam links' midpoints along the slit would fold the walls' triangles back
  // over themselves there; a band of zero width would merge the two seams.
  const double u = std::clamp(t - (se.Lc - 1), 0.0, se.end_u);
  const double w = u / se.end_u;
  // The seam quads' seam points are at the cut particles' centre (v = 0.5 here) at the last cut
  // layer already, so the band starts there (kConverge is only for a seam that met the links).
  const double lead = se.Lc == 1 || cut.seam_at_cut ? 0.0 : std::max(0.0, 1 - w / kConverge);
  const double g = (1 - w) * (kBand + (1 - kBand) * lead);
  b.kind = BindKind::CubeEnd;
  b.element = se.end_cube;
  b.u = u;
  b.v = side == kTop ? 0.5 + 0.5 * g : 0.5 - 0.5 * g;
  return b;
}

Binding end_binding(const SeamElements& se) {
  Binding b;
  b.kind = BindKind::CubeEnd;
  b.element = se.end_cube;
  b.u = se.end_u;
  b.v = 0.5;
  return b;
}

Binding start_binding(const SeamElements& se) {
  // Closed at layer 0 (capped): the seams start together at the mid point of the four layer-0
  // particles of the cut links (row 0's cube; the end cube itself when L_c = 1).
  Binding b;
  b.kind = BindKind::CubeEnd;
  b.element = se.start_cube >= 0 ? static_cast<uint32_t>(se.start_cube) : se.end_cube;
  b.u = 0;
  b.v = 0.5;
  return b;
}

void merge_seam_params(MeshCut& a, MeshCut& b, JoinStats& st) {
  // (t, limb, k) of every duplicated splitting vertex, sorted; a group starts at its smallest value
  // and takes at most one point of each limb within kSeamParamEps; all take the group's value.
  std::array<MeshCut*, 2> mc{&a, &b};
  std::vector<std::tuple<double, int, size_t>> e;
  for (int l = 0; l < 2; ++l)
    for (size_t k = 0; k + 1 < mc[l]->chain.size(); ++k)
      if (mc[l]->dup[k] != mc[l]->chain[k]) e.emplace_back(mc[l]->seam_t[k], l, k);
  std::sort(e.begin(), e.end());
  double start = 0;
  std::array<bool, 2> in_group{false, false};
  for (size_t i = 0; i < e.size(); ++i) {
    const auto [t, l, k] = e[i];
    if (i > 0 && t - start <= kSeamParamEps && !in_group[l]) {
      mc[l]->seam_t[k] = start;
      in_group[l] = true;
      st.seam_points_merged += 1;
      continue;
    }
    start = t;
    in_group = {false, false};
    in_group[l] = true;
  }
}

namespace {

// Seam vertices of one limb on one side, in order, and their parameters (split end last).
void side_chain(const MeshCut& mc, int limb_side, SeamSide side, std::vector<uint32_t>* verts,
                std::vector<double>* params) {
  const size_t m = mc.chain.size() - 1;
  verts->clear();
  params->clear();
  for (size_t k = 0; k < m; ++k) {
    verts->push_back(side == above_side(limb_side) ? mc.chain[k] : mc.dup[k]);
    params->push_back(mc.seam_t[k]);
  }
  verts->push_back(mc.chain[m]);
  params->push_back(mc.seam_t[m]);
}

// Largest move at firing of one limb's splitting vertices and their duplicates (from where they were
// cut), into max_vertex_shift_mm.
void chain_shifts(const State& s, const SkinnedMesh& M, const MeshCut& c, JoinStats& st) {
  for (size_t k = 0; k < c.chain.size() && k < c.chain_pos.size(); ++k) {
    st.max_vertex_shift_mm =
        std::max(st.max_vertex_shift_mm, 1e3 * norm(skin_vertex(s, M.bindings[c.chain[k]]) - c.chain_pos[k]));
    if (k < c.dup.size())
      st.max_vertex_shift_mm =
          std::max(st.max_vertex_shift_mm, 1e3 * norm(skin_vertex(s, M.bindings[c.dup[k]]) - c.chain_pos[k]));
  }
}

}  // namespace

std::array<std::array<std::vector<uint32_t>, 2>, 2> build_seams(State& s, const Cut& cut, const SeamElements& se,
                                                                 const std::array<MeshCut, 2>& mc, bool conform,
                                                                 JoinStats& st) {
  std::array<std::array<std::vector<uint32_t>, 2>, 2> out;
  for (int l = 0; l < 2; ++l) {
    if (!cut.has_mesh[l] || mc[l].chain.empty()) continue;
    SkinnedMesh& M = s.meshes[cut.limb[l]];
    const int o = 1 - l;
    // The other limb's seam points (its duplicated splitting vertices: both of its sides carry them).
    std::vector<double> other;
    if (conform && cut.has_mesh[o])
      for (size_t k = 0; k + 1 < mc[o].chain.size(); ++k)
        if (mc[o].dup[k] != mc[o].chain[k]) other.push_back(mc[o].seam_t[k]);
    for (SeamSide side : {kTop, kBottom}) {
      std::vector<uint32_t> verts;
      std::vector<double> params;
      side_chain(mc[l], l, side, &verts, &params);
      std::vector<uint32_t>& seam = out[l][side];
      size_t next_other = 0;
      for (size_t k = 0; k < verts.size(); ++k) {
        seam.push_back(verts[k]);
        if (k + 1 == verts.size()) break;
        std::vector<double> ins;
        while (next_other < other.size() && other[next_other] <= params[k]) ++next_other;
        while (next_other < other.size() && other[next_other] < params[k + 1]) ins.push_back(other[next_other++]);
        if (ins.empty()) continue;
        // The one triangle on this side holding the seam edge (verts[k], verts[k + 1]).
        const uint32_t a0 = verts[k], b0 = verts[k + 1];
        int64_t tri = -1;
        int corner = 0;
        for (uint32_t f : mc[l].chain_tris[k]) {
          const Tri& t = M.triangles[f];
          for (int c = 0; c < 3; ++c)
            if ((t[c] == a0 && t[(c + 1) % 3] == b0) || (t[c] == b0 && t[(c + 1) % 3] == a0)) {
              tri = f;
              corner = c;
            }
          if (tri >= 0) break;
        }
        if (tri < 0) continue;  // not an edge of this mesh (cannot happen on a manifold mesh)
        const Tri t = M.triangles[tri];
        const uint32_t a = t[corner], b = t[(corner + 1) % 3], x = t[(corner + 2) % 3];
        std::vector<uint32_t> pts;  // from a to b
        pts.push_back(a);
        std::vector<uint32_t> created;
        for (double q : ins) {
          created.push_back(static_cast<uint32_t>(M.bindings.size()));
          M.bindings.push_back(seam_binding(s, cut, se, side, q));
          st.vertices_inserted[l] += 1;
        }
        if (a == a0) pts.insert(pts.end(), created.begin(), created.end());
        else pts.insert(pts.end(), created.rbegin(), created.rend());
        pts.push_back(b);
        M.triangles[tri] = {pts[0], pts[1], x};
        for (size_t i = 1; i + 1 < pts.size(); ++i) {
          M.triangles.push_back({pts[i], pts[i + 1], x});
          st.triangles_added[l] += 1;
        }
        seam.insert(seam.end(), created.begin(), created.end());
        // Inserted vertices: from the point of the seam edge at their parameter, at firing.
        const size_t kb = std::min(k + 1, mc[l].chain_pos.size() - 1);
        const double span = params[k + 1] - params[k];
        for (size_t c = 0; c < created.size(); ++c) {
          const double w = span > 0 ? (ins[c] - params[k]) / span : 0.0;
          const Vec3 before = mc[l].chain_pos[k] + (mc[l].chain_pos[kb] - mc[l].chain_pos[k]) * w;
          st.max_vertex_shift_mm =
              std::max(st.max_vertex_shift_mm, 1e3 * norm(skin_vertex(s, M.bindings[created[c]]) - before));
        }
      }
    }
    chain_shifts(s, M, mc[l], st);
  }
  st.max_vertex_shift_mm = std::max(st.max_vertex_shift_mm, st.max_shift_mm);
  return out;
}

namespace {

bool same_binding(const Binding& a, const Binding& b) {
  return a.kind == b.kind && a.element == b.element && a.u == b.u && a.v == b.v && a.h == b.h;
}

}  // namespace

std::array<std::array<std::vector<uint32_t>, 2>, 2> build_bridge(State& s, const Cut& cut,
                                                                  const std::array<MeshCut, 2>& mc,
                                                                  std::array<std::vector<uint32_t>, 2>* copies,
                                                                  JoinStats& st) {
  std::array<std::array<std::vector<uint32_t>, 2>, 2> out;
  std::array<std::array<std::vector<double>, 2>, 2> param;
  for (int l = 0; l < 2; ++l)
    if (cut.has_mesh[l] && !mc[l].chain.empty())
      for (SeamSide side : {kTop, kBottom}) side_chain(mc[l], l, side, &out[l][side], &param[l][side]);
  for (int l = 0; l < 2; ++l)
    if (cut.has_mesh[l]) chain_shifts(s, s.meshes[cut.limb[l]], mc[l], st);
  st.max_vertex_shift_mm = std::max(st.max_vertex_shift_mm, st.max_shift_mm);
  if (!(cut.has_mesh[0] && cut.has_mesh[1]) || mc[0].chain.size() < 2 || mc[1].chain.size() < 2) return out;

  SkinnedMesh& MA = s.meshes[cut.limb[0]];
  const SkinnedMesh& MB = s.meshes[cut.limb[1]];
  // B's seam vertices in A's mesh: a copy bound as B's vertex (so it coincides with it in every
  // state), or A's own vertex where both are bound to the same point (a closed start, an end on the
  // cube): one shared vertex, not a zero-length edge.
  std::vector<int64_t> copy_of(MB.bindings.size(), -1);
  for (SeamSide side : {kTop, kBottom}) {
    const std::vector<uint32_t>& a = out[0][side];
    const std::vector<double>& pa = param[0][side];
    const std::vector<double>& pb = param[1][side];
    std::vector<uint32_t> b;
    for (uint32_t vb : out[1][side]) {
      if (copy_of[vb] < 0) {
        const Binding& bb = MB.bindings[vb];
        if (same_binding(bb, MA.bindings[a.front()])) {
          copy_of[vb] = a.front();
        } else if (same_binding(bb, MA.bindings[a.back()])) {
          copy_of[vb] = a.back();
        } else {
          copy_of[vb] = static_cast<int64_t>(MA.bindings.size());
          MA.bindings.push_back(bb);
          st.vertices_inserted[0] += 1;
        }
      }
      b.push_back(static_cast<uint32_t>(copy_of[vb]));
    }
    (*copies)[side] = b;
    // A strip between a (A's seam edge on this side) and b (B's), zipped by the seam parameter t.
    // Orientation (outward normals): A's top-side copies have their wall on the right of the path
    // towards larger t (seen from outside), so the strip runs A forward and B backward on the top
    // seam, and the other way round on the bottom seam.
    const bool top = side == kTop;
    auto emit = [&](uint32_t x, uint32_t y, uint32_t z) {
      MA.triangles.push_back(top ? Tri{x, y, z} : Tri{x, z, y});
      st.triangles_added[0] += 1;
    };
    const bool shared_start = a.front() == b.front(), shared_end = a.back() == b.back();
    size_t i = 0, j = 0;
    const size_t ia = a.size() - 1 - (shared_end ? 1 : 0), jb = b.size() - 1 - (shared_end ? 1 : 0);
    if (shared_start) {
      if (ia < 1 || jb < 1) continue;  // both cut edges are one edge between the shared points
      emit(a[0], a[1], b[1]);
      i = j = 1;
    }
    while (i < ia || j < jb) {
      const bool adv_a = j >= jb || (i < ia && pa[i + 1] <= pb[j + 1]);
      if (adv_a) {
        emit(a[i], a[i + 1], b[j]);
        ++i;
      } else {
        emit(a[i], b[j + 1], b[j]);
        ++j;
      }
    }
    if (shared_end && !(a[i] == b[j])) emit(a[i], a.back(), b[j]);
  }
  return out;
}

}  // namespace sim::sj
