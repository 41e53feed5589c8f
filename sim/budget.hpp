// Resource budgets of the inputs (issue 15): limits checked before anything is allocated, so that a
// small hostile file (a scene, a trajectory, a mesh, a session's embedded scene) cannot ask for
// gigabytes or hours. Every limit is far beyond the shipped scenes and any training session; a
// file over one is refused with a message naming the file, the field and the budget.
#pragma once
#include <cstdint>

namespace sim::budget {

// Input files read whole (scene, trajectory): bytes.
inline constexpr int64_t kMaxJsonFileBytes = int64_t{256} << 20;
// Mesh files (and embedded mesh blobs): bytes.
inline constexpr int64_t kMaxMeshFileBytes = int64_t{256} << 20;
// Declared element counts of a mesh header (PLY element counts, binary STL triangle count).
inline constexpr int64_t kMaxMeshElements = 20'000'000;
// A scene: particles over all limbs (layers x particles_per_layer), links (about 2 x rings per
// particle), and the per-step solver work (XPBD substeps x iterations, and that times the links).
inline constexpr int64_t kMaxParticles = 200'000;
inline constexpr int64_t kMaxLinks = 2'000'000;
inline constexpr int64_t kMaxSubstepIterations = 10'000;
inline constexpr int64_t kMaxLinkUpdatesPerStep = 200'000'000;
// A generated tube mesh: around x along vertices.
inline constexpr int64_t kMaxTubeVertices = 1'000'000;
// A keyframe trajectory: the last keyframe's time, and the device samples interpolated per tool.
inline constexpr int64_t kMaxTrajectoryUs = int64_t{3} * 3600 * 1'000'000;  // 3 h
inline constexpr int64_t kMaxSamplesPerTrack = 20'000'000;
// One line of a live NDJSON stream (longer lines are malformed and skipped), and how much of a
// malformed line the session keeps in rejected_samples.raw.
inline constexpr int64_t kMaxStreamLineBytes = int64_t{1} << 20;
inline constexpr int64_t kMaxRejectedRawBytes = 4096;

}  // namespace sim::budget
