// The pieces of scoring, exposed so that tests can feed them constructed inputs: the session as
// scoring reads it (SessionData), the kinematics of each tool tip, and one function per metric
// group. score.cpp puts them together.
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "scoring/config.hpp"
#include "scoring/score.hpp"
#include "scoring/step_observer.hpp"
#include "sim/event.hpp"
#include "sim/scene.hpp"
#include "sim/vec3.hpp"

namespace scoring {

// One tool's pose at every step (the pose applied at that step, held between samples; the start
// pose before the first sample).
struct ToolTrack {
  std::string name;
  sim::ToolKind kind = sim::ToolKind::Forceps;
  double length_mm = 0;
  std::vector<sim::Vec3> tip_mm;  // tool tip (local (length, 0, 0)), world, mm
  std::vector<sim::Quat> q;
  std::vector<double> jaw;
};

struct LimbInfo {
  std::string name;
  int layers = 0, per_layer = 0, antimesenteric = 0;
  double radius_mm = 0, spacing_mm = 0;
};

struct SessionData {
  SessionInfo info;
  double dt = 1e-3;
  int64_t steps = 0;
  std::vector<ToolTrack> tools;
  std::vector<LimbInfo> limbs;
  sim::Events events;
};

SessionData read_session(const std::string& path);

// Zero-phase low-pass: a 2nd-order Butterworth (bilinear transform, cutoff fc) run forwards then
// backwards, each pass started at rest on its first sample (steady state), so a constant signal
// passes unchanged and no lag is introduced.
std::vector<double> lowpass_zero_phase(const std::vector<double>& x, double dt, double fc);

// Filtered tip positions and speed per step.
struct Kinematics {
  std::vector<sim::Vec3> pos_mm;   // filtered
  std::vector<double> speed_mm_s;  // |central difference| of the filtered positions
  int64_t first_motion = -1;       // first step the raw tip is motion_start_mm from its start
};
Kinematics kinematics(const ToolTrack& t, double dt, const ScoringConfig& cfg);

// The task window and the phase steps the other groups use.
struct Timeline {
  int64_t start = -1, end = -1;  // first tool motion, last withdraw (steps)
  int64_t lock = -1, fire = -1;  // the lock the fire used, the fire
  std::vector<Phase> phases;
};

// Timing: task time, phase times, idle time.
Timeline timing_metrics(const SessionData& s, const std::vector<Kinematics>& k, const ScoringConfig& cfg,
                        std::vector<Metric>& out);
// Motion per tool in [tl.start, tl.end]: path, angular path, economy, speeds, movements, LDLJ.
void motion_metrics(const SessionData& s, const std::vector<Kinematics>& k, const Timeline& tl,
                    const ScoringConfig& cfg, std::vector<Metric>& out);
// Handling counts from the events: grasps, regrasps, insertions, fire attempts ...
void handling_metrics(const SessionData& s, std::vector<Metric>& out);
// Stapler depth alignment at the fire (from the fire event and the scene).
void alignment_metrics(const SessionData& s, std::vector<Metric>& out);

// Movements: maximal intervals [a, b] of speed above the threshold lasting >= min_s.
std::vector<std::pair<int64_t, int64_t>> movements(const std::vector<double>& speed, double dt, double threshold,
                                                   double min_s, int64_t from, int64_t to);
// LDLJ = -ln(T^3 / v_peak^2 * integral |d^2v/dt^2|^2 dt) over steps [a, b] of filtered positions.
double ldlj(const std::vector<sim::Vec3>& pos_mm, double dt, int64_t a, int64_t b);

// ---- Observers of the replayed (or live) state -----------------------------------------------

// |force the tissue applies to each tool| per step.
class ForceObserver : public StepObserver {
 public:
  void begin(const sim::World& w) override;
  void after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult&) override;
  std::vector<std::string> tools;
  std::vector<std::vector<float>> magnitude_N;  // per tool, per step
  double dt = 0;
};
void force_metrics(const ForceObserver& f, const ScoringConfig& cfg, std::vector<Metric>& out);

// Stretch-link strain above the limit (tissue damage proxy); seam links excluded.
class StrainObserver : public StepObserver {
 public:
  explicit StrainObserver(double limit) : limit_(limit) {}
  void begin(const sim::World& w) override;
  void after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult&) override;
  int64_t steps_over = 0, max_links_over = 0, max_links_step = -1, max_strain_step = -1;
  double max_strain = 0, dt = 0;

 private:
  double limit_;
};
void strain_metrics(const StrainObserver& s, std::vector<Metric>& out);

// At the fire: RMS distance of the antimesenteric particles of the cut layers from the cutting
// plane. At every withdraw after the fire (the last one counts; the end of the session if none):
// strain of the seam links.
class SeamObserver : public StepObserver {
 public:
  void after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult& r) override;
  void end(const sim::World& w) override;
  std::optional<double> am_plane_rms_mm;
  int64_t fire_step = -1, seam_step = -1;
  std::optional<double> seam_strain_max, seam_strain_mean;
  int64_t seam_links = 0;
  bool withdrawn_after_fire = false;

 private:
  void measure_seam(const sim::World& w);
};
void seam_metrics(const SeamObserver& s, std::vector<Metric>& out);

// Leak risk from the metrics (and the events, for seam integrity).
LeakRisk leak_risk(const SessionData& s, const std::vector<Metric>& metrics, bool with_replay,
                   const ScoringConfig& cfg);

// Small helpers.
void add_metric(std::vector<Metric>& out, const std::string& id, const std::string& group, const std::string& tool,
                std::optional<double> value, const std::string& unit, std::optional<int64_t> step, bool lower_is_better,
                const std::string& definition, const std::string& limb = "");
const Metric* find_metric(const std::vector<Metric>& m, const std::string& id, const std::string& tool = "");

// The tool an event names (grasp, release, insert, withdraw), else empty (scoring/timing.cpp).
std::string tool_of(const sim::Event& e);

}  // namespace scoring
