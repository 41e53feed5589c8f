// Synthetic trajectories: the expert keyframes read, the error models of study_synth.hpp applied
// (scoring/study_error_models.cpp), the result written as a trajectory file; the cohorts and the
// learning rule of synth-study.
#include "scoring/study_synth.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "scoring/study_error_models.hpp"
#include "scoring/study_synth_trajectory.hpp"
#include "sim/error.hpp"
#include "sim/rng.hpp"
#include "sim/vec3.hpp"

namespace scoring {
namespace {

using nlohmann::json;
using sim::Quat;
using sim::Vec3;
using synth::fmt;
using synth::Key;
using synth::secs;
using synth::Track;
using synth::Trajectory;

Vec3 read_vec(const json& j, const std::string& file, const std::string& path) {
  if (!j.is_array() || j.size() != 3) throw sim::InputError(file, path, "expected [x, y, z]");
  for (const auto& v : j)
    if (!v.is_number()) throw sim::InputError(file, path, "expected numbers");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

Trajectory parse(const std::string& text, const std::string& file, const sim::Scene& scene) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw sim::InputError(file, "", std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("tools") || !j["tools"].is_object())
    throw sim::InputError(file, "/tools", "synth needs a keyframe trajectory (\"tools\")");
  Trajectory tj;
  // Tracks in the scene's tool order (a fixed order, whatever the JSON object order).
  for (const sim::ToolSpec& ts : scene.tools) {
    if (!j["tools"].contains(ts.name)) continue;
    const std::string base = "/tools/" + ts.name + "/keyframes";
    const json& ks = j["tools"][ts.name]["keyframes"];
    if (!ks.is_array() || ks.empty()) throw sim::InputError(file, base, "expected a non-empty array");
    Track tr;
    tr.name = ts.name;
    tr.kind = ts.kind;
    tr.length_mm = 1000.0 * ts.length;
    tr.limb = ts.limb;
    Quat q = ts.start_orientation;
    double jaw = 1;
    for (size_t i = 0; i < ks.size(); ++i) {
      const json& k = ks[i];
      const std::string p = base + "/" + std::to_string(i);
      if (!k.contains("t_s") || !k["t_s"].is_number()) throw sim::InputError(file, p + "/t_s", "expected a number");
      Key key;
      key.t_us = std::llround(k["t_s"].get<double>() * 1e6);
      key.pos = read_vec(k.at("position_mm"), file, p + "/position_mm");
      if (k.contains("orientation_wxyz")) {
        const json& o = k["orientation_wxyz"];
        if (!o.is_array() || o.size() != 4) throw sim::InputError(file, p + "/orientation_wxyz", "expected [w, x, y, z]");
        q = sim::qnormalized({o[0].get<double>(), o[1].get<double>(), o[2].get<double>(), o[3].get<double>()});
      }
      if (k.contains("jaw")) jaw = k["jaw"].get<double>();
      key.q = q;
      key.jaw = jaw;
      key.buttons = k.contains("buttons") ? k["buttons"].get<uint32_t>() : 0u;
      if (!tr.keys.empty() && key.t_us <= tr.keys.back().t_us)
        throw sim::InputError(file, p + "/t_s", "keyframe times must increase");
      tr.keys.push_back(key);
    }
    tj.tracks.push_back(std::move(tr));
  }
  if (tj.tracks.empty()) throw sim::InputError(file, "/tools", "no tool of the scene has keyframes");
  return tj;
}

double round_to(double v, double unit) { return std::nearbyint(v / unit) * unit; }

std::string to_json(const Trajectory& tj, const sim::Scene& scene, const SynthOptions& o, double s) {
  json out = json::object();
  out["staplesim_trajectory"] = 1;
  out["scene"] = scene.name;
  out["generator"] = std::string(kSynthGenerator) + " --cohort " + synth_cohort_name(o.cohort) + " --seed " +
                     std::to_string(o.seed) + " (deficit " + fmt(s, 4) + ")";
  std::string desc = "SYNTHETIC " + std::string(synth_cohort_name(o.cohort)) +
                     " trajectory: the expert trajectory perturbed by seeded error models (scoring/study_synth.hpp).";
  for (const std::string& a : tj.applied) desc += " " + a + ";";
  out["description"] = desc;
  Vec3 lo{-1e9, -1e9, -1e9}, hi{1e9, 1e9, 1e9};
  if (scene.workspace.present) {
    lo = 1000.0 * scene.workspace.min + Vec3{0.5, 0.5, 0.5};
    hi = 1000.0 * scene.workspace.max - Vec3{0.5, 0.5, 0.5};
  }
  json tools = json::object();
  for (const Track& tr : tj.tracks) {
    json ks = json::array();
    for (const Key& k : tr.keys) {
      json e = json::object();
      e["t_s"] = static_cast<double>(k.t_us) / 1e6;
      json p = json::array();
      for (int a = 0; a < 3; ++a) p.push_back(round_to(std::clamp(k.pos[a], lo[a], hi[a]), 1e-4));
      e["position_mm"] = p;
      const Quat q = sim::qnormalized(k.q);
      e["orientation_wxyz"] = {round_to(q.w, 1e-7), round_to(q.x, 1e-7), round_to(q.y, 1e-7), round_to(q.z, 1e-7)};
      e["jaw"] = round_to(std::clamp(k.jaw, 0.0, 1.0), 1e-4);
      if (k.buttons) e["buttons"] = k.buttons;
      ks.push_back(e);
    }
    tools[tr.name] = {{"keyframes", ks}};
  }
  out["tools"] = tools;
  return out.dump(1) + "\n";
}

}  // namespace

std::optional<SynthCohort> parse_synth_cohort(const std::string& name) {
  if (name == "novice") return SynthCohort::Novice;
  if (name == "intermediate") return SynthCohort::Intermediate;
  if (name == "expert") return SynthCohort::Expert;
  return std::nullopt;
}

const char* synth_cohort_name(SynthCohort c) {
  switch (c) {
    case SynthCohort::Novice: return "novice";
    case SynthCohort::Intermediate: return "intermediate";
    case SynthCohort::Expert: return "expert";
  }
  return "?";
}

double cohort_deficit(SynthCohort c) {
  switch (c) {
    case SynthCohort::Novice: return 1.0;
    case SynthCohort::Intermediate: return 0.5;
    case SynthCohort::Expert: return 0.1;
  }
  return 1.0;
}

SynthResult synthesize_trajectory(const std::string& expert_text, const std::string& expert_file,
                                  const sim::Scene& scene, const SynthOptions& o) {
  Trajectory tj = parse(expert_text, expert_file, scene);
  const double s = o.deficit >= 0 ? o.deficit : cohort_deficit(o.cohort);
  synth::apply_error_models(tj, scene, s, o.seed);
  SynthResult r;
  r.json = to_json(tj, scene, o, s);
  r.applied = tj.applied;
  r.duration_s = secs(tj.end());
  r.errors = tj.errors;
  for (const auto& [a, b] : tj.pauses) r.pauses_s.push_back({secs(a), secs(b)});
  return r;
}

bool trajectory_is_synthetic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::stringstream ss;
  ss << in.rdbuf();
  const json j = json::parse(ss.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("generator") || !j["generator"].is_string()) return false;
  return j["generator"].get<std::string>().rfind(kSynthGenerator, 0) == 0;
}

double learning_deficit(SynthCohort c, uint64_t study_seed, int participant, int attempt) {
  sim::CounterRng rng(study_seed, 1000 + 100 * static_cast<uint64_t>(c) + static_cast<uint64_t>(participant));
  const double f = 0.8 + 0.4 * rng.uniform();
  const double r = c == SynthCohort::Expert ? 0.95 : 0.7;
  double d = cohort_deficit(c) * f;
  for (int a = 1; a < attempt; ++a) d *= r;
  return d;
}

uint64_t synth_session_seed(uint64_t study_seed, SynthCohort c, int participant, int attempt) {
  return sim::splitmix64(study_seed ^ sim::splitmix64((static_cast<uint64_t>(c) << 40) ^
                                                      (static_cast<uint64_t>(participant) << 20) ^
                                                      static_cast<uint64_t>(attempt)));
}

}  // namespace scoring
