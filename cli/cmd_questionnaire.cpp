// staplesim questionnaire: attach one participant's Likert answers to a session, validated against
// the instrument (schemas/questionnaire.schema.json).
#include <CLI/CLI.hpp>

#include <cstdio>

#include "cli/command.hpp"
#include "scoring/study_questionnaire.hpp"

namespace {

struct Options {
  std::string db, instrument, answers;
};

int run(const Options& o) {
  const scoring::Instrument ins = scoring::load_instrument(o.instrument);
  const scoring::AnswerSet a = scoring::load_answers(o.answers);
  const size_t n = scoring::attach_answers(o.db, ins, a, o.answers);
  std::printf("%s: %zu answers to %s v%s attached\n", o.db.c_str(), n, ins.id.c_str(), ins.version.c_str());
  return cli::kOk;
}

cli::Registrar reg({"questionnaire", "attach questionnaire answers (e.g. face validity) to a session",
                    [](CLI::App& app) {
                      auto o = std::make_shared<Options>();
                      app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                      app.add_option("--instrument", o->instrument,
                                     "instrument JSON (e.g. sessions/questionnaires/face_validity.v1.json)")
                          ->required()
                          ->check(CLI::ExistingFile);
                      app.add_option("--answers", o->answers, "answers JSON (schemas/questionnaire.schema.json)")
                          ->required()
                          ->check(CLI::ExistingFile);
                      return [o] { return run(*o); };
                    }});

}  // namespace
