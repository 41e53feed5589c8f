// staplesim study: a validation study over sessions (scored here, in parallel) or over score files
// made elsewhere (--from-scores), written as study.json, CSV, SVG and report.html (issue 14).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/command.hpp"
#include "common/data_dir.hpp"
#include "scoring/study_analysis.hpp"
#include "scoring/study_output.hpp"
#include "scoring/study_questionnaire.hpp"
#include "scoring/study_scoring.hpp"
#include "sim/error.hpp"

namespace fs = std::filesystem;

namespace {

struct Options {
  std::vector<std::string> inputs, from_scores, instruments, proficiency;
  std::string out, scores_out, config, scene_digest;
  int jobs = 0;
  bool replay = false, scores_only = false;
  double p0 = 0.1, p1 = 0.3, alpha = 0.05, beta = 0.2;
};

// Files of `dir` ending in `ext`, sorted by name; a file stands for itself.
std::vector<std::string> expand(const std::string& p, const std::string& ext) {
  std::vector<std::string> out;
  if (fs::is_directory(p)) {
    for (const auto& e : fs::recursive_directory_iterator(p))
      if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path().string());
    std::sort(out.begin(), out.end());
  } else {
    if (!fs::exists(p)) throw sim::InputError(p, "", "no such file or directory");
    out.push_back(p);
  }
  return out;
}

int run(const Options& o) {
  if (o.inputs.empty() && o.from_scores.empty()) {
    std::fprintf(stderr, "staplesim study: give sessions (DIR|DB...) and/or --from-scores FILE...\n");
    return cli::kUsage;
  }
  if (o.out.empty() && !o.scores_only) {
    std::fprintf(stderr, "staplesim study: --out DIR is required (unless --scores-only)\n");
    return cli::kUsage;
  }
  if (o.scores_only && o.scores_out.empty()) {
    std::fprintf(stderr, "staplesim study: --scores-only needs --scores-out DIR\n");
    return cli::kUsage;
  }
  std::vector<std::string> dbs;
  for (const std::string& p : o.inputs)
    for (const std::string& f : expand(p, ".db")) dbs.push_back(f);
  std::vector<std::string> score_files;
  for (const std::string& p : o.from_scores)
    for (const std::string& f : expand(p, ".json")) score_files.push_back(f);

  scoring::StudyScoringOptions so;
  so.config_path = o.config;
  so.data_dir = common::data_dir();
  so.with_replay = o.replay;
  so.jobs = o.jobs;
  const std::vector<scoring::ScoredSession> scored = scoring::score_sessions(dbs, so);

  std::vector<scoring::SessionScore> sessions;
  int unreadable = 0;
  for (const scoring::ScoredSession& s : scored) {
    if (!s.error.empty()) {
      std::fprintf(stderr, "staplesim study: %s: %s (left out)\n", s.path.c_str(), s.error.c_str());
      ++unreadable;
      continue;
    }
    if (!o.scores_out.empty()) {
      fs::create_directories(o.scores_out);
      const std::string name = fs::path(s.path).stem().string() + ".score.json";
      std::ofstream f(fs::path(o.scores_out) / name, std::ios::binary | std::ios::trunc);
      f << s.json;
      if (!f) throw std::runtime_error("cannot write " + (fs::path(o.scores_out) / name).string());
    }
    sessions.push_back(scoring::parse_session_score(s.json, s.path));
  }
  if (o.scores_only) {
    std::printf("%zu score files in %s\n", sessions.size(), o.scores_out.c_str());
    return unreadable ? cli::kBadInput : cli::kOk;
  }
  for (const std::string& f : score_files) sessions.push_back(scoring::load_session_score(f));

  scoring::StudyOptions opt;
  opt.scene_digest = o.scene_digest;
  opt.cusum = {o.p0, o.p1, o.alpha, o.beta};
  for (const std::string& pv : o.proficiency) {
    const auto eq = pv.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "staplesim study: --proficiency expects METRIC=VALUE, not '%s'\n", pv.c_str());
      return cli::kUsage;
    }
    opt.proficiency[pv.substr(0, eq)] = std::stod(pv.substr(eq + 1));
  }
  std::vector<std::string> ins_files = o.instruments;
  const fs::path shipped = fs::path(common::data_dir()) / "questionnaires";
  if (fs::is_directory(shipped))
    for (const std::string& f : expand(shipped.string(), ".json")) ins_files.push_back(f);
  for (const std::string& f : ins_files) {
    scoring::Instrument ins = scoring::load_instrument(f);
    if (!opt.instruments.count(ins.id)) opt.instruments[ins.id] = ins;  // given ones before shipped ones
  }
  const scoring::StudyResult r = scoring::analyse_study(std::move(sessions), opt);
  scoring::write_study(r, o.out);
  std::printf("study: %zu sessions analysed (%zu cohorts), %zu excluded, %zu metrics -> %s\n", r.included.size(),
              r.cohorts.size(), r.excluded.size(), r.metrics.size(), o.out.c_str());
  for (const scoring::ExcludedSession& e : r.excluded)
    std::printf("  excluded %s (participant '%s'): %s\n", e.s.file.empty() ? e.s.digest.c_str() : e.s.file.c_str(),
                e.s.participant.c_str(), e.reason.c_str());
  return unreadable ? cli::kBadInput : cli::kOk;
}

cli::Registrar reg({"study", "validation study over sessions or score files: cohort statistics, face validity, learning curves",
                    [](CLI::App& app) {
                      auto o = std::make_shared<Options>();
                      app.add_option("sessions", o->inputs, "session files or folders of them (*.db)");
                      app.add_option("--out", o->out, "output folder (study.json, CSVs, plots/, report.html)");
                      app.add_option("--from-scores", o->from_scores,
                                     "score files (or folders of *.json) made elsewhere, merged in");
                      app.add_option("--scores-out", o->scores_out,
                                     "also write each scored session's score file (with its questionnaire) here");
                      app.add_flag("--scores-only", o->scores_only, "only score (into --scores-out), no study");
                      app.add_option("--jobs", o->jobs, "sessions scored at once (default: hardware threads)");
                      app.add_flag("--replay", o->replay, "score with replay (metrics that need the simulated state)");
                      app.add_option("--config", o->config, "scoring configuration (default: the shipped one)");
                      app.add_option("--instrument", o->instruments, "questionnaire instrument files (shipped ones are known)");
                      app.add_option("--scene-digest", o->scene_digest, "the study's scene (default: most sessions' scene)");
                      app.add_option("--proficiency", o->proficiency,
                                     "METRIC=VALUE: CUSUM proficiency level (default: expert worse quartile)");
                      app.add_option("--cusum-p0", o->p0, "acceptable failure rate (0.1)");
                      app.add_option("--cusum-p1", o->p1, "unacceptable failure rate (0.3)");
                      app.add_option("--cusum-alpha", o->alpha, "type I error (0.05)");
                      app.add_option("--cusum-beta", o->beta, "type II error (0.2)");
                      return [o] { return run(*o); };
                    }});

}  // namespace
