// Questionnaire instruments and answer files (schemas/questionnaire.schema.json): loading,
// validation against the instrument, and attaching to a session's questionnaire table.
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "record/session_types.hpp"

namespace scoring {

struct QuestionnaireItem {
  std::string id, text, domain;
  int scale = 5;
  bool reverse_scored = false;
};

struct Instrument {
  std::string id, version, title;
  std::vector<QuestionnaireItem> items;  // in file order
  const QuestionnaireItem* find(const std::string& item) const;
};

struct AnswerSet {
  std::string instrument, version, participant;  // participant may be empty (= the session's)
  std::map<std::string, std::optional<int>> answers;  // item -> answer or declined
  std::map<std::string, std::string> comments;
};

// Throw sim::InputError naming the file and JSON path (an unknown item is named in the message).
Instrument load_instrument(const std::string& path);
Instrument parse_instrument(const std::string& text, const std::string& file);
AnswerSet load_answers(const std::string& path);
AnswerSet parse_answers(const std::string& text, const std::string& file);

// The rows for the questionnaire table, in the instrument's item order: every item answered (or
// declined with null), none unknown, in 1..scale, instrument id and version matching.
std::vector<record::QuestionnaireAnswer> validate_answers(const Instrument& ins, const AnswerSet& a,
                                                          const std::string& participant,
                                                          const std::string& answers_file);

// Validates and stores the answers in session `db` (and meta.questionnaire_instrument/_version).
// Returns the number of rows written.
size_t attach_answers(const std::string& db, const Instrument& ins, const AnswerSet& a,
                      const std::string& answers_file);

}  // namespace scoring
