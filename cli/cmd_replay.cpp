// staplesim replay DB: verify a session bit for bit; staplesim inspect DB: what is in it.
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>

#include "cli/command.hpp"
#include "cli/time_option.hpp"
#include "cli/progress.hpp"
#include "replay/session_replay.hpp"
#include "record/event_json.hpp"

namespace {

struct ReplayOptions {
  std::string db;
  bool force = false, json = false;
  double from = -1;
  int jobs = 0;
};

int run_replay(const ReplayOptions& o) {
  replay::VerifyOptions vo;
  vo.force = o.force;
  vo.from_time_s = o.from;
  vo.jobs = o.jobs;
  std::optional<cli::Progress> progress;  // the total is known once verification starts
  vo.progress = [&progress](int64_t done, int64_t total) {
    if (!progress) progress.emplace("replay", total);
    progress->update(done);
  };
  const replay::VerifyReport rep = replay::verify(o.db, vo);
  if (progress) progress->done();
  const double dt = rep.dt;
  nlohmann::json j;
  j["session"] = o.db;
  j["bit_for_bit"] = rep.ok;
  j["refused"] = rep.refused;
  j["compatibility_problems"] = rep.compatibility.problems;
  j["compatibility_notes"] = rep.compatibility.notes;
  j["start_step"] = rep.start_step;
  j["steps_checked"] = rep.steps_checked;
  j["events_checked"] = rep.events_checked;
  j["segments"] = rep.segments;
  j["status"] = rep.status;
  j["recorded_steps"] = rep.recorded_steps;
  j["jobs"] = rep.jobs;
  if (!rep.ok && !rep.refused) {
    j["first_divergent_step"] = rep.first_divergent_step;
    j["first_divergent_time_s"] = rep.first_divergent_step * dt;
    j["divergence"] = rep.divergence;
    j["compared_checkpoint"] = rep.compared_checkpoint;
    j["differing_parts"] = rep.differing_parts;
  }
  if (o.json) std::printf("%s\n", j.dump(2).c_str());
  if (rep.refused) {
    std::fprintf(stderr, "staplesim replay: %s was recorded by a build that cannot reproduce it here:\n", o.db.c_str());
    for (const auto& p : rep.compatibility.problems) std::fprintf(stderr, "  - %s\n", p.c_str());
    std::fprintf(stderr, "(--force replays anyway and reports what happens)\n");
    return cli::kBadInput;
  }
  if (rep.status == "recording")
    std::fprintf(stderr,
                 "staplesim replay: note: %s has status 'recording': its writer did not finish (killed, crashed, or "
                 "still writing); verifying the %" PRId64 " steps it committed\n",
                 o.db.c_str(), rep.recorded_steps);
  else if (rep.status != "completed")
    std::fprintf(stderr, "staplesim replay: note: %s has status '%s'\n", o.db.c_str(), rep.status.c_str());
  for (const auto& p : rep.compatibility.problems)  // --force: say what was overridden
    std::fprintf(stderr, "staplesim replay: --force: replaying despite: %s\n", p.c_str());
  if (rep.ok) {
    if (!o.json) {
      std::printf("bit-for-bit: %" PRId64 " steps (from step %" PRId64 ") and %" PRId64
                  " events reproduced exactly (%" PRId64 " checkpoint segments, %d worker%s)\n",
                  rep.steps_checked, rep.start_step, rep.events_checked, rep.segments, rep.jobs,
                  rep.jobs == 1 ? "" : "s");
      // Next to the verdict: what differs between the recording build and this one (architecture,
      // compiler, CPU), e.g. a session recorded on aarch64 verified here.
      for (const auto& n : rep.compatibility.notes) std::printf("  note: %s\n", n.c_str());
    }
    return cli::kOk;
  }
  if (!o.json) {
    std::printf("DIVERGED at step %" PRId64 " (t = %.3f s): %s\n", rep.first_divergent_step,
                rep.first_divergent_step * dt, rep.divergence.c_str());
    if (rep.compared_checkpoint >= 0 && !rep.differing_parts.empty()) {
      std::printf("  against the checkpoint at step %" PRId64 ", these parts differ:", rep.compared_checkpoint);
      for (const auto& p : rep.differing_parts) std::printf(" %s;", p.c_str());
      std::printf("\n");
    } else if (rep.compared_checkpoint >= 0) {
      // A hash or event divergence whose state agrees again by the next checkpoint (e.g. an event
      // edited in the file): nothing of the state differs there.
      std::printf("  against the checkpoint at step %" PRId64 ", no part of the state differs\n", rep.compared_checkpoint);
    } else {
      std::printf("  no checkpoint after the divergence to compare against\n");
    }
    for (const auto& n : rep.compatibility.notes) std::printf("  note: %s\n", n.c_str());
  }
  return cli::kDiverged;
}

struct InspectOptions {
  std::string db;
  bool json = false;
  int max_events = 200;
};

int run_inspect(const InspectOptions& o) {
  const record::SessionReader r(o.db);
  const auto meta = r.meta();
  const record::TableCounts c = r.counts();
  const double dt = r.session_meta().dt;
  const sim::Events ev = r.events();
  std::map<std::string, int> kinds;
  for (const auto& e : ev) ++kinds[std::string(e.kind())];
  nlohmann::json j;
  j["session"] = o.db;
  j["format_version"] = r.format_version();
  j["meta"] = meta;
  j["meta"].erase("scene_json");
  j["counts"] = {{"samples", c.samples},         {"rejected_samples", c.rejected_samples},
                 {"events", c.events},           {"hashes", c.hashes},
                 {"checkpoints", c.checkpoints}, {"meshes", c.meshes},
                 {"questionnaire", c.questionnaire}};
  j["event_counts"] = kinds;
  nlohmann::json tl = nlohmann::json::array();
  for (const auto& e : ev)
    if (!e.as<sim::RejectedSampleEvent>())
      tl.push_back({{"step", e.step}, {"t_s", e.step * dt}, {"kind", e.kind()},
                    {"payload", nlohmann::json::parse(record::event_payload(e), nullptr, false)}});
  j["timeline"] = tl;
  if (o.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return cli::kOk;
  }
  std::printf("session      %s (format %d)\n", o.db.c_str(), r.format_version());
  for (const auto& [k, v] : meta)
    if (k != "scene_json") std::printf("  %-22s %s\n", k.c_str(), v.c_str());
  std::printf("counts       %" PRId64 " samples, %" PRId64 " rejected, %" PRId64 " events, %" PRId64
              " hashes, %" PRId64 " checkpoints, %" PRId64 " meshes, %" PRId64 " questionnaire answers\n",
              c.samples, c.rejected_samples, c.events, c.hashes, c.checkpoints, c.meshes, c.questionnaire);
  std::printf("timeline\n");
  int shown = 0;
  for (const auto& e : ev) {
    if (e.as<sim::RejectedSampleEvent>()) continue;
    if (shown++ >= o.max_events) { std::printf("  ...\n"); break; }
    std::printf("  %9.3f s  %-14s %s\n", e.step * dt, std::string(e.kind()).c_str(), record::event_payload(e).c_str());
  }
  if (kinds.count("rejected-sample")) std::printf("  (%d rejected-sample events)\n", kinds["rejected-sample"]);
  return cli::kOk;
}

cli::Registrar reg_replay({"replay", "verify a session bit for bit (exit 3 with the first divergent step if not)",
                           [](CLI::App& app) {
                             auto o = std::make_shared<ReplayOptions>();
                             app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                             app.add_flag("--force", o->force, "replay even if the recording build looks incompatible");
                             app.add_option("--from", o->from, "start at the checkpoint at or before this time (s)")
                                 ->check(cli::time_seconds());
                             app.add_option("--jobs,-j", o->jobs,
                                            "worker threads verifying the checkpoint segments (one per checkpoint "
                                            "interval, each from its restored checkpoint and compared byte for byte "
                                            "with the next) in parallel; the report is the same for any N "
                                            "(default 0: one per hardware thread; one when running emulated, e.g. under qemu-user)")
                                 ->check(CLI::NonNegativeNumber);
                             app.add_flag("--json", o->json, "machine-readable output");
                             return [o] { return run_replay(*o); };
                           }});

cli::Registrar reg_inspect({"inspect", "print a session's metadata, counts and event timeline",
                            [](CLI::App& app) {
                              auto o = std::make_shared<InspectOptions>();
                              app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                              app.add_flag("--json", o->json, "machine-readable output");
                              app.add_option("--max-events", o->max_events, "events listed (default 200)");
                              return [o] { return run_inspect(*o); };
                            }});

}  // namespace
