// Scoring the sessions of a study in parallel (issue 14): each session is scored by
// scoring::score_session (scoring/score.hpp) on one of `jobs` threads and its score JSON gets the
// session's questionnaire answers added (study_input.hpp). Results are returned in input order,
// each a pure function of its file, so the thread count never changes them.
#pragma once
#include <string>
#include <vector>

namespace scoring {

struct StudyScoringOptions {
  std::string config_path;  // empty: the shipped scoring configuration under data_dir
  std::string data_dir;
  bool with_replay = false;
  int jobs = 0;             // 0: hardware threads
};

struct ScoredSession {
  std::string path;
  std::string json;   // score JSON (with "questionnaire" when the session has answers)
  std::string error;  // non-empty: the session could not be scored (message)
};

std::vector<ScoredSession> score_sessions(const std::vector<std::string>& dbs, const StudyScoringOptions& options);

}  // namespace scoring
