// One session as the study sees it: a score file (format "staplesim-score", written by
// scoring::to_json or `staplesim score --json`) plus, optionally, the session's questionnaire
// answers (member "questionnaire" that `staplesim study --scores-out` adds; a score file without it
// has no answers).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "record/session_types.hpp"

namespace scoring {

struct StudyMetric {
  // id: the study's key, the score file's id, plus "." + tool for a per-tool metric (path_length.anvil);
  // base_id: the score file's id.
  std::string id, base_id, group, tool, unit, definition;
  std::optional<double> value;
  bool lower_is_better = true;
};

struct StudyComponent {
  std::string id, unit;
  std::optional<double> raw, points;
};

struct SessionScore {
  std::string source;  // the score file or session it came from (for messages only, never in outputs)
  std::string file, digest, scene_digest, study, participant, cohort, experience, status, build;
  std::optional<int64_t> attempt;
  bool synthetic = false;
  int64_t steps = 0;
  std::vector<StudyMetric> metrics;
  std::optional<double> leak_index;
  std::string leak_band;
  std::vector<StudyComponent> components;
  std::vector<std::string> headline;
  std::string q_instrument, q_version;
  std::vector<record::QuestionnaireAnswer> answers;
};

// Throws sim::InputError naming `source` and the JSON path.
SessionScore parse_session_score(const std::string& json_text, const std::string& source);
SessionScore load_session_score(const std::string& path);

// The score JSON text with the session's questionnaire (instrument, version, answers) added as
// member "questionnaire" (pretty-printed like the input; other members untouched).
std::string add_questionnaire(const std::string& score_json, const std::string& instrument, const std::string& version,
                              const std::vector<record::QuestionnaireAnswer>& answers);

}  // namespace scoring
