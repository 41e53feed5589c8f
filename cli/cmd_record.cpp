// staplesim record: a scripted (--input) or live (--stdin) session into a session database.
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "cli/command.hpp"
#include "cli/time_option.hpp"
#include "cli/progress.hpp"
#include "cli/run_loop.hpp"
#include "common/data_dir.hpp"
#include "record/recorder.hpp"
#include "scoring/score.hpp"
#include "scoring/step_observer.hpp"
#include "scoring/study_synth.hpp"
#include "sim/error.hpp"
#include "sim/step_clock.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

struct RecordOptions {
  std::string scene, input, out, participant, cohort, score, study, experience, handedness, device;
  bool use_stdin = false, overwrite = false, synthetic = false;
  int64_t attempt = 1, checkpoint_every = 0;
  double seconds = -1;
};

int run(const RecordOptions& o) {
  if (o.input.empty() == !o.use_stdin) {
    std::fprintf(stderr, "staplesim record: give exactly one of --input FILE or --stdin\n");
    return cli::kUsage;
  }
  auto scene = std::make_shared<const sim::Scene>(sim::load_scene(o.scene));
  std::unique_ptr<sim::InputSource> src =
      o.use_stdin ? sim::open_sample_stream(std::cin, *scene, "<stdin>") : sim::open_trajectory(o.input, *scene);
  sim::World world(scene);
  record::RecorderOptions ro;
  ro.participant = o.participant;
  ro.cohort = o.cohort;
  ro.attempt = o.attempt;
  ro.study = o.study;
  ro.experience = o.experience;
  ro.handedness = o.handedness;
  ro.device = o.device;
  // A trajectory made by `staplesim synth` is labelled synthetic whatever the flags say, so synthetic
  // data never passes for a person's.
  ro.synthetic = o.synthetic || (!o.input.empty() && scoring::trajectory_is_synthetic(o.input));
  ro.checkpoint_interval = o.checkpoint_every;
  ro.writer.overwrite = o.overwrite;
  record::Recorder rec(o.out, world, ro);

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const int64_t total = src->end_time_us() > 0 ? sim::StepClock(scene->dt).step_at(src->end_time_us() * 1e-6) : 0;
  cli::Progress progress("record", total);
  // --score: the scoring observers watch the live steps (the same ones a replay would run).
  std::optional<scoring::ScoringConfig> score_cfg;
  std::unique_ptr<scoring::LiveObservers> live;
  std::vector<scoring::StepObserver*> observers;
  if (!o.score.empty()) {
    score_cfg = scoring::default_scoring_config(common::data_dir());
    live = std::make_unique<scoring::LiveObservers>(*score_cfg);
    observers = live->observers();
  }
  const cli::RunSummary sum = cli::run_world(
      world, src.get(), o.seconds,
      [&](const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) {
        rec.on_step(w, f, r, src->take_malformed());
        progress.update(w.step_count());
      },
      [] { return g_stop != 0; }, observers);
  progress.done();
  std::string status = "completed";
  if (!sum.stable) status = "failed:instability at step " + std::to_string(sum.unstable_step);
  else if (g_stop) status = "failed:interrupted";
  rec.finish(world, status, src->take_malformed());  // lines read after the last step, too
  if (live) {
    const scoring::ScoreResult sr = scoring::score_session_observed(o.out, *score_cfg, *live);
    std::ofstream sf(o.score, std::ios::binary);
    sf << scoring::to_json(sr);
    if (!sf) throw sim::InputError(o.score, "", "cannot write the score file");
    std::printf("score %s: leak-risk index %.1f (%s band)\n", o.score.c_str(), sr.leak_risk.index, sr.leak_risk.band.c_str());
  }
  std::printf("recorded %s: %" PRId64 " steps (%.3f s), %" PRId64 " samples, %" PRId64 " rejected, %zu events, status %s\n",
              o.out.c_str(), sum.steps, world.time(), rec.samples(), rec.rejected(), sum.events.size(),
              status.c_str());
  // The writer thread fell more than its queue behind (a slow disk): the simulation had to wait.
  if (const record::WriterThreadStats ws = rec.stats(); ws.stalls > 0)
    std::fprintf(stderr, "staplesim: the session writer fell behind; the simulation waited %" PRId64 " times (%.3f s)\n",
                 ws.stalls, ws.stall_seconds);
  if (!sum.stable) {
    std::fprintf(stderr, "staplesim: simulation stopped for instability at step %" PRId64 ": %s (session kept)\n",
                 sum.unstable_step, sum.instability_payload.c_str());
    return cli::kUnstable;
  }
  return cli::kOk;
}

cli::Registrar reg({"record", "record a session (scripted trajectory or live NDJSON samples) to SQLite",
                    [](CLI::App& app) {
                      auto o = std::make_shared<RecordOptions>();
                      app.add_option("--scene", o->scene, "scene JSON file")->required()->check(CLI::ExistingFile);
                      app.add_option("--input", o->input, "trajectory JSON file")->check(CLI::ExistingFile);
                      app.add_flag("--stdin", o->use_stdin, "read live NDJSON samples from standard input");
                      app.add_option("--out", o->out, "session database to create")->required();
                      app.add_option("--participant", o->participant, "participant id");
                      app.add_option("--cohort", o->cohort, "cohort (e.g. novice, intermediate, expert)");
                      app.add_option("--attempt", o->attempt, "attempt number")->check(CLI::PositiveNumber);
                      app.add_option("--study", o->study, "study id");
                      app.add_option("--experience", o->experience,
                                     "participant's experience, e.g. PGY3 or '40 anastomoses'");
                      app.add_option("--handedness", o->handedness, "e.g. right, left, ambidextrous");
                      app.add_option("--device", o->device, "input device, e.g. 'Touch X'");
                      app.add_flag("--synthetic", o->synthetic,
                                   "label the session synthetic (automatic for staplesim synth trajectories)");
                      app.add_option("--seconds", o->seconds, "stop after this much simulated time")
                          ->check(cli::time_seconds());
                      app.add_option("--checkpoint-every", o->checkpoint_every,
                                     "steps between checkpoints (default: one simulated second)");
                      app.add_flag("--overwrite", o->overwrite, "replace an existing file");
                      app.add_option("--score", o->score,
                                     "also score the session live (its scoring observers watch every step) into this "
                                     "score JSON file (schemas/score.schema.json)");
                      return [o] { return run(*o); };
                    }});

}  // namespace
