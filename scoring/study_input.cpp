#include "scoring/study_input.hpp"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "sim/error.hpp"

namespace scoring {
namespace {

using nlohmann::json;

const json& member(const json& o, const char* key, const std::string& src, const std::string& path) {
  if (!o.is_object() || !o.contains(key)) throw sim::InputError(src, path + "/" + key, "missing");
  return o[key];
}
std::string str(const json& o, const char* key, const std::string& src, const std::string& path, bool required = true) {
  if (!o.contains(key) || o[key].is_null()) {
    if (required) throw sim::InputError(src, path + "/" + key, "missing");
    return "";
  }
  if (!o[key].is_string()) throw sim::InputError(src, path + "/" + key, "expected a string");
  return o[key].get<std::string>();
}
std::optional<double> num(const json& o, const char* key, const std::string& src, const std::string& path) {
  if (!o.contains(key) || o[key].is_null()) return std::nullopt;
  if (!o[key].is_number()) throw sim::InputError(src, path + "/" + key, "expected a number or null");
  return o[key].get<double>();
}

}  // namespace

SessionScore parse_session_score(const std::string& text, const std::string& src) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw sim::InputError(src, "", std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != "staplesim-score")
    throw sim::InputError(src, "/format", "expected \"staplesim-score\"");
  if (!j.contains("version") || j["version"] != 1) throw sim::InputError(src, "/version", "expected 1");
  SessionScore s;
  s.source = src;
  const json& ses = member(j, "session", src, "");
  // Only the file's name: where it was scored (a path on this or another machine) must not change
  // a merged study's bytes.
  s.file = str(ses, "file", src, "/session", false);
  if (const auto slash = s.file.find_last_of('/'); slash != std::string::npos) s.file = s.file.substr(slash + 1);
  s.digest = str(ses, "digest", src, "/session");
  s.scene_digest = str(ses, "scene_digest", src, "/session", false);
  s.study = str(ses, "study", src, "/session", false);
  s.participant = str(ses, "participant", src, "/session", false);
  s.cohort = str(ses, "cohort", src, "/session", false);
  s.experience = str(ses, "experience", src, "/session", false);
  s.status = str(ses, "status", src, "/session", false);
  s.build = str(ses, "build", src, "/session", false);
  if (ses.contains("attempt") && !ses["attempt"].is_null()) {
    if (!ses["attempt"].is_number_integer()) throw sim::InputError(src, "/session/attempt", "expected an integer or null");
    s.attempt = ses["attempt"].get<int64_t>();
  }
  if (ses.contains("synthetic") && ses["synthetic"].is_boolean()) s.synthetic = ses["synthetic"].get<bool>();
  if (ses.contains("steps") && ses["steps"].is_number_integer()) s.steps = ses["steps"].get<int64_t>();
  const json& ms = member(j, "metrics", src, "");
  if (!ms.is_array()) throw sim::InputError(src, "/metrics", "expected an array");
  for (size_t i = 0; i < ms.size(); ++i) {
    const std::string p = "/metrics/" + std::to_string(i);
    StudyMetric m;
    m.base_id = str(ms[i], "id", src, p);
    m.group = str(ms[i], "group", src, p, false);
    m.tool = str(ms[i], "tool", src, p, false);
    m.id = m.tool.empty() ? m.base_id : m.base_id + "." + m.tool;
    m.unit = str(ms[i], "unit", src, p, false);
    m.definition = str(ms[i], "definition", src, p, false);
    m.value = num(ms[i], "value", src, p);
    if (ms[i].contains("lower_is_better") && ms[i]["lower_is_better"].is_boolean())
      m.lower_is_better = ms[i]["lower_is_better"].get<bool>();
    s.metrics.push_back(m);
  }
  if (j.contains("leak_risk") && j["leak_risk"].is_object()) {
    const json& lr = j["leak_risk"];
    s.leak_index = num(lr, "index", src, "/leak_risk");
    s.leak_band = str(lr, "band", src, "/leak_risk", false);
    if (lr.contains("components") && lr["components"].is_array())
      for (size_t i = 0; i < lr["components"].size(); ++i) {
        const json& c = lr["components"][i];
        const std::string p = "/leak_risk/components/" + std::to_string(i);
        StudyComponent sc;
        sc.id = str(c, "id", src, p);
        sc.unit = str(c, "unit", src, p, false);
        sc.raw = num(c, "raw", src, p);
        sc.points = num(c, "points", src, p);
        s.components.push_back(sc);
      }
  }
  if (j.contains("headline") && j["headline"].is_array())
    for (const json& h : j["headline"])
      if (h.is_string()) s.headline.push_back(h.get<std::string>());
  if (j.contains("questionnaire") && j["questionnaire"].is_object()) {
    const json& q = j["questionnaire"];
    s.q_instrument = str(q, "instrument", src, "/questionnaire");
    s.q_version = str(q, "version", src, "/questionnaire");
    const json& as = member(q, "answers", src, "/questionnaire");
    for (size_t i = 0; i < as.size(); ++i) {
      const std::string p = "/questionnaire/answers/" + std::to_string(i);
      record::QuestionnaireAnswer a;
      a.participant = str(as[i], "participant", src, p);
      a.item = str(as[i], "item", src, p);
      const json& sc = member(as[i], "scale", src, p);
      if (!sc.is_number_integer()) throw sim::InputError(src, p + "/scale", "expected an integer");
      a.scale = sc.get<int>();
      if (as[i].contains("answer") && !as[i]["answer"].is_null()) a.answer = as[i]["answer"].get<int>();
      s.answers.push_back(a);
    }
  }
  return s;
}

SessionScore load_session_score(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::InputError(path, "", "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_session_score(ss.str(), path);
}

std::string add_questionnaire(const std::string& score_json, const std::string& instrument, const std::string& version,
                              const std::vector<record::QuestionnaireAnswer>& answers) {
  json j = json::parse(score_json);
  if (answers.empty()) return score_json;
  json q;
  q["instrument"] = instrument;
  q["version"] = version;
  json as = json::array();
  for (const auto& a : answers)
    as.push_back({{"participant", a.participant}, {"item", a.item}, {"scale", a.scale},
                  {"answer", a.answer ? json(*a.answer) : json(nullptr)}});
  q["answers"] = as;
  j["questionnaire"] = q;
  return j.dump(2) + "\n";
}

}  // namespace scoring
