// Things that happen during a step, one struct per kind. The simulator fills them in; JSON is only
// written at the record boundary (record/event_json.hpp: the session writer, the CLI's output) and
// read back by the session reader into the same structs.
//
// Numbers: counts, indices and steps are integers. Real numbers are rounded when the event is made
// to the resolution they carry (event_round: lengths to 1 um = 0.001 mm, angles to 0.001 deg, the
// jaw to 1e-4, link offsets to 0.001 link, an instability's value to 1e-6 of its unit), so that the
// JSON (shortest round-trip formatting) shows e.g. 0.509, not 0.5089999999999956, and a value read
// back and rounded again is the same double. No wall-clock time is in an event (split/join timings
// are in StepResult::timings): the events of two identical runs are identical.
#pragma once
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "sim/split_join_stats.hpp"

namespace sim {

// Resolutions, as steps per unit (x is rounded to a multiple of 1 / steps).
inline constexpr double kEventMmSteps = 1000;      // lengths in mm: 1 um
inline constexpr double kEventDegSteps = 1000;     // angles in degrees
inline constexpr double kEventJawSteps = 10000;    // jaw opening in [0, 1]
inline constexpr double kEventLinkSteps = 1000;    // offsets along a ring, in links
inline constexpr double kEventValueSteps = 1e6;    // an instability's measured value
// x rounded to the nearest multiple of 1 / steps (halves away from zero); non-finite x unchanged.
// The division by the integer steps makes the result the double nearest to the decimal value.
inline double event_round(double x, double steps) {
  if (!std::isfinite(x)) return x;
  return std::round(x * steps) / steps;
}

struct GraspEvent {
  std::string tool;
  int64_t particles = 0;                 // anchored
  std::map<std::string, int64_t> limbs;  // anchored particles per limb name (limbs with none left out)
  double jaw = 0;
  bool operator==(const GraspEvent&) const = default;
};
struct ReleaseEvent {
  std::string tool;
  int64_t particles = 0;  // anchors removed
  double jaw = 0;
  bool operator==(const ReleaseEvent&) const = default;
};
struct InsertEvent {
  std::string tool, limb, intended_limb;
  double depth_mm = 0;
  bool operator==(const InsertEvent&) const = default;
};
struct WithdrawEvent {
  std::string tool, limb;  // limb empty if unknown
  bool operator==(const WithdrawEvent&) const = default;
};
// The two forks' relative pose when the stapler locks or unlocks.
struct StaplerPose {
  double angle_deg = 0, heel_offset_mm = 0, lateral_mm = 0, jaw = 0;
  bool operator==(const StaplerPose&) const = default;
};
struct LockEvent {
  StaplerPose pose;
  bool operator==(const LockEvent&) const = default;
};
struct UnlockEvent {
  StaplerPose pose;
  std::string reason;
  bool operator==(const UnlockEvent&) const = default;
};
struct FireRefusedEvent {
  double angle_deg = 0, depth_anvil_mm = 0, depth_cartridge_mm = 0;
  int64_t layers_anvil = 0, layers_cartridge = 0;
  std::string reason;
  bool operator==(const FireRefusedEvent&) const = default;
};
// What scoring needs at the fire (issue 13): the stapler geometry, the lock step (compression time
// = fire step - lock step) and, per limb, the antimesenteric index and the signed circular offset
// dj of the cut (the middle of link (j_c, j_c + 1), at j_c + 1/2) from it, in links.
struct FireEvent {
  double angle_deg = 0, depth_anvil_mm = 0, depth_cartridge_mm = 0;
  int64_t layers_anvil = 0, layers_cartridge = 0, layers_cut = 0;
  std::string limb_a, limb_b;  // limb names (anvil, cartridge)
  int64_t jc_a = 0, jc_b = 0;
  double heel_offset_mm = 0, lateral_mm = 0, jaw = 0;
  int64_t lock_step = -1;
  int64_t am_a = -1, am_b = -1;  // -1: unknown (rows of builds before issue 13)
  double dj_a = 0, dj_b = 0;
  bool operator==(const FireEvent&) const = default;
};
// The cut a split and join carried out (limb indices into Scene::limbs).
struct CutSpec {
  int64_t layers_cut = 0, limb_a = 0, limb_b = 0, jc_a = 0, jc_b = 0;
  int64_t layers_requested = -1;  // >= 0: the stapler asked for more layers than could be cut
  bool operator==(const CutSpec&) const = default;
};
struct SplitEvent {
  CutSpec cut;
  SplitStats stats;
  bool operator==(const SplitEvent&) const = default;
};
struct JoinEvent {
  CutSpec cut;
  JoinStats stats;  // max_*_mm rounded as lengths
  // The options the join ran with.
  bool rebuild_bending = false, conforming_seam = false, seam_at_cut = false;
  std::string rest_length;  // "current" | "removed_average"
  // The seam the join built: "bridged" (strips of new triangles, SplitJoinOptions::bridge with
  // L_c >= 2), "merged" or "merged_at_cut" (the two limbs' seam points identified).
  std::string seam;
  double end_u = 0;
  bool operator==(const JoinEvent&) const = default;
};
struct SplitRejectedEvent {
  std::string reason;
  int64_t layers_cut = 0, jc_a = 0, jc_b = 0;
  bool operator==(const SplitRejectedEvent&) const = default;
};
struct RejectedSampleEvent {
  std::string tool;  // as given (may name no tool of the scene)
  int64_t device_time_us = 0;
  std::string reason;
  int64_t index = 0;  // position in the frame
  bool operator==(const RejectedSampleEvent&) const = default;
};
struct InstabilityEvent {
  std::string reason;
  std::vector<uint32_t> particles;  // the first few offenders
  double value = 0;  // may be non-finite (NaN equals NaN here)
  std::string remedy;  // what to change (smaller dt, another integrator, ...); may be empty
  bool operator==(const InstabilityEvent& o) const {
    return reason == o.reason && particles == o.particles && remedy == o.remedy &&
           (value == o.value || (std::isnan(value) && std::isnan(o.value)));
  }
};

using EventData = std::variant<GraspEvent, ReleaseEvent, InsertEvent, WithdrawEvent, LockEvent, UnlockEvent,
                               FireEvent, FireRefusedEvent, SplitEvent, JoinEvent, SplitRejectedEvent,
                               RejectedSampleEvent, InstabilityEvent>;

// The kind names as stored (events.kind), in EventData's order.
inline constexpr std::string_view kEventKinds[] = {"grasp", "release",      "insert",        "withdraw",
                                                   "lock",  "unlock",       "fire",          "fire-refused",
                                                   "split", "join",         "split-rejected", "rejected-sample",
                                                   "instability"};
static_assert(std::size(kEventKinds) == std::variant_size_v<EventData>);

struct Event {
  int64_t step = 0;
  EventData data;
  std::string_view kind() const { return kEventKinds[data.index()]; }
  template <class T>
  const T* as() const { return std::get_if<T>(&data); }
  bool operator==(const Event&) const = default;
};
using Events = std::vector<Event>;

}  // namespace sim
