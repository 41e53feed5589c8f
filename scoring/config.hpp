// Scoring configuration (schemas/scoring.schema.json; shipped default sessions/scoring.default.json):
// the thresholds of the metrics and the weights and thresholds of the leak-risk components, each
// with its rationale and sources.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace scoring {

// One leak-risk component: score = 0 at `threshold` (or better), 1 at `saturation` (or worse),
// linear in between. higher_is_worse says which side is bad (saturation > threshold for it).
struct ComponentConfig {
  std::string id;
  double weight = 0;
  double threshold = 0, saturation = 1;
  std::string unit, rationale;
  std::vector<std::string> sources;
};

struct NotAssessedConfig {
  std::string id, reason;
};

struct ScoringConfig {
  std::string path;  // where it was loaded from ("" = built in)
  // Motion
  double lowpass_cutoff_hz = 10;      // zero-phase (forward-backward) 2nd-order Butterworth
  double motion_start_mm = 0.5;       // a tool has started moving once its tip is this far from its start
  double movement_speed_mm_s = 5;     // velocity-peak segmentation: a movement is above this speed ...
  double movement_min_s = 0.2;        // ... for at least this long
  double idle_speed_mm_s = 5;         // idle: every tool tip slower than this ...
  double idle_min_s = 1;              // ... for at least this long
  // Force and tissue damage
  double force_threshold_N = 0.25;    // time above this tool force counts
  double strain_limit = 0.3;          // link strain (l - l0) / l0 above this counts as damage
  // Leak risk
  std::vector<ComponentConfig> components;  // in the order they are reported
  std::vector<NotAssessedConfig> not_assessed;
  double band_moderate_from = 25, band_high_from = 50;
  std::vector<std::string> headline;

  const ComponentConfig* component(const std::string& id) const;
};

// Reads and validates a scoring configuration; throws sim::InputError naming the file and field.
ScoringConfig load_scoring_config(const std::string& path);
// The shipped default (sessions/scoring.default.json under the data directory given).
ScoringConfig default_scoring_config(const std::string& data_dir);

}  // namespace scoring
