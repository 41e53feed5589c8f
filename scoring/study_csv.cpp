// The wide (one row per session) and tidy long (one row per session and metric) CSV of a study.
// RFC 4180 quoting; values in full precision (%.17g) so the CSV loses nothing.
#include <cmath>
#include <cstdio>
#include <set>

#include "scoring/study_output.hpp"

namespace scoring {
namespace {

std::string q(const std::string& s) {
  bool need = false;
  for (char c : s) need = need || c == ',' || c == '"' || c == '\n' || c == '\r';
  if (!need) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"') o += '"';
    o += c;
  }
  return o + "\"";
}

std::string full(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", *v);
  return b;
}

std::string col(const std::string& id, const std::string& unit) { return unit.empty() ? id : id + " [" + unit + "]"; }

std::optional<double> metric_value(const SessionScore& s, const std::string& id) {
  if (id == kLeakIndexId) return s.leak_index;
  for (const StudyMetric& m : s.metrics)
    if (m.id == id) return m.value;
  return std::nullopt;
}

}  // namespace

std::string fmt_num(double v) {
  if (!std::isfinite(v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string study_wide_csv(const StudyResult& r) {
  // Columns: the study's metrics (included sessions), then metrics only excluded sessions have,
  // then the leak-risk components in order of first appearance.
  std::vector<std::pair<std::string, std::string>> metrics;  // id, unit
  std::set<std::string> seen;
  for (const MetricStudy& m : r.metrics)
    if (m.info.id != kLeakIndexId && seen.insert(m.info.id).second) metrics.push_back({m.info.id, m.info.unit});
  std::vector<const SessionScore*> rows;
  for (const SessionScore& s : r.included) rows.push_back(&s);
  for (const ExcludedSession& e : r.excluded) rows.push_back(&e.s);
  for (const SessionScore* s : rows)
    for (const StudyMetric& m : s->metrics)
      if (seen.insert(m.id).second) metrics.push_back({m.id, m.unit});
  std::vector<std::pair<std::string, std::string>> comps;
  std::set<std::string> cseen;
  for (const SessionScore* s : rows)
    for (const StudyComponent& c : s->components)
      if (cseen.insert(c.id).second) comps.push_back({c.id, c.unit});

  std::string out = "session_digest,file,study,participant,cohort,attempt,experience,synthetic,build,status,included,exclusion_reason";
  for (const auto& [id, unit] : metrics) out += "," + q(col(id, unit));
  out += "," + q(col(kLeakIndexId, "points")) + ",leak_risk.band";
  for (const auto& [id, unit] : comps) out += "," + q(col("leak_risk." + id + ".raw", unit)) + "," + q(col("leak_risk." + id + ".points", "points"));
  out += "\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const SessionScore& s = *rows[i];
    const bool inc = i < r.included.size();
    out += q(s.digest) + "," + q(s.file) + "," + q(s.study) + "," + q(s.participant) + "," + q(s.cohort) + "," +
           (s.attempt ? std::to_string(*s.attempt) : "") + "," + q(s.experience) + "," + (s.synthetic ? "1" : "0") +
           "," + q(s.build) + "," + q(s.status) + "," + (inc ? "1" : "0") + "," +
           q(inc ? "" : r.excluded[i - r.included.size()].reason);
    for (const auto& [id, unit] : metrics) out += "," + full(metric_value(s, id));
    out += "," + full(s.leak_index) + "," + q(s.leak_band);
    for (const auto& [id, unit] : comps) {
      std::optional<double> raw, pts;
      for (const StudyComponent& c : s.components)
        if (c.id == id) { raw = c.raw; pts = c.points; }
      out += "," + full(raw) + "," + full(pts);
    }
    out += "\n";
  }
  return out;
}

std::string study_long_csv(const StudyResult& r) {
  std::string out = "session_digest,study,participant,cohort,attempt,metric,group,unit,value\n";
  for (const SessionScore& s : r.included)
    for (const MetricStudy& m : r.metrics)
      out += q(s.digest) + "," + q(s.study) + "," + q(s.participant) + "," + q(s.cohort) + "," +
             (s.attempt ? std::to_string(*s.attempt) : "") + "," + q(m.info.id) + "," + q(m.info.group) + "," +
             q(m.info.unit) + "," + full(metric_value(s, m.info.id)) + "\n";
  return out;
}

}  // namespace scoring
