// Questionnaire instruments and answers: strict JSON reading (sim::jr) and validation.
#include "scoring/study_questionnaire.hpp"

#include <fstream>
#include <set>
#include <sstream>

#include "record/session_reader.hpp"
#include "record/session_writer.hpp"
#include "sim/error.hpp"
#include "sim/json_read.hpp"

namespace scoring {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::InputError(path, "", "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

const QuestionnaireItem* Instrument::find(const std::string& item) const {
  for (const QuestionnaireItem& q : items)
    if (q.id == item) return &q;
  return nullptr;
}

Instrument parse_instrument(const std::string& text, const std::string& file) {
  const sim::jr::json j = sim::jr::parse(text, file);
  const sim::jr::Node r = sim::jr::root(j, file);
  r.require_object();
  r.only({"format", "id", "version", "title", "description", "scale", "items"});
  if (r.at("format").string() != "staplesim-questionnaire")
    r.at("format").fail("expected \"staplesim-questionnaire\"");
  Instrument ins;
  ins.id = r.at("id").string();
  if (ins.id.empty()) r.at("id").fail("empty id");
  ins.version = r.at("version").string();
  if (ins.version.empty()) r.at("version").fail("empty version");
  ins.title = r.at("title").string();
  if (r.has("description")) r.at("description").string();
  if (r.has("scale")) {
    const sim::jr::Node s = r.at("scale");
    s.only({"points", "labels"});
    const int64_t p = s.at("points").integer(5, 7);
    if (p != 5 && p != 7) s.at("points").fail("expected 5 or 7");
  }
  const sim::jr::Node items = r.at("items");
  if (items.size() == 0) items.fail("no items");
  std::set<std::string> ids;
  for (size_t i = 0; i < items.size(); ++i) {
    const sim::jr::Node it = items.at(i);
    it.only({"id", "text", "domain", "scale", "reverse_scored"});
    QuestionnaireItem q;
    q.id = it.at("id").string();
    if (q.id.empty()) it.at("id").fail("empty item id");
    if (!ids.insert(q.id).second) it.at("id").fail("duplicate item id '" + q.id + "'");
    q.text = it.at("text").string();
    q.domain = sim::jr::opt_string(it, "domain", "");
    q.scale = static_cast<int>(it.at("scale").integer(5, 7));
    if (q.scale != 5 && q.scale != 7) it.at("scale").fail("expected 5 or 7");
    q.reverse_scored = it.at("reverse_scored").boolean();
    ins.items.push_back(q);
  }
  return ins;
}

Instrument load_instrument(const std::string& path) { return parse_instrument(read_file(path), path); }

AnswerSet parse_answers(const std::string& text, const std::string& file) {
  const sim::jr::json j = sim::jr::parse(text, file);
  const sim::jr::Node r = sim::jr::root(j, file);
  r.require_object();
  r.only({"format", "instrument", "version", "participant", "answers", "comments"});
  if (r.at("format").string() != "staplesim-questionnaire-answers")
    r.at("format").fail("expected \"staplesim-questionnaire-answers\"");
  AnswerSet a;
  a.instrument = r.at("instrument").string();
  a.version = r.at("version").string();
  a.participant = sim::jr::opt_string(r, "participant", "");
  const sim::jr::Node ans = r.at("answers");
  ans.require_object();
  for (const auto& [k, v] : ans.j->items()) {
    const sim::jr::Node n = ans.at(k.c_str());
    if (v.is_null()) a.answers[k] = std::nullopt;
    else if (v.is_number_integer()) a.answers[k] = static_cast<int>(n.integer(-1000000, 1000000));
    else n.fail("item '" + k + "': expected an integer answer or null (declined)");
  }
  if (r.has("comments")) {
    const sim::jr::Node c = r.at("comments");
    c.require_object();
    for (const auto& [k, v] : c.j->items()) {
      (void)v;
      a.comments[k] = c.at(k.c_str()).string();
    }
  }
  return a;
}

AnswerSet load_answers(const std::string& path) { return parse_answers(read_file(path), path); }

std::vector<record::QuestionnaireAnswer> validate_answers(const Instrument& ins, const AnswerSet& a,
                                                          const std::string& participant,
                                                          const std::string& file) {
  if (a.instrument != ins.id)
    throw sim::InputError(file, "/instrument", "answers are for instrument '" + a.instrument + "', not '" + ins.id + "'");
  if (a.version != ins.version)
    throw sim::InputError(file, "/version", "answers are for version '" + a.version + "' of '" + ins.id +
                                                "', the instrument is version '" + ins.version + "'");
  if (participant.empty()) throw sim::InputError(file, "/participant", "no participant (none in the file nor in the session)");
  for (const auto& [item, v] : a.answers) {
    (void)v;
    if (!ins.find(item))
      throw sim::InputError(file, "/answers/" + item, "unknown item '" + item + "' (not in instrument '" + ins.id + "')");
  }
  for (const auto& [item, v] : a.comments) {
    (void)v;
    if (!ins.find(item))
      throw sim::InputError(file, "/comments/" + item, "unknown item '" + item + "' (not in instrument '" + ins.id + "')");
  }
  std::vector<record::QuestionnaireAnswer> rows;
  for (const QuestionnaireItem& q : ins.items) {
    auto it = a.answers.find(q.id);
    if (it == a.answers.end())
      throw sim::InputError(file, "/answers", "item '" + q.id + "' is missing (answer 1.." + std::to_string(q.scale) +
                                                  ", or null if declined)");
    if (it->second && (*it->second < 1 || *it->second > q.scale))
      throw sim::InputError(file, "/answers/" + q.id, "item '" + q.id + "': answer " + std::to_string(*it->second) +
                                                          " is outside the scale 1.." + std::to_string(q.scale));
    record::QuestionnaireAnswer r;
    r.participant = participant;
    r.item = q.id;
    r.scale = q.scale;
    r.answer = it->second;
    auto c = a.comments.find(q.id);
    if (c != a.comments.end()) r.free_text = c->second;
    rows.push_back(r);
  }
  return rows;
}

size_t attach_answers(const std::string& db, const Instrument& ins, const AnswerSet& a, const std::string& file) {
  std::string participant = a.participant;
  {
    record::SessionReader r(db);
    if (participant.empty()) participant = r.session_meta().participant;
    const auto m = r.meta();
    auto it = m.find("questionnaire_instrument");
    if (it != m.end() && it->second != ins.id)
      throw sim::InputError(file, "/instrument", db + " already holds answers to instrument '" + it->second + "'");
  }
  const std::vector<record::QuestionnaireAnswer> rows = validate_answers(ins, a, participant, file);
  record::attach_questionnaire(db, rows, file,
                               {{"questionnaire_instrument", ins.id}, {"questionnaire_version", ins.version}});
  return rows.size();
}

}  // namespace scoring
