#include "scoring/config.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "sim/error.hpp"
#include "sim/json_read.hpp"

namespace scoring {

const ComponentConfig* ScoringConfig::component(const std::string& id) const {
  for (const ComponentConfig& c : components)
    if (c.id == id) return &c;
  return nullptr;
}

namespace {

// The component ids scoring computes (scoring/leak_risk.cpp); a configuration names each once.
const std::vector<std::string>& known_components() {
  static const std::vector<std::string> ids = {"compression_time",   "antimesenteric_misalignment",
                                               "incomplete_insertion", "depth_mismatch",
                                               "fork_parallelism",   "staple_line_tension",
                                               "handling_errors",    "seam_integrity"};
  return ids;
}

}  // namespace

ScoringConfig load_scoring_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::InputError(path, "", "cannot open the scoring configuration");
  std::stringstream ss;
  ss << in.rdbuf();
  const sim::jr::json j = sim::jr::parse(ss.str(), path);
  using sim::jr::Node;
  const Node r = sim::jr::root(j, path);
  r.require_object();
  r.only({"$schema", "format", "version", "description", "motion", "force", "leak_risk", "headline"});
  if (r.at("format").string() != "staplesim-scoring") r.at("format").fail("expected \"staplesim-scoring\"");
  r.at("version").integer(1, 1);
  ScoringConfig c;
  c.path = path;
  if (r.has("motion")) {
    const Node m = r.at("motion");
    m.require_object();
    m.only({"lowpass_cutoff_hz", "motion_start_mm", "movement_speed_mm_s", "movement_min_s", "idle_speed_mm_s",
            "idle_min_s", "rationale"});
    c.lowpass_cutoff_hz = sim::jr::opt_number(m, "lowpass_cutoff_hz", c.lowpass_cutoff_hz, 0.5, 100);
    c.motion_start_mm = sim::jr::opt_number(m, "motion_start_mm", c.motion_start_mm, 0, 100);
    c.movement_speed_mm_s = sim::jr::opt_number(m, "movement_speed_mm_s", c.movement_speed_mm_s, 1e-3, 1e4);
    c.movement_min_s = sim::jr::opt_number(m, "movement_min_s", c.movement_min_s, 0, 60);
    c.idle_speed_mm_s = sim::jr::opt_number(m, "idle_speed_mm_s", c.idle_speed_mm_s, 0, 1e4);
    c.idle_min_s = sim::jr::opt_number(m, "idle_min_s", c.idle_min_s, 0, 3600);
  }
  if (r.has("force")) {
    const Node f = r.at("force");
    f.require_object();
    f.only({"threshold_N", "strain_limit", "rationale"});
    c.force_threshold_N = sim::jr::opt_number(f, "threshold_N", c.force_threshold_N, 0, 1e4);
    c.strain_limit = sim::jr::opt_number(f, "strain_limit", c.strain_limit, 0, 100);
  }
  const Node lr = r.at("leak_risk");
  lr.require_object();
  lr.only({"bands", "components", "not_assessed"});
  const Node b = lr.at("bands");
  b.only({"moderate_from", "high_from"});
  c.band_moderate_from = b.at("moderate_from").number(0, 100);
  c.band_high_from = b.at("high_from").number(0, 100);
  if (!(c.band_moderate_from <= c.band_high_from)) b.at("high_from").fail("must not be below moderate_from");
  const Node comps = lr.at("components");
  std::set<std::string> seen;
  for (size_t i = 0; i < comps.size(); ++i) {
    const Node n = comps.at(i);
    n.require_object();
    n.only({"id", "weight", "threshold", "saturation", "unit", "rationale", "sources"});
    ComponentConfig cc;
    cc.id = n.at("id").string();
    const auto& known = known_components();
    if (std::find(known.begin(), known.end(), cc.id) == known.end()) n.at("id").fail("unknown component \"" + cc.id + "\"");
    if (!seen.insert(cc.id).second) n.at("id").fail("component \"" + cc.id + "\" given twice");
    cc.weight = n.at("weight").number(0, 1000);
    cc.threshold = n.at("threshold").number(-1e9, 1e9);
    cc.saturation = n.at("saturation").number(-1e9, 1e9);
    if (cc.threshold == cc.saturation) n.at("saturation").fail("must differ from threshold");
    cc.unit = n.at("unit").string();
    cc.rationale = n.at("rationale").string();
    const Node s = n.at("sources");
    for (size_t k = 0; k < s.size(); ++k) cc.sources.push_back(s.at(k).string());
    c.components.push_back(std::move(cc));
  }
  double wsum = 0;
  for (const ComponentConfig& cc : c.components) wsum += cc.weight;
  if (!(wsum > 0)) comps.fail("the weights must not all be zero");
  if (lr.has("not_assessed")) {
    const Node na = lr.at("not_assessed");
    for (size_t i = 0; i < na.size(); ++i) {
      const Node n = na.at(i);
      n.only({"id", "reason"});
      c.not_assessed.push_back({n.at("id").string(), n.at("reason").string()});
    }
  }
  if (r.has("headline")) {
    const Node h = r.at("headline");
    for (size_t i = 0; i < h.size(); ++i) c.headline.push_back(h.at(i).string());
  }
  return c;
}

ScoringConfig default_scoring_config(const std::string& data_dir) {
  return load_scoring_config(data_dir + "/scoring.default.json");
}

}  // namespace scoring
