// Split and join (Qi & De 2023, section 4): firing the stapler cuts the common wall of two limbs
// over the first L_c layers and joins the two cut openings into one channel, on the grid-linked
// particles (4.1) and on the skinned meshes (4.2), in one step, with no intermediate result.
//
// Particles (sim/split_particles.cpp)
//   Split: in every cut layer i in [0, L_c - 1] of each limb, every in-layer link crossed by the
//   cut between j_c and j_c + 1 dies (rings >= 2 too: a ring-r link (j, j + r) is crossed when
//   j_c - j mod C < r). Quads Q(i, j_c), i in [0, L_c - 2], have both in-layer edges cut and die;
//   Q(L_c - 1, j_c) keeps one edge and is flagged kQuadPartiallySplit. Nothing is erased.
//   Join: each cut layer becomes one counter-clockwise loop of C_A + C_B particles
//       A(j_c+1) -> ... -> A(j_c) -> B(j_c+1) -> ... -> B(j_c) -> A(j_c+1)
//   with ring-1 Seam links A(j_c) -> B(j_c+1) and B(j_c) -> A(j_c+1) (the paper's
//   (p^A_{i,jc}, p^B_{i,jc+1}) and (p^B_{i,jc}, p^A_{i,jc+1})). Beyond the paper (option
//   rebuild_bending, default on) the ring-r links across the seam are rebuilt too: every pair r apart
//   along the joined loop whose path crosses a seam link, so bending resistance stays continuous.
//   New links get the current distance as rest length (the tissue is stapled as it lies; no force
//   jump at firing) or, optionally, the average rest length of the links removed in that layer and
//   ring; stiffness and damping are the average of the removed links of the same ring.
//   Per pair of adjacent cut layers (i, i + 1), i in [0, L_c - 2], two seam quads, written in the
//   grid's own order (p_ij, p_i,j+1, p_i+1,j+1, p_i+1,j) with "j + 1" meaning the next particle
//   along the joined loop, so (p1 - p0) x (p3 - p0) = (loop tangent) x (axis) points out of the
//   joined channel exactly as for every other quad:
//       top    T(i) = (B(i,jc_B), A(i,jc_A+1), A(i+1,jc_A+1), B(i+1,jc_B))      kQuadSeamTop
//       bottom S(i) = (A(i,jc_A), B(i,jc_B+1), B(i+1,jc_B+1), A(i+1,jc_A))      kQuadSeamBottom
//   (the paper's (p^A_{1,4}, p^B_{1,9}, p^B_{2,9}, p^A_{2,4}) is T(1) listed clockwise). Every particle
//   outside the first and last layer is again shared by four alive quads.
//   One particle-cube from the two partially split quads Q(L_c - 1, j_c):
//       p[0..3] = A's quad in its own order, p[4..7] = B's quad with v reversed:
//       (B(i,jc_B+1), B(i,jc_B), B(i+1,jc_B), B(i+1,jc_B+1)), i = L_c - 1,
//   so that a CubeEnd binding (u, v) = average of A's point (u, v) and B's point (u, 1 - v) is a
//   "virtual joined quad": v = 1 on the top seam (midpoint of B(jc_B)-A(jc_A+1)), v = 0 on the bottom
//   seam, v = 0.5 on the mid line, and (end_u, 0.5) is the paper's split end (average of the two end
//   points). A second cube of the same form on row 0 is made only when a mesh is closed at layer 0
//   (capped tubes), to hold the start of the seam.
//
// Meshes (sim/split_mesh.cpp, sim/join_mesh.cpp, sim/seam.cpp)
//   Strip parameter t = row + u of a vertex bound to Q(row, j_c); the splitting line is v = 0.5 for
//   t in [0, t_end], t_end = L_c - 1 + end_u. Splitting vertices: a mesh path chosen greedily by the
//   paper's three conditions (closest to the line, an edge to the previous one, no triangle with the
//   previous two), starting at the vertex nearest the line's start (on the open boundary if the
//   mesh is open there) and strictly advancing in t. Triangles are labelled above/below
//   topologically (the two fans at each splitting vertex, split by the path's edges; "below" is on
//   the left of the path seen from outside, i.e. towards v < 0.5); below triangles get the
//   duplicates. Join: A's above side and B's below side go to the top seam, the others to the
//   bottom; non-splitting vertices of removed quads keep (u, h) and get v by a shear that maps the
//   path onto v = 0.5 and leaves v = 0 and v = 1 fixed (so no triangle folds over). Splitting
//   vertices sit on the seam line with h = 0 (the staple line lies on the particle surface, so both
//   limbs' seam points have one binding whatever their own offsets were). Beyond the paper: the
//   splitting vertices inside the partially split quad do not all collapse onto the end point (which
//   would make zero-area triangles as soon as there are two, and pinch the opening for L_c = 1):
//   they are duplicated like the others and follow two seams through the cube, which leave the seam
//   links' midpoints at the last cut layer, close in to a narrow band around the mid line between
//   the two limbs' cut lines and meet at the end point, and only the last one is moved there. A path
//   closed at layer 0 (capped tube) starts at a vertex that is not duplicated, bound to the mid
//   point of the four layer-0 cut particles. Conforming seam (option, default on): the two limbs'
//   seam parameters are merged
//   (within kSeamParamEps) and each limb's seam edges are split at the other's points, so both
//   limbs' seams are the same vertex positions bound identically: watertight, no T-junctions.
//   Bridged seam (option bridge, the default since issue 17; the above is the merged seam, bridge =
//   false): the split is the same; the join moves nothing. The splitting vertices' two copies are
//   bound to the seam quad of their side (by their own t; beyond the last cut layer, the last seam
//   quad extended) where they were cut, each half a kerf (0.1 mm) off the cut towards its own side
//   along the cut link, and the other vertices of the removed quads to the seam quad of their side
//   where they are (fit_to_quad_unclamped: u, v may lie outside [0, 1], h the rest). Each limb's
//   split end keeps its binding to its partially split quad. The gap between the two limbs' cut
//   edges is closed by two strips of new triangles in A's mesh (top: A's above copies and B's below
//   copies; bottom: the other two), zipped by t between A's seam vertices and copies of B's (bound
//   exactly as B's, so they coincide with B's in every state); the strips share the edge between the
//   two split ends. Topology as merged (one component, chi -1, 3 boundary loops for open tubes; a
//   closed start is one point shared by both limbs, bound to the start of the cube, as merged).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/event.hpp"
#include "sim/grid.hpp"
#include "sim/state.hpp"
#include "sim/tools.hpp"

namespace sim {

struct SplitJoinOptions {
  bool rebuild_bending = true;  // ring >= 2 links across the seam (false: the paper, ring 1 only)
  enum class RestLength : uint8_t { Current = 0, RemovedAverage = 1 };
  RestLength rest_length = RestLength::Current;
  bool conforming_seam = true;  // false: the paper's seam, with T-junctions between the limbs
  double end_u = 0.5;           // split end at (u, v) = (end_u, 0.5) of the partially split quad
  // Issue 17: seam points where the two limbs' cut lines are at firing (the centre of the four cut
  // particles, by a normal offset from the seam quad) and the other moved vertices bound where they
  // are; false: the seam on the seam links' midpoints and the moved vertices sheared onto the seam
  // quads (which moves them by up to half a column). Off by default: with it the staple line's
  // triangles can turn over on medial-axis grids (normal agreement down to -0.999) and the tested
  // seam invariants of the conforming seam do not all hold yet (issue 17 stays open). Measured on the
  // bent-limb expert session at firing (tests/replay/bent_limbs_test.cpp): largest vertex shift 4.64 mm
  // off, 3.55 mm on; the h-only offset cannot reach the cut lines there (the seam quads B(jc)-A(jc+1)
  // run at ~47 degrees to the clamped walls, not across them: the cut lines' midpoint lies past v = 1
  // of the top seam quad, ~1.6 at row 0), and no seam that makes the two limbs' points one point can
  // go below half the distance of the two split end vertices (4.44 mm apart at firing); the bridged
  // seam (below) does not identify them.
  bool seam_at_cut = false;
  // Issue 17, default on: the bridged seam. Nothing of either mesh moves at firing: every rebound
  // vertex (the splitting vertices' two copies and the other vertices of the removed quads) is bound
  // to the seam quad of its side where it is (sim/skinning.hpp fit_to_quad_unclamped), and the gap
  // between the two limbs' cut edges (the clamped double wall, 2-4 mm) is closed by two strips of
  // new triangles, one per seam, between limb A's seam edges and copies of limb B's seam vertices
  // (bound as B's, so they coincide with B's in motion: watertight, one surface). The split ends
  // stay each limb's own (bound to its partially split quad); the two strips share the edge between
  // them. Beyond the paper, which identifies the two limbs' seam points (moving each by half the
  // distance between the two cut lines, 2.2 mm and more on bent limbs). Needs L_c >= 2 (seam quads);
  // for L_c = 1 the join falls back to the seam through the cube. When on, conforming_seam and
  // seam_at_cut are not used.
  bool bridge = true;
};

struct SplitJoinResult {
  SplitStats split;
  JoinStats join;
  std::vector<uint32_t> top_quads, bottom_quads;  // per row 0 .. L_c - 2
  uint32_t end_cube = 0;
  int64_t start_cube = -1;
  // Seam vertices of each limb along each seam, in order of increasing t, split end last:
  // seam[limb 0 = A, 1 = B][0 = top, 1 = bottom]. Bridged seam: each limb's own cut edge; the copies
  // of B's seam vertices in A's mesh are bridge_copy[side] (same order as seam[1][side]).
  std::array<std::array<std::vector<uint32_t>, 2>, 2> seam;
  std::array<std::vector<uint32_t>, 2> bridge_copy;
  bool bridged = false;
  // Wall clock (us) of the split and of the join: not deterministic, never in the state or an event.
  double split_us = 0, join_us = 0;
};

// Empty if the request can be carried out on this state, else why not (nothing is changed).
std::string check_fire_request(const State& s, const std::vector<LimbLayout>& limbs, const FireRequest& f,
                               const SplitJoinOptions& opt = {});

// Split then join. Throws std::invalid_argument (the check_fire_request reason) before touching the
// state if the request cannot be carried out. Bumps State::topology_version.
SplitJoinResult split_and_join(State& s, const std::vector<LimbLayout>& limbs, const FireRequest& f,
                               const SplitJoinOptions& opt = {});

// The "split" and "join" events (counts, the cut, the options; no timing). layers_requested >= 0 is
// recorded when the stapler asked for more layers than could be cut.
Events split_join_events(int64_t step, const FireRequest& f, const SplitJoinResult& r, const SplitJoinOptions& opt,
                         int layers_requested = -1);

// Internals shared by the split/join translation units.
namespace sj {

// Seam parameters closer than this (in t = row + u units, ~6 um on the default grid) are one point.
inline constexpr double kSeamParamEps = 1e-3;

enum SeamSide : int { kTop = 0, kBottom = 1 };

struct Cut {
  std::array<int, 2> limb{};
  std::array<const LimbLayout*, 2> lay{};
  std::array<int, 2> jc{};
  std::array<bool, 2> has_mesh{};
  int Lc = 0;
  double end_u = 0.5;
  bool seam_at_cut = false;  // SplitJoinOptions::seam_at_cut
  bool bridge = false;       // SplitJoinOptions::bridge, and L_c >= 2
  double t_end() const { return (Lc - 1) + end_u; }
};

// What split_particles removed, per limb-independent (layer, ring) slot [i * K + r - 1].
struct RemovedLinks {
  int K = 0;
  std::vector<double> rest_sum, stiffness_sum, damping_sum;
  std::vector<int> count;
};

struct SeamElements {
  std::array<std::vector<uint32_t>, 2> quad;  // [kTop / kBottom][row]
  uint32_t end_cube = 0;
  int64_t start_cube = -1;
  int Lc = 0;
  double end_u = 0.5;
};

// One limb's mesh split, consumed by the join.
struct MeshCut {
  std::vector<uint32_t> chain;     // splitting vertices s_0 .. s_m; s_m is the split end
  std::vector<double> t, v;        // strip parameter and v (in the cut column's frame) before projection
  std::vector<Vec3> chain_pos;     // positions of the splitting vertices at firing, before the split
  std::vector<double> seam_t;      // parameter of its seam point (merged between limbs)
  std::vector<uint32_t> dup;       // duplicate of chain[k], k < m (chain[k] itself: not duplicated)
  std::vector<std::vector<uint32_t>> chain_tris;  // triangles incident to chain[k] at the split
  // Vertices the join moves to a seam quad (those of removed quads, and those of the neighbouring
  // columns the path left on the wrong side): side +1 above, -1 below, 0 bind again by fit.
  std::vector<uint32_t> moved;
  std::vector<int8_t> moved_side;
  std::vector<double> moved_v;     // v in the cut column's frame
  std::vector<Vec3> moved_pos;     // their positions at firing
  bool start_duplicated = true;
};

// v of the splitting path at strip parameter t (piecewise linear through the chain, constant beyond).
double chain_v_at(const MeshCut& mc, double t);

std::string check(const State& s, const std::vector<LimbLayout>& limbs, const FireRequest& f,
                  const SplitJoinOptions& opt, Cut* cut);
RemovedLinks split_particles(State& s, const Cut& cut, SplitStats& st);
SeamElements join_particles(State& s, const Cut& cut, const SplitJoinOptions& opt, const RemovedLinks& rm,
                            bool start_cube, JoinStats& st);
MeshCut split_mesh(State& s, const Cut& cut, int side, SplitStats& st);
void join_mesh(State& s, const Cut& cut, int side, const SeamElements& se, const MeshCut& mc, JoinStats& st);

// Seam points (sim/seam.cpp).
// Seam point at parameter t. Over the seam quads it sits where the two limbs' cut lines are at
// firing: on the seam quad's mid line (v = 0.5) with the normal offset h that puts it at the centre
// of the four cut particles of that cross-section (A(jc), A(jc + 1), B(jc_B), B(jc_B + 1),
// interpolated between the layers), so the join moves it by half the distance between the two
// limbs' cut lines, not by half a column; in motion it keeps that offset from the seam link (the
// stapled edge stands into the joined lumen as a ridge). Both limbs get the same binding for the
// same t (computed from the state alone), so the seam stays watertight.
Binding seam_binding(const State& s, const Cut& cut, const SeamElements& se, SeamSide side, double t);
Binding end_binding(const SeamElements& se);
Binding start_binding(const SeamElements& se);
// The seam side a limb's above (original) and below (duplicate) copies go to.
inline SeamSide above_side(int limb_side) { return limb_side == 0 ? kTop : kBottom; }
inline SeamSide below_side(int limb_side) { return limb_side == 0 ? kBottom : kTop; }
void merge_seam_params(MeshCut& a, MeshCut& b, JoinStats& st);
// Splits each limb's seam edges at the other limb's seam points (conform = true) and returns the
// seam vertex lists (SplitJoinResult::seam).
std::array<std::array<std::vector<uint32_t>, 2>, 2> build_seams(State& s, const Cut& cut, const SeamElements& se,
                                                                 const std::array<MeshCut, 2>& mc, bool conform,
                                                                 JoinStats& st);

// Bridged seam (SplitJoinOptions::bridge): strips of new triangles in A's mesh between A's seam
// edges and copies of B's seam vertices; returns the seam vertex lists and fills r's bridge_copy.
std::array<std::array<std::vector<uint32_t>, 2>, 2> build_bridge(State& s, const Cut& cut,
                                                                  const std::array<MeshCut, 2>& mc,
                                                                  std::array<std::vector<uint32_t>, 2>* copies,
                                                                  JoinStats& st);

}  // namespace sj
}  // namespace sim
