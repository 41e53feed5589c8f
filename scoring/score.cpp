// score_session: the metric groups and the leak risk put together; the score JSON.
#include "scoring/score.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "scoring/metrics.hpp"
#include "scoring/replay_observe.hpp"
#include "sim/error.hpp"
#include "sim/step_clock.hpp"

namespace scoring {

const Metric* ScoreResult::metric(const std::string& id, const std::string& tool) const {
  return find_metric(metrics, id, tool);
}

struct LiveObservers::Impl {
  explicit Impl(const ScoringConfig& cfg) : strain(cfg.strain_limit) {}
  ForceObserver force;
  StrainObserver strain;
  SeamObserver seam;
};

LiveObservers::LiveObservers(const ScoringConfig& cfg) : impl_(std::make_unique<Impl>(cfg)) {}
LiveObservers::~LiveObservers() = default;
std::vector<StepObserver*> LiveObservers::observers() { return {&impl_->force, &impl_->strain, &impl_->seam}; }

namespace {

ScoreResult assemble(const std::string& db, const ScoringConfig& cfg, LiveObservers::Impl* obs) {
  const SessionData s = read_session(db);
  std::vector<Kinematics> kin;
  for (const ToolTrack& t : s.tools) kin.push_back(kinematics(t, s.dt, cfg));
  ScoreResult r;
  r.session = s.info;
  r.with_replay = obs != nullptr;
  const Timeline tl = timing_metrics(s, kin, cfg, r.metrics);
  motion_metrics(s, kin, tl, cfg, r.metrics);
  if (obs) {
    force_metrics(obs->force, cfg, r.metrics);
    strain_metrics(obs->strain, r.metrics);
  }
  alignment_metrics(s, r.metrics);
  if (obs) seam_metrics(obs->seam, r.metrics);
  handling_metrics(s, r.metrics);
  // Grouped in a fixed order (the report and the table print group by group).
  auto rank = [](const std::string& g) {
    const char* order[] = {"timing", "motion", "force", "alignment", "handling"};
    for (int i = 0; i < 5; ++i)
      if (g == order[i]) return i;
    return 5;
  };
  std::stable_sort(r.metrics.begin(), r.metrics.end(),
                   [&](const Metric& a, const Metric& b) { return rank(a.group) < rank(b.group); });
  r.leak_risk = leak_risk(s, r.metrics, obs != nullptr, cfg);
  r.headline = cfg.headline;
  r.phases = tl.phases;
  // Key events for the report's frames: each fork's first insertion, the lock, fire and join.
  std::map<std::string, bool> seen;
  for (const sim::Event& e : s.events) {
    if (const auto* ins = e.as<sim::InsertEvent>()) {
      if (!seen["insert " + ins->tool]) r.key_events.push_back({e.step, "insert " + ins->tool});
      seen["insert " + ins->tool] = true;
    } else if ((e.as<sim::FireEvent>() || e.as<sim::JoinEvent>()) && !seen[std::string(e.kind())]) {
      r.key_events.push_back({e.step, std::string(e.kind())});
      seen[std::string(e.kind())] = true;
    }
  }
  if (tl.lock >= 0) r.key_events.push_back({tl.lock, "lock"});
  if (tl.end >= 0) r.key_events.push_back({tl.end, "withdrawn"});
  std::sort(r.key_events.begin(), r.key_events.end());
  // Series for the plots.
  Series& se = r.series;
  const int64_t every = sim::StepClock(s.dt).steps_in(se.every_s, 1);
  for (const ToolTrack& t : s.tools) se.tools.push_back(t.name);
  se.speed_mm_s.assign(s.tools.size(), {});
  se.jaw.assign(s.tools.size(), {});
  if (obs) se.force_N.assign(s.tools.size(), {});
  for (int64_t k = 0; k < s.steps; k += every) {
    se.t_s.push_back(k * s.dt);
    for (size_t t = 0; t < s.tools.size(); ++t) {
      se.speed_mm_s[t].push_back(kin[t].speed_mm_s[k]);
      se.jaw[t].push_back(s.tools[t].jaw[k]);
      if (obs) {
        const auto& f = obs->force.magnitude_N[t];
        // Largest force in the interval, so that short peaks show.
        double mx = 0;
        for (int64_t i = k; i < k + every && i < static_cast<int64_t>(f.size()); ++i) mx = std::max(mx, double(f[i]));
        se.force_N[t].push_back(mx);
      }
    }
  }
  return r;
}

// ---- JSON ----------------------------------------------------------------------------------------

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", v);
  std::string s = b;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  return s;
}
std::string str(const std::string& s) { return nlohmann::json(s).dump(); }
std::string opt(const std::optional<double>& v) { return v ? num(*v) : "null"; }
std::string opt(const std::optional<int64_t>& v) { return v ? std::to_string(*v) : "null"; }
std::string str_or_null(const std::string& s) { return s.empty() ? "null" : str(s); }

}  // namespace

ScoreResult score_session(const std::string& db_path, const ScoringConfig& cfg, bool with_replay) {
  if (!with_replay) return assemble(db_path, cfg, nullptr);
  LiveObservers live(cfg);
  replay_observe(db_path, live.observers());
  return assemble(db_path, cfg, &live.impl());
}

ScoreResult score_session_observed(const std::string& db_path, const ScoringConfig& cfg, LiveObservers& live) {
  return assemble(db_path, cfg, &live.impl());
}

std::string to_json(const ScoreResult& r) {
  std::string o;
  const SessionInfo& s = r.session;
  o += "{\n  \"format\": \"staplesim-score\",\n  \"version\": 1,\n";
  o += "  \"session\": {\"file\": " + str(s.file) + ", \"digest\": " + str(s.digest) + ", \"scene_digest\": " +
       str(s.scene_digest) + ", \"study\": " + str_or_null(s.study) + ", \"participant\": " + str_or_null(s.participant) +
       ", \"cohort\": " + str_or_null(s.cohort) + ", \"attempt\": " + opt(s.attempt) + ", \"experience\": " +
       str_or_null(s.experience) + ", \"synthetic\": " + (s.synthetic ? "true" : "false") + ", \"status\": " +
       str(s.status) + ", \"build\": " + str(s.build) + ", \"steps\": " + std::to_string(s.steps) + ", \"dt_s\": " +
       num(s.dt_s) + "},\n";
  o += "  \"with_replay\": " + std::string(r.with_replay ? "true" : "false") + ",\n";
  o += "  \"metrics\": [\n";
  for (size_t i = 0; i < r.metrics.size(); ++i) {
    const Metric& m = r.metrics[i];
    o += "    {\"id\": " + str(m.id) + ", \"group\": " + str(m.group) + ", \"tool\": " + str_or_null(m.tool) +
         ", \"limb\": " + str_or_null(m.limb) + ", \"value\": " + opt(m.value) + ", \"unit\": " + str(m.unit) +
         ", \"step\": " + opt(m.step) + ", \"lower_is_better\": " + (m.lower_is_better ? "true" : "false") +
         ", \"definition\": " + str(m.definition) + "}" + (i + 1 < r.metrics.size() ? ",\n" : "\n");
  }
  o += "  ],\n";
  const LeakRisk& lr = r.leak_risk;
  o += "  \"leak_risk\": {\n    \"index\": " + num(lr.index) + ",\n    \"band\": " + str(lr.band) +
       ",\n    \"model_based_training_index\": true,\n    \"components\": [\n";
  for (size_t i = 0; i < lr.components.size(); ++i) {
    const LeakComponent& c = lr.components[i];
    o += "      {\"id\": " + str(c.id) + ", \"raw\": " + opt(c.raw) + ", \"unit\": " + str(c.unit) +
         ", \"threshold\": " + num(c.threshold) + ", \"saturation\": " + num(c.saturation) + ", \"weight\": " +
         num(c.weight) + ", \"score\": " + num(c.score) + ", \"points\": " + num(c.points) + ", \"note\": " +
         str(c.note) + "}" + (i + 1 < lr.components.size() ? ",\n" : "\n");
  }
  o += "    ],\n    \"not_assessed\": [\n";
  for (size_t i = 0; i < lr.not_assessed.size(); ++i)
    o += "      {\"id\": " + str(lr.not_assessed[i].id) + ", \"reason\": " + str(lr.not_assessed[i].reason) + "}" +
         (i + 1 < lr.not_assessed.size() ? ",\n" : "\n");
  o += "    ]\n  },\n  \"headline\": [";
  for (size_t i = 0; i < r.headline.size(); ++i) o += (i ? ", " : "") + str(r.headline[i]);
  o += "]\n}\n";
  return o;
}

ScoreResult score_from_json(const std::string& text, const std::string& file) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || j.value("format", "") != "staplesim-score")
    throw sim::InputError(file, "format", "not a staplesim-score file");
  ScoreResult r;
  try {
    const auto& s = j.at("session");
    r.session.file = s.at("file").get<std::string>();
    r.session.digest = s.at("digest").get<std::string>();
    for (const auto& m : j.at("metrics")) {
      Metric x;
      x.id = m.at("id").get<std::string>();
      x.group = m.at("group").get<std::string>();
      if (m.at("tool").is_string()) x.tool = m["tool"].get<std::string>();
      if (m.at("value").is_number()) x.value = m["value"].get<double>();
      x.unit = m.at("unit").get<std::string>();
      x.lower_is_better = m.at("lower_is_better").get<bool>();
      r.metrics.push_back(std::move(x));
    }
    r.leak_risk.index = j.at("leak_risk").at("index").get<double>();
    r.leak_risk.band = j.at("leak_risk").at("band").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw sim::InputError(file, "metrics", std::string("malformed score file: ") + e.what());
  }
  return r;
}

}  // namespace scoring
