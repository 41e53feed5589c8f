// staplesim record's study meta flags and staplesim questionnaire: answers validated against the
// instrument (out-of-scale, missing, unknown item: exit 2 naming the item) and stored in the
// session's questionnaire table with the instrument's id and version in meta.
#include <gtest/gtest.h>

#include <filesystem>

#include "../cli/cli_helpers.hpp"
#include "record/session_reader.hpp"
#include "scoring/study_questionnaire.hpp"
#include "sim/error.hpp"

#include <set>

namespace fs = std::filesystem;
using clitest::kSrc;

namespace {

std::string tmp(const std::string& name) {
  return testing::TempDir() + "/study_q_" + std::to_string(getpid()) + "_" + name;
}

std::string record_short(const std::string& name, const std::string& extra) {
  const std::string db = tmp(name);
  fs::remove(db);
  const auto r = clitest::run("record --scene " + kSrc + "/sessions/side_to_side.json --input " + kSrc +
                              "/sessions/expert.trajectory.json --seconds 0.02 --out " + db + " " + extra);
  EXPECT_EQ(r.code, 0) << r.err;
  return db;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string p = tmp(name);
  std::ofstream(p) << text;
  return p;
}

const std::string kInstrument = kSrc + "/sessions/questionnaires/face_validity.v1.json";

std::string answers_json(const std::string& answers, const std::string& participant = "") {
  return "{\"format\": \"staplesim-questionnaire-answers\", \"instrument\": \"face_validity\", \"version\": \"1\"," +
         (participant.empty() ? std::string() : "\"participant\": \"" + participant + "\",") + "\"answers\": {" + answers + "}}";
}

const std::string kAll =
    "\"tissue_appearance\": 4, \"tissue_behaviour\": 3, \"instrument_realism\": 5, \"stapler_insertion\": 4, "
    "\"stapler_lock_fire\": 4, \"force_feedback\": 2, \"force_feedback_distracting\": 4, \"training_usefulness\": 5, "
    "\"training_curriculum\": 5, \"training_not_useful\": null";

}  // namespace

TEST(StudyRecord, MetaFlagsLandInTheSession) {
  const std::string db = record_short("meta.db",
                                      "--study S1 --participant P07 --cohort novice --attempt 2 --experience PGY3 "
                                      "--handedness left --device 'Touch X'");
  record::SessionReader r(db);
  const auto m = r.meta();
  EXPECT_EQ(m.at("study"), "S1");
  EXPECT_EQ(m.at("participant"), "P07");
  EXPECT_EQ(m.at("cohort"), "novice");
  EXPECT_EQ(m.at("attempt"), "2");
  EXPECT_EQ(m.at("experience"), "PGY3");
  EXPECT_EQ(m.at("handedness"), "left");
  EXPECT_EQ(m.at("device"), "Touch X");
  EXPECT_EQ(m.at("synthetic"), "0");
  const record::SessionMeta sm = r.session_meta();
  EXPECT_EQ(sm.study, "S1");
  EXPECT_EQ(sm.device, "Touch X");
  EXPECT_FALSE(sm.synthetic);
}

TEST(StudyQuestionnaire, ShippedInstrumentLoads) {
  const scoring::Instrument ins = scoring::load_instrument(kInstrument);
  EXPECT_EQ(ins.id, "face_validity");
  EXPECT_EQ(ins.version, "1");
  ASSERT_EQ(ins.items.size(), 10u);
  int reverse = 0;
  std::set<std::string> domains;
  for (const auto& it : ins.items) {
    EXPECT_EQ(it.scale, 5);
    reverse += it.reverse_scored ? 1 : 0;
    domains.insert(it.domain);
  }
  EXPECT_EQ(reverse, 2);
  // realism of tissue, instruments, stapler handling, force feedback, usefulness for training
  EXPECT_EQ(domains, (std::set<std::string>{"tissue", "instruments", "stapler handling", "force feedback",
                                            "usefulness for training"}));
}

TEST(StudyQuestionnaire, AttachesValidAnswers) {
  const std::string db = record_short("ok.db", "--participant P01 --cohort expert");
  const std::string ans = write("ok.json", answers_json(kAll));
  const auto r = clitest::run("questionnaire " + db + " --instrument " + kInstrument + " --answers " + ans);
  ASSERT_EQ(r.code, 0) << r.err;
  record::SessionReader rd(db);
  const auto rows = rd.questionnaire();
  ASSERT_EQ(rows.size(), 10u);
  for (const auto& a : rows) EXPECT_EQ(a.participant, "P01");  // from the session's meta
  auto find = [&](const std::string& id) {
    for (const auto& a : rows)
      if (a.item == id) return a;
    return record::QuestionnaireAnswer{};
  };
  EXPECT_EQ(find("tissue_appearance").answer, 4);
  EXPECT_FALSE(find("training_not_useful").answer.has_value());  // declined
  EXPECT_EQ(rd.meta().at("questionnaire_instrument"), "face_validity");
  EXPECT_EQ(rd.meta().at("questionnaire_version"), "1");
  // The same participant again: refused, nothing changes.
  const auto again = clitest::run("questionnaire " + db + " --instrument " + kInstrument + " --answers " + ans);
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.err.find("already recorded"), std::string::npos) << again.err;
  EXPECT_EQ(record::SessionReader(db).questionnaire().size(), 10u);
}

TEST(StudyQuestionnaire, BadAnswersNameTheItemAndWriteNothing) {
  const std::string db = record_short("bad.db", "--participant P02 --cohort novice");
  struct Case { const char* name; std::string answers; const char* must; };
  std::string out_of_scale = kAll;
  out_of_scale.replace(out_of_scale.find("\"instrument_realism\": 5"), 23, "\"instrument_realism\": 6");
  std::string missing = kAll;
  missing.replace(missing.find("\"stapler_insertion\": 4, "), 24, "");
  const std::vector<Case> cases = {
      {"out of scale", answers_json(out_of_scale), "item 'instrument_realism': answer 6 is outside the scale 1..5"},
      {"missing", answers_json(missing), "item 'stapler_insertion' is missing"},
      {"unknown", answers_json(kAll + ", \"haptic_lag\": 3"), "unknown item 'haptic_lag'"},
      {"zero", answers_json("\"tissue_appearance\": 0"), "tissue_appearance"},
      {"wrong version", std::string(answers_json(kAll)).replace(answers_json(kAll).find("\"1\""), 3, "\"2\""), "version '2'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    std::string fname = std::string("bad_") + c.name + ".json";
    std::replace(fname.begin(), fname.end(), ' ', '_');
    const std::string ans = write(fname, c.answers);
    const auto r = clitest::run("questionnaire " + db + " --instrument " + kInstrument + " --answers " + ans);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(c.must), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(ans), std::string::npos) << "names the answers file: " << r.err;
  }
  EXPECT_TRUE(record::SessionReader(db).questionnaire().empty());
  EXPECT_EQ(record::SessionReader(db).meta().count("questionnaire_instrument"), 0u);
}

TEST(StudyQuestionnaire, BadInstrumentIsRefused) {
  const std::string dup = write("dup.json",
                                "{\"format\": \"staplesim-questionnaire\", \"id\": \"x\", \"version\": \"1\", \"title\": \"t\","
                                "\"items\": [{\"id\": \"a\", \"text\": \"A\", \"scale\": 5, \"reverse_scored\": false},"
                                "{\"id\": \"a\", \"text\": \"B\", \"scale\": 5, \"reverse_scored\": true}]}");
  EXPECT_THROW(scoring::load_instrument(dup), sim::InputError);
  const std::string scale = write("scale.json",
                                  "{\"format\": \"staplesim-questionnaire\", \"id\": \"x\", \"version\": \"1\", \"title\": \"t\","
                                  "\"items\": [{\"id\": \"a\", \"text\": \"A\", \"scale\": 6, \"reverse_scored\": false}]}");
  try {
    scoring::load_instrument(scale);
    FAIL() << "scale 6 accepted";
  } catch (const sim::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/items/0/scale"), std::string::npos) << e.what();
  }
}
