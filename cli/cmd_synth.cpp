// staplesim synth / synth-study: synthetic trajectories and whole synthetic studies (issue 14),
// labelled synthetic (trajectory generator, session meta.synthetic = 1). Error models and the
// learning rule: scoring/study_synth.hpp; synthetic questionnaire answers: below.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli/command.hpp"
#include "common/data_dir.hpp"
#include "cli/run_loop.hpp"
#include "record/recorder.hpp"
#include "record/session_reader.hpp"
#include "scoring/study_questionnaire.hpp"
#include "scoring/study_synth.hpp"
#include "sim/error.hpp"
#include "sim/rng.hpp"

namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw sim::InputError(path, "", "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path);
}

struct SynthOpts {
  std::string cohort, out, scene, expert;
  uint64_t seed = 1;
  double deficit = -1;
};

int run_synth(const SynthOpts& o) {
  const auto c = scoring::parse_synth_cohort(o.cohort);
  if (!c) {
    std::fprintf(stderr, "staplesim synth: --cohort must be novice, intermediate or expert, not '%s'\n", o.cohort.c_str());
    return cli::kUsage;
  }
  const std::string scene_path = o.scene.empty() ? common::data_dir() + "/side_to_side.json" : o.scene;
  const std::string expert = o.expert.empty() ? common::data_dir() + "/expert.trajectory.json" : o.expert;
  const sim::Scene scene = sim::load_scene(scene_path);
  sim::open_trajectory(expert, scene);  // the expert file itself must be valid for the scene
  const scoring::SynthResult r = scoring::synthesize_trajectory(slurp(expert), expert, scene, {*c, o.seed, o.deficit});
  sim::open_trajectory_text(r.json, o.out, scene);  // and so must what we made of it
  write_text(o.out, r.json);
  std::printf("synthetic %s trajectory %s: %.3f s, %zu error-model instances\n", o.cohort.c_str(), o.out.c_str(),
              r.duration_s, r.applied.size());
  for (const std::string& a : r.applied) std::printf("  %s\n", a.c_str());
  return cli::kOk;
}

// Synthetic face-validity answers (attempt 1 of each participant): a participant leaning l =
// U(-1, 1); item answer round(mu_c + 0.7 l + 0.5 U(-1, 1)) clamped to 1..scale, mu = 4.0 novice,
// 3.8 intermediate, 3.5 expert (experts judge realism more critically); a reverse-scored item gets
// scale + 1 minus that; every fifth participant of a cohort declines their third item (null).
scoring::AnswerSet synthetic_answers(const scoring::Instrument& ins, scoring::SynthCohort c, uint64_t seed, int p) {
  sim::CounterRng rng(seed, 5000 + 100 * static_cast<uint64_t>(c) + static_cast<uint64_t>(p));
  const double mu = c == scoring::SynthCohort::Novice ? 4.0 : (c == scoring::SynthCohort::Intermediate ? 3.8 : 3.5);
  const double lean = rng.uniform(-1.0, 1.0);
  scoring::AnswerSet a;
  a.instrument = ins.id;
  a.version = ins.version;
  for (size_t i = 0; i < ins.items.size(); ++i) {
    const scoring::QuestionnaireItem& q = ins.items[i];
    const double v = std::nearbyint(mu + 0.7 * lean + 0.5 * rng.uniform(-1.0, 1.0));
    int ans = static_cast<int>(std::clamp(v, 1.0, static_cast<double>(q.scale)));
    if (q.reverse_scored) ans = q.scale + 1 - ans;
    if (p % 5 == 0 && i == 2) a.answers[q.id] = std::nullopt;
    else a.answers[q.id] = ans;
  }
  return a;
}

struct StudyOpts {
  int per_cohort = 8, attempts = 3, jobs = 1;
  std::string out, scene, expert, study = "synthetic", instrument;
  std::vector<std::string> cohorts{"novice", "intermediate", "expert"};
  uint64_t seed = 1;
  double seconds = -1;
  bool no_questionnaire = false, resume = false;
};

const char* participant_prefix(scoring::SynthCohort c) {
  return c == scoring::SynthCohort::Novice ? "N" : (c == scoring::SynthCohort::Intermediate ? "I" : "E");
}

int run_study(const StudyOpts& o) {
  std::vector<scoring::SynthCohort> cohorts;
  for (const std::string& n : o.cohorts) {
    const auto c = scoring::parse_synth_cohort(n);
    if (!c) {
      std::fprintf(stderr, "staplesim synth-study: unknown cohort '%s'\n", n.c_str());
      return cli::kUsage;
    }
    cohorts.push_back(*c);
  }
  const std::string scene_path = o.scene.empty() ? common::data_dir() + "/side_to_side.json" : o.scene;
  const std::string expert = o.expert.empty() ? common::data_dir() + "/expert.trajectory.json" : o.expert;
  const std::string instrument =
      o.instrument.empty() ? common::data_dir() + "/questionnaires/face_validity.v1.json" : o.instrument;
  auto scene = std::make_shared<const sim::Scene>(sim::load_scene(scene_path));
  const std::string expert_text = slurp(expert);
  sim::open_trajectory(expert, *scene);
  scoring::Instrument ins;
  if (!o.no_questionnaire) ins = scoring::load_instrument(instrument);
  fs::create_directories(fs::path(o.out) / "trajectories");
  fs::create_directories(fs::path(o.out) / "sessions");
  fs::create_directories(fs::path(o.out) / "answers");

  struct Job { scoring::SynthCohort c; int p, a; };
  std::vector<Job> jobs;
  // Participant-major, cohorts interleaved: a study cut short still has every cohort equally.
  for (int p = 1; p <= o.per_cohort; ++p)
    for (scoring::SynthCohort c : cohorts)
      for (int a = 1; a <= o.attempts; ++a) jobs.push_back({c, p, a});

  std::atomic<size_t> next{0};
  std::mutex mu;
  std::vector<std::string> errors;
  int64_t failed = 0;
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(1)) < jobs.size();) {
      const Job& j = jobs[i];
      char pid[16];
      std::snprintf(pid, sizeof pid, "%s%02d", participant_prefix(j.c), j.p);
      const std::string base = std::string(scoring::synth_cohort_name(j.c)) + "-" + pid + "-a" + std::to_string(j.a);
      try {
        const double deficit = scoring::learning_deficit(j.c, o.seed, j.p, j.a);
        const uint64_t seed = scoring::synth_session_seed(o.seed, j.c, j.p, j.a);
        const scoring::SynthResult r = scoring::synthesize_trajectory(expert_text, expert, *scene, {j.c, seed, deficit});
        const std::string tpath = (fs::path(o.out) / "trajectories" / (base + ".json")).string();
        write_text(tpath, r.json);
        auto src = sim::open_trajectory_text(r.json, tpath, *scene);
        sim::World world(scene);
        record::RecorderOptions ro;
        ro.participant = pid;
        ro.cohort = scoring::synth_cohort_name(j.c);
        ro.attempt = j.a;
        ro.study = o.study;
        ro.experience = j.c == scoring::SynthCohort::Novice ? "PGY1"
                        : j.c == scoring::SynthCohort::Intermediate ? "PGY4" : ">50 anastomoses";
        ro.handedness = "right";
        ro.device = "synthetic";
        ro.synthetic = true;
        ro.writer.overwrite = true;
        const std::string dbpath = (fs::path(o.out) / "sessions" / (base + ".db")).string();
        std::string status = "completed";
        if (o.resume && fs::exists(dbpath)) {
          // The same seed gives the same session: keep a finished one (with its answers on attempt 1).
          record::SessionReader rd(dbpath);
          if (rd.status() == "completed" && (o.no_questionnaire || j.a != 1 || !rd.questionnaire().empty())) {
            std::lock_guard<std::mutex> lk(mu);
            std::printf("%s: kept (--resume)\n", dbpath.c_str());
            continue;
          }
        }
        {
          record::Recorder rec(dbpath, world, ro);
          const cli::RunSummary sum = cli::run_world(
              world, src.get(), o.seconds,
              [&](const sim::World& w, const sim::InputFrame& f, const sim::StepResult& res) {
                rec.on_step(w, f, res, src->take_malformed());
              });
          if (!sum.stable) status = "failed:instability at step " + std::to_string(sum.unstable_step);
          rec.finish(world, status);
        }
        if (!o.no_questionnaire && j.a == 1) {
          const scoring::AnswerSet ans = synthetic_answers(ins, j.c, o.seed, j.p);
          nlohmann::json aj;
          aj["format"] = "staplesim-questionnaire-answers";
          aj["instrument"] = ans.instrument;
          aj["version"] = ans.version;
          aj["participant"] = pid;
          nlohmann::json av = nlohmann::json::object();
          for (const auto& [k, v] : ans.answers) av[k] = v ? nlohmann::json(*v) : nlohmann::json(nullptr);
          aj["answers"] = av;
          const std::string apath = (fs::path(o.out) / "answers" / (base + ".json")).string();
          write_text(apath, aj.dump(1) + "\n");
          scoring::attach_answers(dbpath, ins, scoring::load_answers(apath), apath);
        }
        std::lock_guard<std::mutex> lk(mu);
        if (status != "completed") ++failed;
        std::printf("%s: deficit %.3f, %.1f s, %s\n", dbpath.c_str(), deficit, r.duration_s, status.c_str());
        std::fflush(stdout);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lk(mu);
        errors.push_back(base + ": " + e.what());
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, o.jobs); ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  for (const std::string& e : errors) std::fprintf(stderr, "staplesim synth-study: %s\n", e.c_str());
  std::printf("synthetic study %s: %zu sessions (%lld failed, %zu errors) in %s/sessions\n", o.study.c_str(),
              jobs.size(), static_cast<long long>(failed), errors.size(), o.out.c_str());
  return errors.empty() ? cli::kOk : cli::kBadInput;
}

cli::Registrar reg_synth({"synth", "make a synthetic novice/intermediate/expert trajectory (labelled synthetic)",
                          [](CLI::App& app) {
                            auto o = std::make_shared<SynthOpts>();
                            app.add_option("--cohort", o->cohort, "novice, intermediate or expert")->required();
                            app.add_option("--seed", o->seed, "seed of the error models")->required();
                            app.add_option("--out", o->out, "trajectory JSON to write")->required();
                            app.add_option("--deficit", o->deficit,
                                           "skill deficit s (default: 1.0 novice, 0.5 intermediate, 0.1 expert)")
                                ->check(CLI::Range(0.0, 4.0));
                            app.add_option("--scene", o->scene, "scene (default: the shipped side_to_side.json)");
                            app.add_option("--expert", o->expert, "expert trajectory (default: the shipped one)");
                            return [o] { return run_synth(*o); };
                          }});

cli::Registrar reg_study({"synth-study", "record a whole synthetic study (cohorts x participants x attempts)",
                          [](CLI::App& app) {
                            auto o = std::make_shared<StudyOpts>();
                            app.add_option("--per-cohort", o->per_cohort, "participants per cohort")
                                ->required()->check(CLI::PositiveNumber);
                            app.add_option("--attempts", o->attempts, "attempts per participant")
                                ->required()->check(CLI::PositiveNumber);
                            app.add_option("--out", o->out, "output folder (sessions/, trajectories/, answers/)")
                                ->required();
                            app.add_option("--seed", o->seed, "study seed");
                            app.add_option("--study", o->study, "study id in the meta (default: synthetic)");
                            app.add_option("--cohorts", o->cohorts, "cohorts (default: novice intermediate expert)");
                            app.add_option("--seconds", o->seconds,
                                           "stop each session after this much simulated time (short test studies)");
                            app.add_option("--jobs", o->jobs, "sessions recorded at once (default 1)")
                                ->check(CLI::PositiveNumber);
                            app.add_option("--scene", o->scene, "scene (default: the shipped side_to_side.json)");
                            app.add_option("--expert", o->expert, "expert trajectory (default: the shipped one)");
                            app.add_option("--instrument", o->instrument, "questionnaire (default: face_validity.v1)");
                            app.add_flag("--resume", o->resume,
                                         "keep sessions already completed in DIR (same seed, same session)");
                            app.add_flag("--no-questionnaire", o->no_questionnaire,
                                         "attach no synthetic questionnaire answers");
                            return [o] { return run_study(*o); };
                          }});

}  // namespace
