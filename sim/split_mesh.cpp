// Split of one limb's skinned mesh (paper 4.2.1): the splitting vertices along v = 0.5 of the cut
// quads, above/below labels of their triangles, duplicates for the below triangles, and the side of
// every other vertex bound to a removed quad. See sim/split_join.hpp for the conventions.
#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/skinning.hpp"
#include "sim/split_join.hpp"

namespace sim::sj {

namespace {

// Splitting vertices stay within this lateral distance of the line (in quad widths; the strip is
// the cut column and its two neighbours, for meshes about as coarse as the grid).
constexpr double kMaxLateral = 0.95;

double sq(double x) { return x * x; }

// A vertex bound to Q(row, jc + dj), row in [0, L_c - 1], dj in {-1, 0, 1}.
struct StripVertex {
  uint32_t vert;
  double t, v, h;  // v across in the cut column's frame: dj + v (the line is v = 0.5)
  int row, dj;
  bool removed() const { return dj == 0 && full_row; }
  bool full_row;   // row <= L_c - 2 (a fully split row)
};

struct Strip {
  std::vector<int32_t> of_vertex;  // vertex -> strip index, -1 if not a strip vertex
  std::vector<StripVertex> sv;
  std::vector<uint32_t> inc_start, inc;  // CSR: triangles incident to each strip vertex
};

Strip collect_strip(const SkinnedMesh& M, const LimbLayout& lay, int jc, int Lc) {
  Strip st;
  const size_t V = M.bindings.size();
  const uint32_t C = static_cast<uint32_t>(lay.per_layer);
  st.of_vertex.assign(V, -1);
  for (uint32_t i = 0; i < V; ++i) {
    const Binding& b = M.bindings[i];
    if (b.kind != BindKind::Quad || b.element < lay.first_quad || b.element >= lay.first_quad + lay.quad_count())
      continue;
    const uint32_t local = b.element - lay.first_quad;
    const int row = static_cast<int>(local / C), j = static_cast<int>(local % C);
    int dj = ((j - jc) % static_cast<int>(C) + static_cast<int>(C)) % static_cast<int>(C);
    if (2 * dj >= static_cast<int>(C)) dj -= static_cast<int>(C);
    if (dj < -1 || dj > 1 || row >= Lc) continue;
    st.of_vertex[i] = static_cast<int32_t>(st.sv.size());
    st.sv.push_back({i, row + b.u, dj + b.v, b.h, row, dj, row <= Lc - 2});
  }
  // Incidence for strip vertices only: one pass to count, one to fill.
  st.inc_start.assign(st.sv.size() + 1, 0);
  for (const Tri& f : M.triangles)
    for (uint32_t c : f)
      if (st.of_vertex[c] >= 0) st.inc_start[st.of_vertex[c] + 1] += 1;
  for (size_t k = 0; k < st.sv.size(); ++k) st.inc_start[k + 1] += st.inc_start[k];
  st.inc.resize(st.inc_start.back());
  std::vector<uint32_t> fill(st.inc_start.begin(), st.inc_start.end() - 1);
  for (uint32_t f = 0; f < M.triangles.size(); ++f)
    for (uint32_t c : M.triangles[f])
      if (st.of_vertex[c] >= 0) st.inc[fill[st.of_vertex[c]]++] = f;
  return st;
}

// Triangle f rotated so that it starts at x: (x, a, b).
bool rotate_to(const Tri& f, uint32_t x, uint32_t* a, uint32_t* b) {
  for (int c = 0; c < 3; ++c)
    if (f[c] == x) {
      *a = f[(c + 1) % 3];
      *b = f[(c + 2) % 3];
      return true;
    }
  return false;
}

bool has(const Tri& f, uint32_t x) { return f[0] == x || f[1] == x || f[2] == x; }

class Splitter {
 public:
  Splitter(State& s, const Cut& cut, int side)
      : s_(s), cut_(cut), side_(side), lay_(*cut.lay[side]), M_(s.meshes[cut.limb[side]]),
        jc_(cut.jc[side]), st_(collect_strip(M_, lay_, jc_, cut.Lc)) {
    wu_ = lay_.layer_spacing > 0 ? lay_.layer_spacing : 1;
    wv_ = norm(s.x[lay_.particle(0, jc_ + 1)] - s.x[lay_.particle(0, jc_)]);
    if (!(wv_ > 0)) wv_ = 1;
    boundary_.assign(st_.sv.size(), -1);
  }

  MeshCut run(SplitStats& stats);

 private:
  const StripVertex& sv(uint32_t vert) const { return st_.sv[st_.of_vertex[vert]]; }
  bool strip(uint32_t vert) const { return st_.of_vertex[vert] >= 0; }
  // Triangles incident to a strip vertex.
  std::pair<const uint32_t*, const uint32_t*> tris(uint32_t vert) const {
    const int32_t k = st_.of_vertex[vert];
    return {st_.inc.data() + st_.inc_start[k], st_.inc.data() + st_.inc_start[k + 1]};
  }
  bool is_boundary(uint32_t vert);
  bool forms_triangle(uint32_t a, uint32_t b, uint32_t c) const;
  std::vector<uint32_t> neighbours(uint32_t vert) const;
  void walk(MeshCut& mc, SplitStats& stats);
  bool label_fan(const MeshCut& mc, size_t k, std::vector<int8_t>& label);
  void label_by_v(const MeshCut& mc, size_t k, std::vector<int8_t>& label) const;
  double lateral(uint32_t vert) const;  // strip coordinate across: (j - jc) + v - 0.5, 0 if not bound here
  double chain_lateral_at(const MeshCut& mc, double t) const;

  State& s_;
  const Cut& cut_;
  int side_;
  const LimbLayout& lay_;
  SkinnedMesh& M_;
  int jc_;
  Strip st_;
  double wu_ = 1, wv_ = 1;
  std::vector<int8_t> boundary_;
  std::vector<int32_t> chain_index_;  // vertex -> k on the chain, -1
};

bool Splitter::is_boundary(uint32_t vert) {
  int8_t& b = boundary_[st_.of_vertex[vert]];
  if (b >= 0) return b;
  // Interior iff every outgoing fan edge (x -> a) is some triangle's incoming edge (b -> x).
  std::vector<uint32_t> outs, ins;
  const auto [lo, hi] = tris(vert);
  for (const uint32_t* f = lo; f != hi; ++f) {
    uint32_t a, c;
    if (!rotate_to(M_.triangles[*f], vert, &a, &c)) continue;
    outs.push_back(a);
    ins.push_back(c);
  }
  std::sort(outs.begin(), outs.end());
  std::sort(ins.begin(), ins.end());
  b = outs != ins || outs.empty();
  return b;
}

bool Splitter::forms_triangle(uint32_t a, uint32_t b, uint32_t c) const {
  const auto [lo, hi] = tris(b);
  for (const uint32_t* f = lo; f != hi; ++f)
    if (has(M_.triangles[*f], a) && has(M_.triangles[*f], c)) return true;
  return false;
}

std::vector<uint32_t> Splitter::neighbours(uint32_t vert) const {
  std::vector<uint32_t> n;
  const auto [lo, hi] = tris(vert);
  for (const uint32_t* f = lo; f != hi; ++f)
    for (uint32_t c : M_.triangles[*f])
      if (c != vert) n.push_back(c);
  std::sort(n.begin(), n.end());
  n.erase(std::unique(n.begin(), n.end()), n.end());
  return n;
}

// The splitting vertices: paper 4.2.1 conditions (1)-(3), strictly advancing in t.
void Splitter::walk(MeshCut& mc, SplitStats& stats) {
  const double t_end = cut_.t_end();
  const double first_row_end = std::min(1.0, t_end);
  // Start: the vertex nearest the line's start (t = 0, v = 0.5); a vertex on the mesh boundary wins
  // over interior ones when the mesh is open at layer 0, so that the cut opens the end.
  int64_t best = -1, best_open = -1;
  double cost = std::numeric_limits<double>::infinity(), cost_open = cost;
  for (const StripVertex& x : st_.sv) {
    if (x.t > first_row_end || std::fabs(x.v - 0.5) >= kMaxLateral) continue;
    const double c = sq((x.v - 0.5) * wv_) + sq(x.t * wu_) + sq(x.h);
    if (c < cost) {
      cost = c;
      best = x.vert;
    }
    if (c < cost_open && is_boundary(x.vert)) {
      cost_open = c;
      best_open = x.vert;
    }
  }
  if (best_open >= 0) best = best_open;
  if (best < 0) return;
  mc.start_duplicated = best_open >= 0;
  stats.open_start[side_] = mc.start_duplicated;
  chain_index_.assign(M_.bindings.size(), -1);
  auto push = [&](uint32_t vert) {
    chain_index_[vert] = static_cast<int32_t>(mc.chain.size());
    mc.chain.push_back(vert);
    mc.t.push_back(sv(vert).t);
    mc.v.push_back(sv(vert).v);
    mc.chain_pos.push_back(skin_vertex(s_, M_.bindings[vert]));
  };
  push(static_cast<uint32_t>(best));

  // Candidates after cur: strip vertices not yet used, ahead in t, off the boundary, and not closing
  // a triangle with the previous two. Within the segment the nearest to the line wins (ties: the
  // smaller t, then the smaller index, as neighbours come sorted).
  auto candidate = [&](uint32_t cur, uint32_t n) {
    if (!strip(n) || chain_index_[n] >= 0) return false;
    const StripVertex& x = sv(n);
    if (!(x.t > sv(cur).t + kSeamParamEps) || std::fabs(x.v - 0.5) >= kMaxLateral) return false;
    if (is_boundary(n)) return false;
    if (mc.chain.size() >= 2 && forms_triangle(mc.chain[mc.chain.size() - 2], cur, n)) return false;
    return true;
  };
  for (;;) {
    const uint32_t cur = mc.chain.back();
    if (sv(cur).t >= t_end - kSeamParamEps) break;
    int64_t next = -1;
    double d = 0, tn = 0;
    for (uint32_t n : neighbours(cur)) {
      if (!candidate(cur, n) || sv(n).t > t_end) continue;
      const double dn = std::fabs(sv(n).v - 0.5);
      if (next < 0 || dn < d || (dn == d && sv(n).t < tn)) {
        next = n;
        d = dn;
        tn = sv(n).t;
      }
    }
    if (next < 0) break;
    push(static_cast<uint32_t>(next));
  }
  // The path must end in the partially split quad's row (where the split end is) and have at least
  // one duplicated vertex (a slit of one edge between two shared vertices cannot open). On a mesh
  // too coarse for that inside the segment, take the next vertices nearest the end point.
  const size_t min_len = mc.start_duplicated ? 2 : 3;
  for (int extra = 0; extra < 2; ++extra) {
    if (sv(mc.chain.back()).t >= cut_.Lc - 1 && mc.chain.size() >= min_len) break;
    const uint32_t cur = mc.chain.back();
    int64_t next = -1;
    double d = 0;
    for (uint32_t n : neighbours(cur)) {
      if (!candidate(cur, n)) continue;
      const double dn = sq((sv(n).v - 0.5) * wv_) + sq((sv(n).t - t_end) * wu_);
      if (next < 0 || dn < d) {
        next = n;
        d = dn;
      }
    }
    if (next < 0) break;
    push(static_cast<uint32_t>(next));
  }
  stats.reached_end[side_] = sv(mc.chain.back()).t >= cut_.Lc - 1;
}

double Splitter::lateral(uint32_t vert) const {
  const Binding& b = M_.bindings[vert];
  if (b.kind != BindKind::Quad || b.element < lay_.first_quad || b.element >= lay_.first_quad + lay_.quad_count())
    return 0;
  const int C = lay_.per_layer;
  int dj = static_cast<int>((b.element - lay_.first_quad) % C) - jc_;
  dj = ((dj % C) + C) % C;
  if (2 * dj >= C) dj -= C;
  return dj + b.v - 0.5;
}

double Splitter::chain_lateral_at(const MeshCut& mc, double t) const { return chain_v_at(mc, t) - 0.5; }

// Paper-style fallback for a fan the topological walk cannot split: by the non-splitting
// vertices' position across the path.
void Splitter::label_by_v(const MeshCut& mc, size_t k, std::vector<int8_t>& label) const {
  const auto [lo, hi] = tris(mc.chain[k]);
  for (const uint32_t* f = lo; f != hi; ++f) {
    double sum = 0, tsum = 0;
    int n = 0;
    for (uint32_t c : M_.triangles[*f]) {
      if (chain_index_[c] >= 0) continue;
      sum += lateral(c);
      tsum += strip(c) ? sv(c).t : mc.t[k];
      ++n;
    }
    if (n == 0) continue;
    if (label[*f] == 0) label[*f] = sum / n > chain_lateral_at(mc, tsum / n) ? 1 : -1;
  }
}

// Fan of chain[k] split by the path's edges. Seen from outside, "below" (towards v < 0.5) is on the
// left of the path running towards larger t, i.e. counter-clockwise from the outgoing edge
// (s_k, s_k+1) until the incoming edge (s_k, s_k-1) (or the boundary at an open start).
bool Splitter::label_fan(const MeshCut& mc, size_t k, std::vector<int8_t>& label) {
  const uint32_t x = mc.chain[k], next = mc.chain[k + 1];
  const bool start = k == 0;
  const uint32_t prev = start ? x : mc.chain[k - 1];
  const auto [lo, hi] = tris(x);
  const size_t n = static_cast<size_t>(hi - lo);
  std::vector<uint32_t> fa(n), fb(n);
  for (size_t i = 0; i < n; ++i) rotate_to(M_.triangles[lo[i]], x, &fa[i], &fb[i]);
  auto find_out = [&](uint32_t a) -> int64_t {  // triangle (x, a, .)
    for (size_t i = 0; i < n; ++i)
      if (fa[i] == a) return static_cast<int64_t>(i);
    return -1;
  };
  std::vector<int8_t> below(n, 0);
  int64_t cur = find_out(next);
  if (cur < 0) return false;
  bool ok = false;
  for (size_t steps = 0; cur >= 0 && steps < n; ++steps) {
    below[cur] = 1;
    if (!start && fb[cur] == prev) {
      ok = true;
      break;
    }
    cur = find_out(fb[cur]);
    if (cur >= 0 && below[cur]) break;  // went all the way round without meeting the path
  }
  if (start && cur < 0) ok = true;  // reached the open boundary
  if (!ok) return false;
  for (size_t i = 0; i < n; ++i) {
    const int8_t want = below[i] ? -1 : 1;
    if (label[lo[i]] == 0) label[lo[i]] = want;
  }
  return true;
}

MeshCut Splitter::run(SplitStats& stats) {
  MeshCut mc;
  walk(mc, stats);
  const size_t nchain = mc.chain.size();
  stats.splitting_vertices[side_] = static_cast<int>(nchain);
  if (nchain == 0) {
    // No vertex near the splitting line (a mesh that does not cover the cut): nothing to split, but
    // no vertex may stay bound to a removed quad.
    for (const StripVertex& x : st_.sv)
      if (x.removed()) {
        mc.moved.push_back(x.vert);
        mc.moved_side.push_back(0);
        mc.moved_v.push_back(x.v);
        mc.moved_pos.push_back(skin_vertex(s_, M_.bindings[x.vert]));
      }
    return mc;
  }
  const size_t m = nchain - 1;  // chain[m] is the split end

  // Labels of the triangles around every duplicated splitting vertex.
  std::vector<int8_t> label(M_.triangles.size(), 0);
  for (size_t k = 0; k < m; ++k) {
    if (k == 0 && !mc.start_duplicated) continue;
    if (!label_fan(mc, k, label)) {
      label_by_v(mc, k, label);
      stats.label_fallbacks[side_] += 1;
    }
  }

  // Side of every other vertex bound to a removed quad: from the labelled triangles, then across
  // unlabelled triangles between removed-quad vertices (so the path, not v, decides). Off-surface
  // vertices (a cap centre, |h| beyond half a cell) do not spread a side and are bound again by fit.
  const double off_surface = 0.5 * std::min(wu_, wv_);
  std::vector<int8_t> side(st_.sv.size(), 0);  // 0 unknown, +1 above, -1 below, 2 both
  std::vector<int32_t> queue;
  auto assign = [&](uint32_t vert, int8_t sd) {
    const int32_t ks = st_.of_vertex[vert];
    if (ks < 0 || !st_.sv[ks].full_row || chain_index_[vert] >= 0) return;
    if (side[ks] == 0) {
      side[ks] = sd;
      if (std::fabs(st_.sv[ks].h) <= off_surface) queue.push_back(ks);
    } else if (side[ks] != sd) {
      side[ks] = 2;
    }
  };
  for (size_t k = 0; k < nchain; ++k) {
    const auto [lo, hi] = tris(mc.chain[k]);
    for (const uint32_t* f = lo; f != hi; ++f)
      if (label[*f] != 0)
        for (uint32_t c : M_.triangles[*f]) assign(c, label[*f]);
  }
  for (size_t q = 0; q < queue.size(); ++q) {
    const int32_t ks = queue[q];
    if (side[ks] == 2) continue;
    const auto [lo, hi] = tris(st_.sv[ks].vert);
    for (const uint32_t* f = lo; f != hi; ++f)
      if (label[*f] == 0)
        for (uint32_t c : M_.triangles[*f])
          if (c != st_.sv[ks].vert) assign(c, side[ks]);
  }
  // Moved by the join: every vertex of a removed quad, and the vertices of the neighbouring columns
  // that the path left on the wrong side (below it in column jc + 1, above it in column jc - 1).
  for (size_t ks = 0; ks < st_.sv.size(); ++ks) {
    const StripVertex& x = st_.sv[ks];
    if (!x.full_row || chain_index_[x.vert] >= 0) continue;
    const bool sided = side[ks] == 1 || side[ks] == -1;
    const bool regular = sided && std::fabs(x.h) <= off_surface;
    if (x.dj != 0 && !(regular && side[ks] == (x.dj > 0 ? -1 : 1))) continue;
    mc.moved.push_back(x.vert);
    mc.moved_side.push_back(regular ? side[ks] : 0);
    mc.moved_v.push_back(x.v);
    mc.moved_pos.push_back(skin_vertex(s_, M_.bindings[x.vert]));
  }

  // Duplicates (appended, bound for now like their originals; the join binds them) and the below
  // triangles switched over to them.
  mc.dup.assign(m, 0);
  for (size_t k = 0; k < m; ++k) {
    if (k == 0 && !mc.start_duplicated) {
      mc.dup[k] = mc.chain[k];
      continue;
    }
    mc.dup[k] = static_cast<uint32_t>(M_.bindings.size());
    M_.bindings.push_back(M_.bindings[mc.chain[k]]);
    stats.vertices_duplicated[side_] += 1;
  }
  mc.chain_tris.resize(nchain);
  for (size_t k = 0; k < nchain; ++k) {
    const auto [lo, hi] = tris(mc.chain[k]);
    mc.chain_tris[k].assign(lo, hi);
  }
  for (size_t k = 0; k < m; ++k) {
    if (mc.dup[k] == mc.chain[k]) continue;
    for (uint32_t f : mc.chain_tris[k]) {
      if (label[f] != -1) continue;
      for (uint32_t& c : M_.triangles[f])
        if (c == mc.chain[k]) c = mc.dup[k];
    }
  }
  for (int8_t l : label) stats.triangles_below[side_] += l == -1;

  mc.seam_t = mc.t;
  mc.seam_t[m] = cut_.t_end();
  // The path starts at layer 0 (on the open rim, or at the closed start): its seam point there is
  // t = 0 for both limbs, whatever u the first vertex projects to (on a medial-axis grid the rim
  // lies a hair off the end layer's quads), so the two limbs' seams start at one point.
  if (m > 0) mc.seam_t[0] = 0;
  return mc;
}

}  // namespace

MeshCut split_mesh(State& s, const Cut& cut, int side, SplitStats& st) { return Splitter(s, cut, side).run(st); }

}  // namespace sim::sj
