// Join of one limb's skinned mesh (paper 4.2.2): the splitting vertices and their duplicates go to
// the seam quads (top / bottom) or through the cube to the split end, the other vertices of removed
// quads follow their side to the seam quad of that side. See sim/split_join.hpp.
#include <algorithm>
#include <utility>

#include "sim/skinning.hpp"
#include "sim/split_join.hpp"

namespace sim::sj {

namespace {

// A sheared vertex stays at least this far (in v) off the seam line on its own side.
constexpr double kSideMargin = 0.01;
// Smallest width (in v) the shear divides by (seam_at_cut = false).
constexpr double kMinWidth = 1e-3;
// Bridged seam: the two edges of the cut start this far apart (m), like the cut of a knife blade, so
// that the slit is open from the instant of firing (its two copies of a splitting vertex are never
// one point, and a weld by position does not close it again).
constexpr double kKerf = 0.1e-3;

// x bound to the seam quad of `side` at row `row` or, if it reproduces x better, at a neighbouring row
// (a strongly folded seam quad cannot hold every point of its own row; ties: the row itself).
Binding seam_fit(const State& s, const SeamElements& se, SeamSide side, int row, const Vec3& x) {
  const int last_row = se.Lc - 2;
  Binding best = fit_to_quad_unclamped(s, se.quad[side][row], x);
  double err = norm(skin_vertex(s, best) - x);
  for (const int r : {row - 1, row + 1}) {
    if (r < 0 || r > last_row) continue;
    const Binding b = fit_to_quad_unclamped(s, se.quad[side][r], x);
    const double e = norm(skin_vertex(s, b) - x);
    if (e < err) {
      best = b;
      err = e;
    }
  }
  return best;
}

// The splitting vertices s_0 .. s_{m-1} and their duplicates onto the two seams: `pair(k)` gives the
// bindings of chain[k] (on the seam of the limb's above side) and of dup[k] (below); a closed start
// (capped, not duplicated) is shared by both seams and both limbs. The split end s_m goes to the
// cube's end point (shared by both limbs) unless `keep_end` and its quad is still alive.
template <class Pair>
void rebind_chain(State& s, const Cut& cut, int side, const SeamElements& se, const MeshCut& mc, bool keep_end,
                  JoinStats& st, Pair&& pair) {
  if (mc.chain.empty()) return;
  SkinnedMesh& M = s.meshes[cut.limb[side]];
  const size_t m = mc.chain.size() - 1;
  for (size_t k = 0; k < m; ++k) {
    if (mc.dup[k] == mc.chain[k]) {
      M.bindings[mc.chain[k]] = start_binding(se);
      st.vertices_remapped[side] += 1;
      continue;
    }
    const auto [above, below] = pair(k);
    M.bindings[mc.chain[k]] = above;
    M.bindings[mc.dup[k]] = below;
    st.vertices_remapped[side] += 2;
  }
  const Binding& e = M.bindings[mc.chain[m]];
  if (!(keep_end && e.kind == BindKind::Quad && s.quads[e.element].alive())) {
    M.bindings[mc.chain[m]] = end_binding(se);
    st.vertices_remapped[side] += 1;
  }
}

// The moved vertices (those of removed quads, and the neighbours the path left on the wrong side) onto
// the seam quad of their side: `to_seam(i, b, row)` gives moved vertex i's binding from its binding b
// at firing (row: the layer row of b's quad). Off-surface or ambiguous ones (side 0) are bound again
// where they are, to the limb's alive quads. Each counts as remapped, with its move at firing.
template <class ToSeam>
void rebind_moved(State& s, const Cut& cut, int side, const MeshCut& mc, JoinStats& st, ToSeam&& to_seam) {
  SkinnedMesh& M = s.meshes[cut.limb[side]];
  const LimbLayout& lay = *cut.lay[side];
  const uint32_t C = static_cast<uint32_t>(lay.per_layer);
  TriMesh refit;
  std::vector<size_t> refit_of;
  for (size_t i = 0; i < mc.moved.size(); ++i) {
    const uint32_t vert = mc.moved[i];
    if (mc.moved_side[i] == 0) {
      refit.vertices.push_back(mc.moved_pos[i]);
      refit_of.push_back(i);
      continue;
    }
    const Binding b = M.bindings[vert];
    const uint32_t row = (b.element - lay.first_quad) / C;
    const Binding nb = to_seam(i, b, row);
    M.bindings[vert] = nb;
    st.vertices_remapped[side] += 1;
    st.max_shift_mm = std::max(st.max_shift_mm, 1e3 * norm(skin_vertex(s, nb) - mc.moved_pos[i]));
  }
  if (!refit.vertices.empty()) {
    const SkinnedMesh fit = bind_mesh(refit, s, lay);
    for (size_t k = 0; k < refit_of.size(); ++k) {
      const size_t i = refit_of[k];
      M.bindings[mc.moved[i]] = fit.bindings[k];
      st.vertices_refit[side] += 1;
      st.vertices_remapped[side] += 1;
      st.max_shift_mm = std::max(st.max_shift_mm, 1e3 * norm(skin_vertex(s, fit.bindings[k]) - mc.moved_pos[i]));
    }
  }
}

// The bridged seam (SplitJoinOptions::bridge): every vertex the join rebinds is bound where it is
// at firing, to the seam quad of its side (the splitting vertices by their own t: the row's seam
// quad, or the last one beyond the last cut layer); the split end keeps its binding to the partially
// split quad. Nothing moves; build_bridge closes the gap between the limbs with new triangles.
void join_mesh_bridged(State& s, const Cut& cut, int side, const SeamElements& se, const MeshCut& mc,
                       JoinStats& st) {
  const LimbLayout& lay = *cut.lay[side];
  const int last_row = se.Lc - 2;
  // The split end stays on its partially split quad; on a path that did not reach that row its quad
  // is gone, and it goes to the cube's end point.
  rebind_chain(s, cut, side, se, mc, /*keep_end=*/true, st, [&](size_t k) {
    const int row = std::clamp(static_cast<int>(mc.t[k]), 0, last_row);
    // The cut's two edges a kerf apart, along the cut link (towards j_c + 1 is above).
    const int r0 = std::clamp(static_cast<int>(mc.t[k]), 0, lay.layers - 2);
    const double w = std::clamp(mc.t[k] - r0, 0.0, 1.0);
    auto link = [&](int i) { return s.x[lay.particle(i, cut.jc[side] + 1)] - s.x[lay.particle(i, cut.jc[side])]; };
    const Vec3 d = link(r0) * (1 - w) + link(r0 + 1) * w;
    const Vec3 e = norm(d) > 0 ? normalized(d) * (0.5 * kKerf) : Vec3{};
    return std::pair{seam_fit(s, se, above_side(side), row, mc.chain_pos[k] + e),
                     seam_fit(s, se, below_side(side), row, mc.chain_pos[k] - e)};
  });
  rebind_moved(s, cut, side, mc, st, [&](size_t i, const Binding&, uint32_t row) {
    const SeamSide sd = mc.moved_side[i] > 0 ? above_side(side) : below_side(side);
    return seam_fit(s, se, sd, std::min(static_cast<int>(row), last_row), mc.moved_pos[i]);
  });
}

// The merged seam (bridge = false): the splitting vertices onto the seams (h = 0: the staple line is
// on the particle surface), the split end to the cube's end point; the moved vertices bound where they
// are at firing to the seam quad of their side (v kept on their half: at least kSideMargin off the
// seam line).
void join_mesh_merged(State& s, const Cut& cut, int side, const SeamElements& se, const MeshCut& mc,
                      JoinStats& st) {
  rebind_chain(s, cut, side, se, mc, /*keep_end=*/false, st, [&](size_t k) {
    return std::pair{seam_binding(s, cut, se, above_side(side), mc.seam_t[k]),
                     seam_binding(s, cut, se, below_side(side), mc.seam_t[k])};
  });
  rebind_moved(s, cut, side, mc, st, [&](size_t i, const Binding& b, uint32_t row) {
    if (!cut.seam_at_cut) {
      // The shear maps [path, 1] onto [0.5, 1] above and [0, path] onto [0, 0.5] below (v in the cut
      // column's frame, at the vertex's own t); u and h are kept.
      const double f = chain_v_at(mc, row + b.u), x = mc.moved_v[i];
      Binding nb = b;
      double v, lo, hi;
      if (mc.moved_side[i] > 0) {
        nb.element = se.quad[above_side(side)][row];
        v = 1 - (1 - x) * 0.5 / std::max(1 - f, kMinWidth);
        lo = 0.5 + kSideMargin;
        hi = 1;
      } else {
        nb.element = se.quad[below_side(side)][row];
        v = x * 0.5 / std::max(f, kMinWidth);
        lo = 0;
        hi = 0.5 - kSideMargin;
      }
      if (v < lo || v > hi) st.vertices_clamped[side] += 1;
      nb.v = std::clamp(v, lo, hi);
      nb.u = std::clamp(nb.u, 0.0, 1.0);
      return nb;
    }
    // Bound where it is at firing to the seam quad of its side (the half of it on that side): the
    // seam quads stand across the gap between the limbs, at right angles to the walls, so a wall
    // vertex between the cut line and the kept particle is reached by the normal offset h.
    const bool above = mc.moved_side[i] > 0;
    const uint32_t q = se.quad[above ? above_side(side) : below_side(side)][row];
    const Binding nb = above ? fit_to_quad(s, q, mc.moved_pos[i], 0.5 + kSideMargin, 1.0)
                             : fit_to_quad(s, q, mc.moved_pos[i], 0.0, 0.5 - kSideMargin);
    if (nb.v == (above ? 0.5 + kSideMargin : 0.5 - kSideMargin)) st.vertices_clamped[side] += 1;
    return nb;
  });
}

}  // namespace

double chain_v_at(const MeshCut& mc, double t) {
  if (mc.t.empty()) return 0.5;
  if (t <= mc.t.front()) return mc.v.front();
  const auto it = std::lower_bound(mc.t.begin(), mc.t.end(), t);
  if (it == mc.t.end()) return mc.v.back();
  const size_t k = static_cast<size_t>(it - mc.t.begin());
  if (*it == t) return mc.v[k];
  const double w = (t - mc.t[k - 1]) / (mc.t[k] - mc.t[k - 1]);
  return (1 - w) * mc.v[k - 1] + w * mc.v[k];
}

void join_mesh(State& s, const Cut& cut, int side, const SeamElements& se, const MeshCut& mc, JoinStats& st) {
  if (cut.bridge) join_mesh_bridged(s, cut, side, se, mc, st);
  else join_mesh_merged(s, cut, side, se, mc, st);
}

}  // namespace sim::sj
