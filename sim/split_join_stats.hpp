// What one split and join did (counts and the largest vertex moves): the payloads of the "split"
// and "join" events (sim/event.hpp). Deterministic; the wall-clock time of the operation is in
// SplitJoinResult and StepResult::timings, never here.
#pragma once
#include <array>
#include <vector>

namespace sim {

struct SplitStats {
  int links_removed = 0;
  std::vector<int> links_removed_by_ring;  // [r - 1]
  int quads_removed = 0;
  int quads_partially_split = 0;
  std::array<int, 2> splitting_vertices{};   // path length per limb, the split end included
  std::array<int, 2> vertices_duplicated{};
  std::array<int, 2> triangles_below{};      // triangles that were given duplicates
  std::array<int, 2> label_fallbacks{};      // fans labelled by v because the topological walk failed
  std::array<bool, 2> open_start{};          // the path starts on the mesh boundary (open end)
  std::array<bool, 2> reached_end{};         // the path reached the partially split quad's row
  bool operator==(const SplitStats&) const = default;
};

struct JoinStats {
  int links_added = 0;
  int seam_links_added = 0;     // ring 1
  int bending_links_added = 0;  // ring >= 2
  int quads_added = 0;
  int cubes_added = 0;
  int shear_links_removed = 0, shear_links_added = 0;  // sim/shear.hpp
  int hinges_removed = 0, hinges_added = 0;            // sim/bending.hpp
  std::array<int, 2> vertices_remapped{};      // rebound to seam quads or the cube, seam vertices included
  std::array<int, 2> vertices_refit{};         // off-surface or ambiguous vertices bound again by bind_mesh
  std::array<int, 2> vertices_clamped{};       // shear result clamped to its side of the seam
  std::array<int, 2> vertices_inserted{};      // conforming seam
  std::array<int, 2> triangles_added{};        // conforming seam
  int seam_points_merged = 0;                  // parameters of the two limbs taken as one point
  double max_shift_mm = 0;                     // largest move at firing of a remapped non-seam vertex
  // Largest move at firing of any vertex the join rebinds: the moved ones above, the splitting
  // vertices and their duplicates (from where they were cut) and the inserted seam vertices (from
  // the point of the seam edge they were inserted into).
  double max_vertex_shift_mm = 0;
  bool operator==(const JoinStats&) const = default;
};

}  // namespace sim
