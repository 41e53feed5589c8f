// Split and join on the grid-linked particles (paper 4.1), the request check, and the driver that
// runs the whole operation (split_and_join) and reports it as events. See sim/split_join.hpp.
#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "sim/bending.hpp"
#include "sim/shear.hpp"
#include "sim/split_join.hpp"

namespace sim {
namespace sj {

namespace {

// Index of the in-layer link owned by p(i, j0) of ring r, for the layers [0, rows) of one limb:
// [(i * C + j0) * K + r - 1], -1 where the grid has no such link. One pass over the limb's links, so
// it does not depend on the construction order.
std::vector<int64_t> in_layer_links(const State& s, const LimbLayout& lay, int rows) {
  const int C = lay.per_layer, K = lay.rings;
  std::vector<int64_t> idx(static_cast<size_t>(rows) * C * K, -1);
  const uint32_t lo = lay.first_particle, hi = lo + lay.particle_count();
  for (uint32_t li = lay.first_link; li < lay.first_link + lay.link_count && li < s.links.size(); ++li) {
    const Link& l = s.links[li];
    if (l.kind != LinkKind::InLayer || l.a < lo || l.a >= hi || l.ring < 1 || l.ring > K) continue;
    const uint32_t local = l.a - lo;
    const int i = static_cast<int>(local / C), j = static_cast<int>(local % C);
    if (i >= rows) continue;
    if (l.b != lay.particle(i, j + l.ring)) continue;
    idx[(static_cast<size_t>(i) * C + j) * K + l.ring - 1] = li;
  }
  return idx;
}

// Calls fn(link index, layer, ring) for every in-layer link of layers [0, Lc) crossed by the cut
// between jc and jc + 1, layer by layer, ring by ring, owner j ascending around the window.
template <class Fn>
void for_each_cut_link(const std::vector<int64_t>& idx, const LimbLayout& lay, int jc, int Lc, Fn fn) {
  const int C = lay.per_layer, K = lay.rings;
  for (int i = 0; i < Lc; ++i)
    for (int r = 1; r <= K; ++r)
      for (int d = r - 1; d >= 0; --d) {  // owners jc - r + 1 .. jc: (jc - j0) mod C < r
        const int j0 = ((jc - d) % C + C) % C;
        const int64_t li = idx[(static_cast<size_t>(i) * C + j0) * K + r - 1];
        if (li >= 0) fn(static_cast<uint32_t>(li), i, r);
      }
}

Vec3 layer_centroid(const State& s, const LimbLayout& lay, int i) {
  Vec3 c;
  for (int j = 0; j < lay.per_layer; ++j) c += s.x[lay.particle(i, j)];
  return c / lay.per_layer;
}

}  // namespace

std::string check(const State& s, const std::vector<LimbLayout>& limbs, const FireRequest& f,
                  const SplitJoinOptions& opt, Cut* out) {
  const int n = static_cast<int>(limbs.size());
  if (f.limb_a < 0 || f.limb_a >= n || f.limb_b < 0 || f.limb_b >= n)
    return "limb index out of range (" + std::to_string(f.limb_a) + ", " + std::to_string(f.limb_b) + " of " +
           std::to_string(n) + ")";
  if (f.limb_a == f.limb_b) return "both forks are in the same limb";
  if (!(opt.end_u > 0 && opt.end_u < 1)) return "end_u must lie in (0, 1)";
  Cut cut;
  cut.limb = {f.limb_a, f.limb_b};
  cut.jc = {f.jc_a, f.jc_b};
  cut.Lc = f.layers_cut;
  cut.end_u = opt.end_u;
  for (int k = 0; k < 2; ++k) {
    const LimbLayout& lay = limbs[cut.limb[k]];
    cut.lay[k] = &lay;
    cut.has_mesh[k] = static_cast<size_t>(cut.limb[k]) < s.meshes.size();
    if (static_cast<size_t>(lay.first_particle) + lay.particle_count() > s.x.size() ||
        static_cast<size_t>(lay.first_quad) + lay.quad_count() > s.quads.size())
      return "limb layout does not match the state";
    if (cut.jc[k] < 0 || cut.jc[k] >= lay.per_layer)
      return "cut link index j_c = " + std::to_string(cut.jc[k]) + " out of range [0, " +
             std::to_string(lay.per_layer - 1) + "]";
  }
  const int max_lc = std::min(cut.lay[0]->layers, cut.lay[1]->layers) - 1;
  if (cut.Lc < 1 || cut.Lc > max_lc)
    return "layers cut L_c = " + std::to_string(cut.Lc) + " outside [1, " + std::to_string(max_lc) +
           "] (the last cut layer needs a partially split quad after it)";
  for (int k = 0; k < 2; ++k) {
    const LimbLayout& lay = *cut.lay[k];
    for (int i = 0; i < cut.Lc; ++i) {
      const Quad& q = s.quads[lay.quad(i, cut.jc[k])];
      if (!q.alive() || (q.flags & (kQuadPartiallySplit | kQuadSeamTop | kQuadSeamBottom)))
        return "limb " + std::to_string(cut.limb[k]) + " is already split at layer " + std::to_string(i);
    }
    const std::vector<int64_t> idx = in_layer_links(s, lay, cut.Lc);
    bool ok = true, ring1 = true;
    for (int i = 0; i < cut.Lc; ++i)
      ring1 = ring1 && idx[(static_cast<size_t>(i) * lay.per_layer + cut.jc[k]) * lay.rings] >= 0;
    for_each_cut_link(idx, lay, cut.jc[k], cut.Lc, [&](uint32_t li, int, int) { ok = ok && s.links[li].alive; });
    if (!ring1 || !ok) return "limb " + std::to_string(cut.limb[k]) + " has no intact cut link in every cut layer";
  }
  // Both limbs must run the same way (layer 0 to layer L_c) for the joined loops to keep one
  // orientation: the paper's side-by-side arrangement.
  const Vec3 da = layer_centroid(s, *cut.lay[0], cut.Lc) - layer_centroid(s, *cut.lay[0], 0);
  const Vec3 db = layer_centroid(s, *cut.lay[1], cut.Lc) - layer_centroid(s, *cut.lay[1], 0);
  if (!(dot(da, db) > 0)) return "the limbs do not run side by side in the same direction over the cut layers";
  if (out) *out = cut;
  return "";
}

RemovedLinks split_particles(State& s, const Cut& cut, SplitStats& st) {
  RemovedLinks rm;
  rm.K = std::max(cut.lay[0]->rings, cut.lay[1]->rings);
  const size_t slots = static_cast<size_t>(cut.Lc) * rm.K;
  rm.rest_sum.assign(slots, 0);
  rm.stiffness_sum.assign(slots, 0);
  rm.damping_sum.assign(slots, 0);
  rm.count.assign(slots, 0);
  st.links_removed_by_ring.assign(rm.K, 0);
  for (int k = 0; k < 2; ++k) {
    const LimbLayout& lay = *cut.lay[k];
    const std::vector<int64_t> idx = in_layer_links(s, lay, cut.Lc);
    for_each_cut_link(idx, lay, cut.jc[k], cut.Lc, [&](uint32_t li, int i, int r) {
      Link& l = s.links[li];
      l.alive = false;
      const size_t slot = static_cast<size_t>(i) * rm.K + r - 1;
      rm.rest_sum[slot] += l.rest;
      rm.stiffness_sum[slot] += l.stiffness;
      rm.damping_sum[slot] += l.damping;
      rm.count[slot] += 1;
      st.links_removed += 1;
      st.links_removed_by_ring[r - 1] += 1;
    });
    for (int i = 0; i + 1 < cut.Lc; ++i) {
      s.quads[lay.quad(i, cut.jc[k])].flags &= static_cast<uint8_t>(~kQuadAlive);
      st.quads_removed += 1;
    }
    s.quads[lay.quad(cut.Lc - 1, cut.jc[k])].flags |= kQuadPartiallySplit;
    st.quads_partially_split += 1;
  }
  s.topology_version += 1;
  return rm;
}

namespace {

// Cube of row i: A's Q(i, jc_A) in its own order, then B's Q(i, jc_B) with v reversed.
Cube make_cube(const Cut& cut, int i) {
  const LimbLayout &A = *cut.lay[0], &B = *cut.lay[1];
  const int ja = cut.jc[0], jb = cut.jc[1];
  Cube c;
  c.p = {A.particle(i, ja),     A.particle(i, ja + 1), A.particle(i + 1, ja + 1), A.particle(i + 1, ja),
         B.particle(i, jb + 1), B.particle(i, jb),     B.particle(i + 1, jb),     B.particle(i + 1, jb + 1)};
  return c;
}

}  // namespace

SeamElements join_particles(State& s, const Cut& cut, const SplitJoinOptions& opt, const RemovedLinks& rm,
                            bool start_cube, JoinStats& st) {
  const LimbLayout &A = *cut.lay[0], &B = *cut.lay[1];
  const int ja = cut.jc[0], jb = cut.jc[1];
  const int CA = A.per_layer, CB = B.per_layer, N = CA + CB;
  const int K = opt.rebuild_bending ? std::min(A.rings, B.rings) : 1;

  // Links, layer by layer, ring by ring; per ring the pairs crossing A(jc) -> B(jc+1), then those
  // crossing B(jc) -> A(jc+1), each in loop order.
  std::vector<uint32_t> loop(N);
  for (int i = 0; i < cut.Lc; ++i) {
    for (int k = 0; k < CA; ++k) loop[k] = A.particle(i, ja + 1 + k);
    for (int k = 0; k < CB; ++k) loop[CA + k] = B.particle(i, jb + 1 + k);
    for (int r = 1; r <= K; ++r) {
      const size_t slot = static_cast<size_t>(i) * rm.K + r - 1;
      if (rm.count[slot] == 0) continue;  // this ring does not exist on these grids
      const double n_removed = rm.count[slot];
      for (int step : {CA - 1, N - 1}) {
        for (int q = step - r + 1; q <= step; ++q) {
          Link l;
          l.a = loop[(q % N + N) % N];
          l.b = loop[(q + r) % N];
          l.rest = opt.rest_length == SplitJoinOptions::RestLength::Current ? norm(s.x[l.b] - s.x[l.a])
                                                                            : rm.rest_sum[slot] / n_removed;
          l.stiffness = rm.stiffness_sum[slot] / n_removed;
          l.damping = rm.damping_sum[slot] / n_removed;
          l.ring = static_cast<uint16_t>(r);
          l.kind = LinkKind::Seam;
          s.links.push_back(l);
          st.links_added += 1;
          (r == 1 ? st.seam_links_added : st.bending_links_added) += 1;
        }
      }
    }
  }

  SeamElements se;
  se.Lc = cut.Lc;
  se.end_u = cut.end_u;
  for (int i = 0; i + 1 < cut.Lc; ++i) {
    Quad top, bottom;
    top.p = {B.particle(i, jb), A.particle(i, ja + 1), A.particle(i + 1, ja + 1), B.particle(i + 1, jb)};
    bottom.p = {A.particle(i, ja), B.particle(i, jb + 1), B.particle(i + 1, jb + 1), A.particle(i + 1, ja)};
    top.limb = bottom.limb = static_cast<uint16_t>(cut.limb[0]);
    top.flags = kQuadAlive | kQuadSeamTop;
    bottom.flags = kQuadAlive | kQuadSeamBottom;
    se.quad[kTop].push_back(static_cast<uint32_t>(s.quads.size()));
    s.quads.push_back(top);
    se.quad[kBottom].push_back(static_cast<uint32_t>(s.quads.size()));
    s.quads.push_back(bottom);
    st.quads_added += 2;
  }
  se.end_cube = static_cast<uint32_t>(s.cubes.size());
  s.cubes.push_back(make_cube(cut, cut.Lc - 1));
  st.cubes_added += 1;
  if (start_cube && cut.Lc >= 2) {
    se.start_cube = static_cast<int64_t>(s.cubes.size());
    s.cubes.push_back(make_cube(cut, 0));
    st.cubes_added += 1;
  }
  s.topology_version += 1;
  return se;
}

}  // namespace sj

std::string check_fire_request(const State& s, const std::vector<LimbLayout>& limbs, const FireRequest& f,
                               const SplitJoinOptions& opt) {
  return sj::check(s, limbs, f, opt, nullptr);
}

SplitJoinResult split_and_join(State& s, const std::vector<LimbLayout>& limbs, const FireRequest& f,
                               const SplitJoinOptions& opt) {
  using Clock = std::chrono::steady_clock;
  sj::Cut cut;
  const std::string why = sj::check(s, limbs, f, opt, &cut);
  if (!why.empty()) throw std::invalid_argument(why);
  cut.seam_at_cut = opt.seam_at_cut;
  cut.bridge = opt.bridge && cut.Lc >= 2;
  SplitJoinResult r;

  // Split: particles, then each limb's mesh.
  const auto t0 = Clock::now();
  const sj::RemovedLinks rm = sj::split_particles(s, cut, r.split);
  std::array<sj::MeshCut, 2> mc;
  for (int k = 0; k < 2; ++k)
    if (cut.has_mesh[k]) mc[k] = sj::split_mesh(s, cut, k, r.split);
  const auto t1 = Clock::now();

  // Join: particles, seam parameters, each limb's mesh, the seams.
  const bool start_cube = (cut.has_mesh[0] && !mc[0].start_duplicated && !mc[0].chain.empty()) ||
                          (cut.has_mesh[1] && !mc[1].start_duplicated && !mc[1].chain.empty());
  const sj::SeamElements se = sj::join_particles(s, cut, opt, rm, start_cube, r.join);
  if (!cut.bridge && opt.conforming_seam && cut.has_mesh[0] && cut.has_mesh[1])
    sj::merge_seam_params(mc[0], mc[1], r.join);
  for (int k = 0; k < 2; ++k)
    if (cut.has_mesh[k]) sj::join_mesh(s, cut, k, se, mc[k], r.join);
  r.bridged = cut.bridge;
  r.seam = cut.bridge ? sj::build_bridge(s, cut, mc, &r.bridge_copy, r.join)
                      : sj::build_seams(s, cut, se, mc, opt.conforming_seam && cut.has_mesh[0] && cut.has_mesh[1],
                                        r.join);
  // Shear links and hinges across the seam (sim/shear.hpp, sim/bending.hpp): those of the removed
  // and partially split quads die, the seam quads get their own.
  const auto shear = sync_shear_links(s);
  const auto hinge = sync_hinges(s);
  r.join.shear_links_removed = static_cast<int>(shear[0]);
  r.join.shear_links_added = static_cast<int>(shear[1]);
  r.join.hinges_removed = static_cast<int>(hinge[0]);
  r.join.hinges_added = static_cast<int>(hinge[1]);
  s.topology_version += 1;
  const auto t2 = Clock::now();

  r.top_quads = se.quad[sj::kTop];
  r.bottom_quads = se.quad[sj::kBottom];
  r.end_cube = se.end_cube;
  r.start_cube = se.start_cube;
  r.split_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
  r.join_us = std::chrono::duration<double, std::micro>(t2 - t1).count();
  return r;
}

Events split_join_events(int64_t step, const FireRequest& f, const SplitJoinResult& r, const SplitJoinOptions& opt,
                         int layers_requested) {
  CutSpec cut;
  cut.layers_cut = f.layers_cut;
  cut.limb_a = f.limb_a;
  cut.limb_b = f.limb_b;
  cut.jc_a = f.jc_a;
  cut.jc_b = f.jc_b;
  cut.layers_requested = layers_requested >= 0 ? layers_requested : -1;
  JoinEvent j;
  j.cut = cut;
  j.stats = r.join;
  j.stats.max_shift_mm = event_round(r.join.max_shift_mm, kEventMmSteps);
  j.stats.max_vertex_shift_mm = event_round(r.join.max_vertex_shift_mm, kEventMmSteps);  // issue 17
  j.rebuild_bending = opt.rebuild_bending;
  j.conforming_seam = opt.conforming_seam;
  j.rest_length = opt.rest_length == SplitJoinOptions::RestLength::Current ? "current" : "removed_average";
  j.end_u = event_round(opt.end_u, kEventLinkSteps);
  j.seam_at_cut = opt.seam_at_cut;
  j.seam = r.bridged ? "bridged" : (opt.seam_at_cut ? "merged_at_cut" : "merged");
  return {{step, SplitEvent{cut, r.split}}, {step, std::move(j)}};
}

}  // namespace sim
