// Scoring of one recorded session (issue 13): timing, motion, force, stapler depth alignment and
// handling metrics, and the leak-risk index made of named components. Every metric and component
// is defined in scoring/METRICS.md; the JSON form is schemas/score.schema.json.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scoring/config.hpp"
#include "scoring/step_observer.hpp"

namespace scoring {



struct Metric {
  std::string id;
  std::string group;  // timing | motion | force | alignment | handling
  std::string tool;   // tool name, "" = the whole session (null in JSON)
  std::optional<double> value;  // none: could not be measured (e.g. no fire, no replay)
  std::string unit;
  std::optional<int64_t> step;  // the step where it was measured (end of the interval)
  bool lower_is_better = true;
  std::string definition;
  std::string limb;  // for per-limb metrics: the limb (its fork is `tool`)
};

struct LeakComponent {
  std::string id;
  std::optional<double> raw;  // none: not measurable in this session (score then per `note`)
  std::string unit;
  double threshold = 0, saturation = 0, weight = 0;
  double score = 0;   // 0 (fine) .. 1 (worst)
  double points = 0;  // weight * score
  std::string note;   // why raw is missing, or what it is made of
};

struct NotAssessed {
  std::string id, reason;
};

struct LeakRisk {
  double index = 0;  // 0..100 = 100 * sum(points) / sum(weights of the components)
  std::string band;  // low | moderate | high
  std::vector<LeakComponent> components;
  std::vector<NotAssessed> not_assessed;
};

struct SessionInfo {
  std::string file, digest, scene_digest, study, participant, cohort, experience, status, build;
  std::optional<int64_t> attempt;
  bool synthetic = false;
  int64_t steps = 0;
  double dt_s = 0;
};

// What the debrief report plots (not part of the score JSON).
struct Phase {
  std::string name;
  int64_t from_step = 0, to_step = 0;
};
struct Series {
  double every_s = 0.05;                        // sample spacing
  std::vector<double> t_s;                      // times
  std::vector<std::string> tools;               // tool names, index of the rows below
  std::vector<std::vector<double>> speed_mm_s;  // per tool, filtered tip speed
  std::vector<std::vector<double>> force_N;     // per tool, |tissue force| (empty without replay)
  std::vector<std::vector<double>> jaw;         // per tool
};

struct ScoreResult {
  SessionInfo session;
  std::vector<Metric> metrics;
  LeakRisk leak_risk;
  std::vector<std::string> headline;
  bool with_replay = false;
  // For the report.
  std::vector<Phase> phases;
  std::vector<std::pair<int64_t, std::string>> key_events;  // (step, kind) of insert, lock, fire, join ...
  Series series;

  const Metric* metric(const std::string& id, const std::string& tool = "") const;
};

// The observers a live recording runs (cmd_record --score) so that the recorded session can be
// scored without a replay: the same ones replay_observe runs.
class LiveObservers {
 public:
  explicit LiveObservers(const ScoringConfig& cfg);
  ~LiveObservers();
  std::vector<StepObserver*> observers();
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Scores a session file. with_replay: re-simulate it for the force, strain and seam metrics
// (otherwise they are null and the leak-risk components that need them are listed as
// not assessed). Throws sim::InputError for an unreadable session.
ScoreResult score_session(const std::string& db_path, const ScoringConfig& cfg, bool with_replay);
// The same with observers that already watched the session's steps live.
ScoreResult score_session_observed(const std::string& db_path, const ScoringConfig& cfg, LiveObservers& live);

// Deterministic JSON (schemas/score.schema.json): fixed key order, numbers with at most 6 decimals.
std::string to_json(const ScoreResult& r);

// Reads back a score JSON file (metrics and leak risk; for --reference). Throws sim::InputError.
ScoreResult score_from_json(const std::string& text, const std::string& file);

}  // namespace scoring
