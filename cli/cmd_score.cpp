// staplesim score DB...: the metrics and the leak-risk index of recorded sessions (scoring/).
#include <CLI/CLI.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "cli/command.hpp"
#include "common/data_dir.hpp"
#include "scoring/reference.hpp"
#include "scoring/score.hpp"
#include "sim/error.hpp"

namespace fs = std::filesystem;

namespace {

struct ScoreOptions {
  std::vector<std::string> dbs;
  std::string json, csv, reference, config;
  int jobs = 1;
  bool no_replay = false, quiet = false;
};

struct Outcome {
  scoring::ScoreResult r;
  std::string error;
};

// Scores every path on `jobs` threads; results in input order whatever the number of threads.
std::vector<Outcome> score_all(const std::vector<std::string>& paths, const scoring::ScoringConfig& cfg, bool replay,
                               int jobs) {
  std::vector<Outcome> out(paths.size());
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next++) < paths.size();) {
      try {
        out[i].r = scoring::score_session(paths[i], cfg, replay);
      } catch (const std::exception& e) {
        out[i].error = e.what();
      }
    }
  };
  const int n = std::max(1, std::min<int>(jobs, static_cast<int>(paths.size())));
  std::vector<std::thread> th;
  for (int t = 1; t < n; ++t) th.emplace_back(work);
  work();
  for (std::thread& t : th) t.join();
  return out;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw sim::InputError(path, "", "cannot write the file");
}

std::string fmt(const std::optional<double>& v) {
  if (!v) return "-";
  char b[32];
  const double a = std::fabs(*v);
  std::snprintf(b, sizeof b, a != 0 && (a < 0.01 || a >= 1e5) ? "%.3g" : "%.2f", *v);
  return b;
}

std::string label(const scoring::Metric& m) { return m.tool.empty() ? m.id : m.id + " [" + m.tool + "]"; }

void print_table(const scoring::ScoreResult& r, const scoring::Reference* ref) {
  std::printf("session %s  (%s, %lld steps, %s)\n", r.session.file.c_str(), r.session.status.c_str(),
              static_cast<long long>(r.session.steps), r.with_replay ? "with replay" : "events and samples only");
  std::printf("  %-44s %10s %-7s %10s %6s  %s\n", "metric", "value", "unit", "expert", "pct", "verdict");
  std::string group;
  for (const scoring::Metric& m : r.metrics) {
    if (m.group != group) {
      group = m.group;
      std::printf("  -- %s\n", group.c_str());
    }
    std::string refv = "-", pct = "-", verdict = "-";
    if (ref && ref->sessions() > 0) {
      const double med = ref->median(m), p = ref->percentile(m);
      if (std::isfinite(med)) refv = fmt(med);
      if (std::isfinite(p)) {
        char b[16];
        std::snprintf(b, sizeof b, "%.0f", p);
        pct = b;
        verdict = p >= 10 ? "expert-like" : "below experts";
      } else if (!m.value) {
        verdict = "not measured";
      }
    }
    std::printf("  %-44s %10s %-7s %10s %6s  %s\n", label(m).c_str(), fmt(m.value).c_str(), m.unit.c_str(), refv.c_str(),
                pct.c_str(), verdict.c_str());
  }
  const scoring::LeakRisk& lr = r.leak_risk;
  std::printf("  leak-risk index %.1f / 100 (%s band; a model-based training index, not a clinical probability)\n",
              lr.index, lr.band.c_str());
  for (const scoring::LeakComponent& c : lr.components)
    std::printf("    %-30s raw %10s %-6s threshold %6s  score %.2f x weight %4.1f = %5.2f points%s%s\n", c.id.c_str(),
                fmt(c.raw).c_str(), c.unit.c_str(), fmt(c.threshold).c_str(), c.score, c.weight, c.points,
                c.note.empty() ? "" : "  ", c.note.c_str());
  for (const scoring::NotAssessed& n : lr.not_assessed)
    std::printf("    not assessed: %-22s %s\n", n.id.c_str(), n.reason.c_str());
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

std::string csv_num(const std::optional<double>& v) {
  if (!v) return "";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", *v);
  return b;
}

void write_csv(const std::string& path, const std::vector<Outcome>& all) {
  // Columns: the union of (metric, tool) in order of first appearance.
  std::vector<std::pair<std::string, std::string>> cols;
  std::set<std::pair<std::string, std::string>> seen;
  for (const Outcome& o : all)
    for (const scoring::Metric& m : o.r.metrics)
      if (seen.insert({m.id, m.tool}).second) cols.push_back({m.id, m.tool});
  std::string t = "file,digest,participant,cohort,status,leak_risk_index,leak_risk_band";
  for (const auto& [id, tool] : cols) t += "," + csv_cell(tool.empty() ? id : id + "." + tool);
  t += "\n";
  for (const Outcome& o : all) {
    if (!o.error.empty()) continue;
    const scoring::ScoreResult& r = o.r;
    t += csv_cell(r.session.file) + "," + r.session.digest + "," + csv_cell(r.session.participant) + "," +
         csv_cell(r.session.cohort) + "," + csv_cell(r.session.status) + "," + csv_num(r.leak_risk.index) + "," +
         r.leak_risk.band;
    for (const auto& [id, tool] : cols) {
      const scoring::Metric* m = r.metric(id, tool);
      t += "," + (m ? csv_num(m->value) : std::string());
    }
    t += "\n";
  }
  write_file(path, t);
}

std::vector<std::string> reference_files(const std::string& p) {
  std::vector<std::string> out;
  if (fs::is_directory(p)) {
    for (const auto& e : fs::directory_iterator(p)) {
      const std::string ext = e.path().extension().string();
      if (e.is_regular_file() && (ext == ".db" || ext == ".json")) out.push_back(e.path().string());
    }
    std::sort(out.begin(), out.end());
  } else {
    out.push_back(p);
  }
  return out;
}

int run(const ScoreOptions& o) {
  const scoring::ScoringConfig cfg =
      o.config.empty() ? scoring::default_scoring_config(common::data_dir()) : scoring::load_scoring_config(o.config);
  scoring::Reference ref;
  if (!o.reference.empty()) {
    if (!fs::exists(o.reference)) throw sim::InputError(o.reference, "", "no such reference file or directory");
    std::vector<std::string> dbs;
    for (const std::string& f : reference_files(o.reference)) {
      if (fs::path(f).extension() == ".json") ref.add(scoring::score_from_json(slurp(f), f));
      else dbs.push_back(f);
    }
    for (const Outcome& x : score_all(dbs, cfg, !o.no_replay, o.jobs)) {
      if (!x.error.empty()) throw std::runtime_error("reference: " + x.error);
      ref.add(x.r);
    }
    if (ref.sessions() == 0) throw sim::InputError(o.reference, "", "no reference sessions (.db or score .json) found");
  }
  const std::vector<Outcome> all = score_all(o.dbs, cfg, !o.no_replay, o.jobs);
  int code = cli::kOk;
  for (size_t i = 0; i < all.size(); ++i) {
    if (!all[i].error.empty()) {
      std::fprintf(stderr, "staplesim score: %s\n", all[i].error.c_str());
      code = cli::kBadInput;
      continue;
    }
    if (!o.quiet) print_table(all[i].r, o.reference.empty() ? nullptr : &ref);
  }
  if (!o.json.empty()) {
    if (o.dbs.size() == 1) {
      if (all[0].error.empty()) write_file(o.json, scoring::to_json(all[0].r));
    } else {
      fs::create_directories(o.json);
      for (size_t i = 0; i < all.size(); ++i)
        if (all[i].error.empty())
          write_file((fs::path(o.json) / (fs::path(o.dbs[i]).stem().string() + ".score.json")).string(),
                     scoring::to_json(all[i].r));
    }
  }
  if (!o.csv.empty()) write_csv(o.csv, all);
  return code;
}

cli::Registrar reg({"score", "score sessions: timing, motion, force, stapler alignment and the leak-risk index",
                    [](CLI::App& app) {
                      auto o = std::make_shared<ScoreOptions>();
                      app.add_option("db", o->dbs, "session database(s)")->required()->check(CLI::ExistingFile);
                      app.add_option("--json", o->json,
                                     "score JSON (schemas/score.schema.json); with several sessions a directory of "
                                     "<name>.score.json files");
                      app.add_option("--csv", o->csv, "one row per session");
                      app.add_option("--reference", o->reference,
                                     "expert sessions (.db or score .json, a file or a directory): percentiles");
                      app.add_option("--config", o->config, "scoring configuration (default sessions/scoring.default.json)")
                          ->check(CLI::ExistingFile);
                      app.add_option("--jobs", o->jobs, "sessions scored in parallel (results do not depend on it)")
                          ->check(CLI::PositiveNumber);
                      app.add_flag("--no-replay", o->no_replay,
                                   "events and samples only: no force, strain or seam metrics (much faster)");
                      app.add_flag("--quiet", o->quiet, "no table on standard output");
                      return [o] { return run(*o); };
                    }});

}  // namespace
