// The leak-risk index: named components, each scored 0..1 between its threshold and saturation and
// weighted (scoring configuration). A model-based training index, not a calibrated clinical
// probability.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "scoring/metrics.hpp"

namespace scoring {

namespace {

std::optional<double> value_of(const std::vector<Metric>& m, const std::string& id, const std::string& tool = "") {
  const Metric* x = find_metric(m, id, tool);
  return x ? x->value : std::nullopt;
}

// Seam integrity problems from the split and join events.
double seam_problems(const SessionData& s, std::string* what) {
  double n = 0;
  for (const sim::Event& e : s.events) {
    if (e.as<sim::SplitRejectedEvent>()) {
      ++n;
      *what += "split refused; ";
    } else if (const auto* j = e.as<sim::JoinEvent>()) {
      if (j->stats.seam_links_added != 2 * j->cut.layers_cut) {
        ++n;
        *what += "seam links " + std::to_string(j->stats.seam_links_added) + " != 2 L_c; ";
      }
    } else if (const auto* sp = e.as<sim::SplitEvent>()) {
      int64_t f = 0;
      for (const int x : sp->stats.label_fallbacks) f += x;
      if (f > 0) {
        ++n;
        *what += std::to_string(f) + " split label fallbacks; ";
      }
    }
  }
  return n;
}

}  // namespace

LeakRisk leak_risk(const SessionData& s, const std::vector<Metric>& m, bool with_replay, const ScoringConfig& cfg) {
  LeakRisk lr;
  bool fired = false;
  for (const sim::Event& e : s.events) fired = fired || e.as<sim::FireEvent>();
  double points = 0, weights = 0;
  for (const ComponentConfig& c : cfg.components) {
    LeakComponent k;
    k.id = c.id;
    k.unit = c.unit;
    k.threshold = c.threshold;
    k.saturation = c.saturation;
    k.weight = c.weight;
    bool needs_fire = true;
    if (c.id == "compression_time") {
      k.raw = value_of(m, "compression_time");
    } else if (c.id == "antimesenteric_misalignment") {
      std::optional<double> worst;
      for (const Metric& x : m) {
        if (x.id != "antimesenteric_error_links" || !x.value) continue;
        for (const LimbInfo& l : s.limbs)
          if (l.name == x.limb) {
            const double deg = std::max(0.0, *x.value - 0.5) * 360.0 / l.per_layer;
            worst = worst ? std::max(*worst, deg) : deg;
          }
      }
      k.raw = worst;
      k.note = "worse limb, beyond the 1/2-link floor of the grid";
    } else if (c.id == "incomplete_insertion") {
      k.raw = value_of(m, "min_insertion_ratio");
    } else if (c.id == "depth_mismatch") {
      k.raw = value_of(m, "depth_mismatch_mm");
    } else if (c.id == "fork_parallelism") {
      k.raw = value_of(m, "fork_angle_deg");
    } else if (c.id == "staple_line_tension") {
      if (!with_replay) {
        lr.not_assessed.push_back({c.id, "needs the replayed state (score with the replay)"});
        continue;
      }
      k.raw = value_of(m, "seam_strain_max");
    } else if (c.id == "handling_errors") {
      needs_fire = false;
      k.raw = value_of(m, "refused_fires").value_or(0) + value_of(m, "unlocks_before_fire").value_or(0) +
              value_of(m, "reinsertions").value_or(0);
      k.note = "refused fires + unlocks before the fire + re-insertions";
    } else if (c.id == "seam_integrity") {
      std::string what;
      k.raw = seam_problems(s, &what);
      if (!what.empty()) what.resize(what.size() - 2);
      k.note = what.empty() ? "seam links = 2 L_c, no label fallback, split done" : what;
    }
    if (k.raw) {
      k.score = std::clamp((*k.raw - c.threshold) / (c.saturation - c.threshold), 0.0, 1.0);
    } else {
      // Not measurable: without a fire there is no anastomosis, which is the worst outcome.
      k.score = 1;
      k.note = fired || !needs_fire ? "not measurable in this session" : "the stapler never fired: no anastomosis";
    }
    k.points = k.weight * k.score;
    points += k.points;
    weights += k.weight;
    lr.components.push_back(std::move(k));
  }
  for (const NotAssessedConfig& n : cfg.not_assessed) lr.not_assessed.push_back({n.id, n.reason});
  lr.index = weights > 0 ? 100 * points / weights : 0;
  lr.band = lr.index >= cfg.band_high_from ? "high" : lr.index >= cfg.band_moderate_from ? "moderate" : "low";
  return lr;
}

}  // namespace scoring
