// Tools in the world (issue 3): the tool frame convention, the colliders of each tool kind, and the
// layout of the tool-specific fields of ToolState (flags bits and `extra` indices).
//
// Tool frame (every kind). ToolState::position is the tool's origin and ToolState::orientation maps
// tool-local vectors to the world:
//   - forceps: the origin is the jaw hinge; local +x points from the hinge to the jaw tips; the jaws
//     open in the local x-z plane, the upper jaw towards local +z ("up"), the lower towards -z.
//   - stapler fork (anvil, cartridge): the origin is the heel of the fork; local +x points from the
//     heel to the tip; local +z is the "up" face of the fork; the fork's width runs along local y.
// Identity orientation therefore means: pointing along world +x, up = world +z.
//
// Colliders:
//   - forceps: two capsules of radius kForcepsJawRadius from the hinge to the two jaw tips. The
//     opening half-angle is jaw * kForcepsMaxOpeningDeg / 2 (jaw 0 = closed, both jaws on local +x;
//     jaw 1 = open, kForcepsMaxOpeningDeg between the jaws). ToolSpec::length is the jaw length;
//     width and thickness are not used by the forceps.
//   - stapler fork: one box from the heel to the tip, x in [0, length], y in [-width/2, width/2],
//     z in [-thickness/2, thickness/2] (tool-local).
// All angles are built with det::sincos (DESIGN.md section 3, rule 4).
#pragma once
#include <cstdint>
#include <vector>

#include "sim/event.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"
#include "sim/tools.hpp"

namespace sim {

// ---- Constants ----------------------------------------------------------------------------------
inline constexpr double kForcepsJawRadius = 1.5e-3;      // m, radius of each jaw capsule
inline constexpr double kForcepsMaxOpeningDeg = 30.0;    // angle between the jaws at jaw = 1
inline constexpr double kGraspCloseBelow = 0.2;          // jaw below this closes the forceps (grasp)
inline constexpr double kGraspOpenAbove = 0.5;           // jaw above this opens it again (release)
inline constexpr double kGraspMargin = 1.0e-3;           // m: reach beyond jaw + particle radius
// Symplectic Euler at dt is stable for a grasped particle of mass m only while
// sqrt(k_total / m) * dt < 2, k_total = grasp stiffness + 2 * sum of its link stiffnesses (Gershgorin
// bound). Default limb: m = 25 g / 400 = 62.5 mg, 4 stretch links of 10 N/m + 4 bend links of 2 N/m
// -> 2 * 48 = 96 N/m; at dt = 1 ms the bound 4 m / dt^2 = 250 N/m leaves up to ~150 N/m for the
// grasp (the default scene uses 20 N/m). The implicit integrator has no such limit.

// Tool velocity (ToolState::velocity, used by the grasp damping and the contact response) is the
// change of pose over the step, capped at this speed: a jump between samples (a dropped connection,
// a teleport) must not fling the tissue.
inline constexpr double kMaxToolSpeed = 5.0;             // m/s

// A forceps jaw that opens or closes (or a tool that turns) sweeps its capsule over the tissue: the
// particle it pushes takes the jaw's surface speed, estimated from the push, up to this speed (a jaw
// closed fully in 40 ms moves its 20 mm tip at about 0.25 m/s; a jump of the jaw between samples is
// not a motion).
inline constexpr double kMaxJawSweepSpeed = 0.25;        // m/s

inline constexpr double kForcepsFriction = 0.5;          // Coulomb coefficient, toothed jaws on tissue
inline constexpr double kForkFriction = 0.1;             // Coulomb coefficient, smooth stapler forks

inline constexpr double kInsertEnter = 0.5e-3;           // m: depth at which a fork counts as inserted
inline constexpr double kInsertStayMargin = 5e-3;        // m: radial slack before an inserted fork is out
inline constexpr double kLockAngleDeg = 5.0;             // forks lock when less than this apart ...
inline constexpr double kUnlockAngleDeg = 7.5;           // ... and unlock beyond this
inline constexpr double kLockHeelOffset = 5.0e-3;        // m: heels within this along the fork axis
inline constexpr double kUnlockHeelOffset = 7.5e-3;
inline constexpr double kLockLateralMargin = 5.0e-3;     // m: lateral distance < 2 * limb radius + this
inline constexpr double kUnlockLateralMargin = 7.5e-3;
inline constexpr double kLockJawBelow = 0.1;             // cartridge jaw (the closing lever) below this
inline constexpr double kUnlockJawAbove = 0.2;
inline constexpr uint32_t kFireButton = 1u;              // buttons bit 0 on the cartridge

// ---- ToolState::flags bits ----------------------------------------------------------------------
enum ToolFlagBits : uint32_t {
  kToolGrasping = 1u << 0,    // forceps: holds particles (anchors exist)
  kToolInserted = 1u << 1,    // fork: its tip is inside a limb's lumen
  kToolLocked = 1u << 2,      // fork: the stapler is locked (set on both forks)
  kToolFired = 1u << 3,       // fork: the stapler has fired (set on both forks, stays set)
  kToolJawClosed = 1u << 4,   // forceps: jaw hysteresis state (closed below 0.2, open above 0.5)
  kToolButtonHeld = 1u << 5,  // fire button was down in the previous step (edge detection)
};

// ---- ToolState::extra indices (every tool has kExtraCount values) -------------------------------
enum ToolExtraIndex : int {
  kExtraDepthMm = 0,   // fork: insertion depth along the limb axis from the open end, mm (0 outside)
  kExtraLayers = 1,    // fork: particle layers covered, i with i * layer_spacing <= depth (0 outside)
  kExtraJc = 2,        // fork: cut link (j_c, j_c + 1 mod C) of layer 0 of its limb (-1 unknown)
  kExtraAngleDeg = 3,  // fork: angle between the two forks, degrees (-1 when there is no other fork)
  kExtraLimb = 4,      // fork: index of the limb it is inserted in (-1 none)
  kExtraGrasped = 5,   // forceps: number of grasped particles
  kExtraLockStep = 6,  // fork: step of the last lock event (-1 never locked); the fire payload reports it
  kExtraCount = 7,
};
void init_tool_extra(ToolState& t);

// ---- Geometry -----------------------------------------------------------------------------------
struct Capsule {
  Vec3 a, b;      // segment end points, world, m
  double radius;  // m
};
struct Box {
  Vec3 origin;   // world position of the tool origin (box spans local x in [0, half.x * 2])
  Quat q;        // tool orientation
  Vec3 half;     // half extents (length / 2, width / 2, thickness / 2)
  Vec3 centre_local() const { return {half.x, 0, 0}; }
};
struct ToolColliders {
  std::vector<Capsule> capsules;
  std::vector<Box> boxes;
};

Vec3 tool_to_world(const ToolState& t, const Vec3& local);
Vec3 tool_to_local(const ToolState& t, const Vec3& world);
Vec3 tool_axis(const ToolState& t);  // local +x in the world
Vec3 tool_up(const ToolState& t);    // local +z in the world
Vec3 tool_tip(const ToolSpec& spec, const ToolState& t);
bool is_fork(ToolKind k);

// Forceps: half-angle of the jaw opening (rad) and the tool-local jaw tips (upper: +z, lower: -z).
double forceps_half_angle(double jaw);
void forceps_jaw_tips_local(const ToolSpec& spec, double jaw, Vec3* upper, Vec3* lower);

ToolColliders tool_colliders(const ToolSpec& spec, const ToolState& t);

// Closest point of segment [a, b] to p.
Vec3 closest_on_segment(const Vec3& a, const Vec3& b, const Vec3& p);
// Signed distance from a point to a box (negative inside), world units.
double box_signed_distance(const Box& b, const Vec3& p);
// Distance from a point to a capsule's surface (negative inside).
double capsule_signed_distance(const Capsule& c, const Vec3& p);

// ---- Per-kind behaviour (called by update_tools in tool_stapler.cpp) ------------------------------
// Forceps `tool`: jaw hysteresis, grasp (anchors added) and release (anchors removed), events.
void update_forceps(const ToolContext& ctx, State& s, int tool, Events& ev);
// Is particle p held by forceps `tool`?
bool grasped_by(const State& s, int tool, uint32_t p);

// Stapler measurements of one fork (also used by tests and scoring).
struct ForkReading {
  bool inside = false;  // tip within the lumen of `limb`
  int limb = -1;
  double depth = 0;     // m
  int layers = 0;
};
ForkReading read_fork(const ToolContext& ctx, const State& s, int tool);
// Centre of layer i of limb l from the current particle positions.
Vec3 layer_centroid(const ToolContext& ctx, const State& s, int limb, int layer);
// Cut link of layer 0 of `limb`: the link (j, j + 1) crossed by the plane through point `on_plane`
// with normal `n`, on the side of the limb that `towards` points to. -1 when the plane misses.
int cut_link(const ToolContext& ctx, const State& s, int limb, const Vec3& on_plane, const Vec3& n,
             const Vec3& towards);
// Two forks: of the crossed links, the one nearest the blade line (through `blade`, direction u).
int cut_link_near_blade(const ToolContext& ctx, const State& s, int limb, const Vec3& on_plane, const Vec3& n,
                        const Vec3& blade, const Vec3& u);

}  // namespace sim
