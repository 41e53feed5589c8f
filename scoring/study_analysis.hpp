// A validation study over scored sessions (issue 14): inclusion, per-cohort descriptive
// statistics, between-cohort tests, face validity, learning curves and CUSUM. Everything is a pure
// function of the set of sessions: sessions are sorted (cohort, participant, attempt, digest) first,
// so neither the order of the inputs nor the number of scoring threads changes a byte of the result.
//
// Inclusion (every exclusion is listed with its reason, never silently dropped):
//  - status other than "completed"                         -> "failed session (status ...)"
//  - empty cohort                                          -> "no cohort"
//  - scene digest other than the study's scene             -> "another scene (...)"; the study's
//    scene is the one most sessions have (ties: the smallest digest), or StudyOptions::scene_digest
//  - the same session digest a second time                 -> "duplicate of <source>"
// Cohorts are ordered novice, intermediate, expert, then any others by name.
// Between cohorts, per metric (sessions with a value; Holm across the metrics of each family):
//  - two or more cohorts: Mann-Whitney U for every pair of cohorts (stats_mann_whitney.hpp);
//  - three or more: Kruskal-Wallis H and Dunn's pairwise z (Holm within the pairs).
// Learning curves: the headline metrics (and the leak-risk index) per participant over attempts,
// cohort median per attempt, the expert band = expert cohort's quartiles over all its sessions.
// "improved" = the cohort's median at its last attempt is better than at its first.
// CUSUM: an attempt fails when worse than the proficiency level: given per metric, else the expert
// cohort's worse quartile (q3 when lower is better, q1 otherwise) — most expert attempts pass it.
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "scoring/stats_cronbach.hpp"
#include "scoring/stats_cusum.hpp"
#include "scoring/stats_descriptive.hpp"
#include "scoring/stats_kruskal_wallis.hpp"
#include "scoring/stats_mann_whitney.hpp"
#include "scoring/study_input.hpp"
#include "scoring/study_questionnaire.hpp"

namespace scoring {

struct StudyOptions {
  std::string scene_digest;                   // empty: the most common one
  std::map<std::string, double> proficiency;  // metric id -> CUSUM proficiency level
  stats::CusumParams cusum;
  // Instruments the answers refer to (item texts, scales, reverse-scored flags), by instrument id.
  std::map<std::string, Instrument> instruments;
};

struct ExcludedSession {
  SessionScore s;
  std::string reason;
};

struct MetricInfo {
  std::string id, group, unit, definition;
  bool lower_is_better = true;
  bool headline = false;
};

struct PairTest {
  int a = 0, b = 0;  // cohort indices
  stats::MannWhitney mw;
  double p_holm = 0;  // across metrics, for this pair
};

struct MetricStudy {
  MetricInfo info;
  std::vector<std::vector<double>> values;  // per cohort, sessions with a value, in session order
  std::vector<int> missing;                 // per cohort, sessions without a value
  std::vector<stats::Summary> summary;      // per cohort
  std::vector<PairTest> pairs;
  std::optional<stats::KruskalWallis> kw;
  double kw_p_holm = 0;
};

struct ItemStudy {
  std::string id, text, domain;
  int scale = 5;
  bool reverse_scored = false;
  std::vector<std::vector<double>> scored;  // per cohort: scored values (reverse items reversed)
  std::vector<stats::Summary> summary;
  std::vector<double> share_favourable;     // per cohort: share of scored values >= scale - 1 (4-5 of 5)
  std::vector<int> declined;
};

struct FaceValidity {
  std::string instrument, version;
  std::vector<ItemStudy> items;
  stats::CronbachAlpha alpha;                  // all participants
  std::vector<stats::CronbachAlpha> alpha_by_cohort;
  int participants = 0;
};

struct ParticipantCurve {
  std::string participant;
  int cohort = 0;
  std::vector<std::pair<int64_t, double>> points;  // (attempt, value) by attempt
  stats::Cusum cusum;
};

struct LearningCurve {
  std::string metric;
  bool lower_is_better = true;
  std::vector<int64_t> attempts;                  // every attempt number seen
  std::vector<std::vector<std::optional<double>>> median;  // [cohort][attempt index]
  std::vector<std::optional<bool>> improved;       // per cohort (needs two attempts)
  std::optional<double> expert_q1, expert_q3, proficiency;
  std::string proficiency_source;
  std::vector<ParticipantCurve> participants;
};

struct StudyResult {
  std::vector<std::string> studies;  // distinct study ids of the included sessions
  std::string scene_digest;
  std::vector<std::string> cohorts;
  std::vector<SessionScore> included;  // sorted
  std::vector<ExcludedSession> excluded;
  std::vector<MetricStudy> metrics;    // metric order of the first included session, then new ones
  std::optional<FaceValidity> face;
  std::vector<std::string> notes;  // e.g. answers to an instrument that was not given
  std::vector<LearningCurve> learning;
  stats::CusumParams cusum;
  int cohort_index(const std::string& c) const;
};

StudyResult analyse_study(std::vector<SessionScore> sessions, const StudyOptions& options);

// Metric id of the leak-risk index in the study's tables.
inline constexpr const char* kLeakIndexId = "leak_risk.index";

}  // namespace scoring
