// The scene: everything fixed for a session (DESIGN.md section 1). Loaded from scene JSON
// (schemas/scene.schema.json is the single source of truth for the format). Person-facing units
// in the file (mm, g, s, degrees); SI inside (m, kg, s, rad).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "sim/mesh.hpp"
#include "sim/tube.hpp"
#include "sim/vec3.hpp"

namespace sim {

enum class IntegratorKind : uint8_t { SymplecticEuler = 0, ImplicitEuler = 1, Xpbd = 2 };
const char* integrator_name(IntegratorKind k);

struct IntegratorParams {
  IntegratorKind kind = IntegratorKind::ImplicitEuler;
  // implicit Euler (one Newton step, Eigen conjugate gradient)
  double cg_tolerance = 1e-4;   // relative residual (bench accuracy: no change of the error below 1e-3)
  int cg_max_iterations = 100;
  // Threads of the step: 1, 2, or 0 = auto (sim/parallel.hpp; env STAPLESIM_THREADS overrides).
  // Not state: 1 and 2 give the same bits.
  int threads = 0;
  // XPBD
  int substeps = 5;             // bench accuracy/step: 1.6 mm RMS on the pull scenario (implicit Euler at
                                // 1 ms: 5.2 mm), ~half the cost of 10 (0.9 mm); keeps XPBD 4x real time
  int iterations = 1;           // Gauss-Seidel sweeps per substep
};

struct SpringMaterial {
  double stiffness = 0;  // N/m
  double damping = 0;    // N s/m
};

// How the grid is laid on the mesh (sim/grid.hpp): along a fitted medial axis, or the paper's straight
// bounding-box construction.
enum class GridConstruction : uint8_t { MedialAxis = 0, Straight = 1 };

// Wall material in physical units (sim/material.hpp maps it onto links, shear links and hinges).
struct WallMaterial {
  bool present = false;
  double youngs_modulus = 0;  // Pa
  double thickness = 0;       // m
  double poisson = 0.45;
  double density = 1040;      // kg/m^3
  double beta = 1e-3;         // s: Rayleigh stiffness-proportional damping, c = beta k
};

struct LimbSpec {
  std::string name;
  std::string mesh_file;   // absolute or relative to the scene file; empty when generated
  double mesh_scale = 1e-3;  // file units -> m (files are in mm by default)
  bool generated = false;
  TubeParams tube;         // when generated
  Vec3 position;           // m: where the mesh's local origin goes
  Quat orientation;        // local z axis = limb axis
  int layers = 20;         // L
  int per_layer = 20;      // C
  int rings = 2;           // K
  GridConstruction construction = GridConstruction::Straight;  // scene files default to it too
  double mass = 0.04;      // kg, whole limb, spread evenly on the particles
  bool mass_given = true;  // false: from the wall material (density x thickness x area)
  WallMaterial wall;       // when present: ring-1 links, shear links and hinges from it
  SpringMaterial stretch;  // ring 1 links
  SpringMaterial bend;     // ring >= 2 links
  std::vector<int> pinned_layers;
  int antimesenteric = 0;  // particle index j on the antimesenteric border
  double particle_radius = 0.002;  // m, for contact
};

struct TableSpec {
  bool present = false;
  double height = 0;      // m, plane z = height
  double friction = 0.5;  // Coulomb coefficient, particles on the table
};

// Tools (issue 3) and cameras (issue 6) are declared here so the scene stays one struct.
enum class ToolKind : uint8_t { Forceps = 0, StaplerAnvil = 1, StaplerCartridge = 2 };
struct ToolSpec {
  std::string name;
  ToolKind kind = ToolKind::Forceps;
  double length = 0.06;       // m: jaw length (forceps) or fork length (stapler)
  double width = 0.006;       // m: fork width / jaw width
  double thickness = 0.004;   // m
  double grasp_stiffness = 200;  // N/m per grasped particle
  double grasp_damping = 0.5;
  std::string limb;           // stapler forks: the limb the fork is meant for (may be empty)
  Vec3 start_position;        // m
  Quat start_orientation;
};

struct CameraSpec {
  std::string name;
  Vec3 eye, target, up{0, 0, 1};  // m
  double fov_y_deg = 45;
};

struct WorkspaceSpec {
  bool present = false;
  Vec3 min, max;  // m, where a device sample may put a tool
};

struct StabilitySpec {
  double max_speed = 20.0;       // m/s: any particle faster than this is a runaway
  double max_stretch = 20.0;     // link length / rest length beyond which the run is unstable
  double max_strain = 0;         // tissue failure strain of stretch links (0: not checked)
  bool energy_check = false;     // stop when energy grows by more than 1 % m g L in a step without tool work
};

// Tissue contact (sim/tissue_contact.hpp): particle spheres against particle-quads of the same limb
// (non-neighbours) and of the other limbs, and against the table; penalty forces.
struct ContactSpec {
  bool present = false;
  double stiffness = 100;      // N/m per contact
  double damping = 0.01;       // N s/m along the normal
  double thickness = -1;       // m: sphere-quad contact distance (< 0: the particle radius)
  double margin = 0.0005;      // m: the penalty starts this far outside the thickness, so that a
                               // resting contact (force < k margin) stays outside the thickness
  bool self = true;            // contact within one limb
  double table_stiffness = 100;  // N/m per particle on the table
  double table_damping = 0.01;   // N s/m
  double slip_speed = 0.005;     // m/s: regularised Coulomb friction on the table
};

enum class DampingModel : uint8_t {
  AsGiven = 0,             // the scene's dashpots as they are (backward Euler adds its own beta = dt)
  CompensateNumerical = 1  // implicit Euler: every dashpot c - k dt where c >= k dt (else 0)
};

struct MeshBlob {
  std::string path;   // as written in the scene
  std::string bytes;
};

struct Scene {
  std::string path;       // file it came from ("" when parsed from a string)
  std::string json_text;  // the exact bytes that were parsed (stored in sessions)
  std::string name;
  double dt = 1e-3;       // s
  uint64_t seed = 1;
  IntegratorParams integrator;
  Vec3 gravity{0, 0, -9.81};  // m/s^2
  TableSpec table;
  std::vector<LimbSpec> limbs;
  std::vector<TriMesh> local_meshes;  // per limb, in the limb's frame (axis = z), m
  std::vector<TriMesh> rest_meshes;   // per limb, placed in the world, m
  std::vector<ToolSpec> tools;
  std::vector<CameraSpec> cameras;
  WorkspaceSpec workspace;
  StabilitySpec stability;
  ContactSpec contact;
  DampingModel damping_model = DampingModel::AsGiven;
  double device_rate_hz = 1000;  // rate trajectories are sampled at
  // The bytes of every mesh file the scene names, keyed by the path as written in the scene, so a
  // session can embed them and be rebuilt elsewhere exactly.
  std::vector<MeshBlob> mesh_blobs;
};

// Parses and validates a scene; meshes are loaded or generated. Throws InputError naming the file
// and the JSON path. `file_for_errors` and `base_dir` (for mesh paths) default to path's.
// With `blobs`, mesh files are taken from them (a session's embedded copies) instead of the disk.
Scene load_scene(const std::string& path);
Scene parse_scene(const std::string& json_text, const std::string& file_for_errors,
                  const std::string& base_dir, const std::vector<MeshBlob>* blobs = nullptr);

}  // namespace sim
