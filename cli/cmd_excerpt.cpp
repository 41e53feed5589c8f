// staplesim excerpt DB --from T --to T --out DB2: a small self-contained session (the repro of a bug
// report) holding the steps from the checkpoint at or before T_from up to T_to (record/excerpt.hpp).
//
// Exit codes: 0 written; 1 usage error, including a time range that does not fit the session (from
// not before to, negative, beyond the recorded steps: the arguments are wrong, the file is fine);
// 2 bad input (the source is not a valid session, or --out exists without --overwrite).
#include <CLI/CLI.hpp>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli/command.hpp"
#include "record/excerpt.hpp"
#include "sim/step_clock.hpp"

namespace {

struct ExcerptCliOptions {
  std::string db, out;
  double from = 0, to = 0;
  bool overwrite = false, json = false;
};

int run(const ExcerptCliOptions& o) {
  double dt = 0;
  record::SessionSpan span;
  {
    const record::SessionReader r(o.db);
    dt = r.session_meta().dt;
    span = record::session_span(r);
  }
  auto usage = [&](const std::string& why) {
    std::fprintf(stderr,
                 "staplesim excerpt: --from %g --to %g: %s\n  %s holds t = %.3f .. %.3f s (steps %" PRId64
                 " .. %" PRId64 ")\n",
                 o.from, o.to, why.c_str(), o.db.c_str(), static_cast<double>(span.first_step) * dt,
                 static_cast<double>(span.end_step) * dt, span.first_step,
                 span.end_step > span.first_step ? span.end_step - 1 : span.first_step);
    return cli::kUsage;
  };
  if (!std::isfinite(o.from) || !std::isfinite(o.to) || o.from < 0 || o.to < 0)
    return usage("times must be finite and not negative");
  if (o.from >= o.to) return usage("--from must be before --to");
  // No conversion of a huge time to an integer step.
  if (o.from > cli::kMaxTimeS || o.to > cli::kMaxTimeS) return usage("times must be at most 1e7 s, outside the session");
  record::ExcerptOptions eo;
  const sim::StepClock clock(dt);
  eo.from_step = clock.step_at(o.from);
  eo.to_step = clock.step_at(o.to);
  eo.overwrite = o.overwrite;
  record::ExcerptResult res;
  try {
    res = record::write_excerpt(o.db, o.out, eo);
  } catch (const record::ExcerptRangeError& e) {
    return usage(e.what());
  }
  const double ratio = res.source_bytes ? static_cast<double>(res.excerpt_bytes) / res.source_bytes : 0;
  if (o.json) {
    nlohmann::json j;
    j["source"] = o.db;
    j["excerpt"] = o.out;
    j["start_step"] = res.start_step;
    j["end_step"] = res.end_step;
    j["start_time_s"] = res.start_step * dt;
    j["end_time_s"] = res.end_step * dt;
    j["samples"] = res.counts.samples;
    j["rejected_samples"] = res.counts.rejected_samples;
    j["events"] = res.counts.events;
    j["hashes"] = res.counts.hashes;
    j["checkpoints"] = res.counts.checkpoints;
    j["reencoded_checkpoints"] = res.reencoded_checkpoints;
    j["source_bytes"] = res.source_bytes;
    j["excerpt_bytes"] = res.excerpt_bytes;
    j["size_ratio"] = ratio;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("excerpt %s: steps %" PRId64 " .. %" PRId64 " (t = %.3f .. %.3f s, from the checkpoint at %.3f s), %" PRId64
                " samples, %" PRId64 " rejected, %" PRId64 " events, %" PRId64 " hashes, %" PRId64
                " checkpoints; %" PRIu64 " bytes = %.1f %% of %s (%" PRIu64 " bytes)\n",
                o.out.c_str(), res.start_step, res.end_step - 1, res.start_step * dt, res.end_step * dt,
                res.start_step * dt, res.counts.samples, res.counts.rejected_samples, res.counts.events,
                res.counts.hashes, res.counts.checkpoints, res.excerpt_bytes, 100 * ratio, o.db.c_str(),
                res.source_bytes);
    std::printf("verify it with: staplesim replay %s\n", o.out.c_str());
  }
  return cli::kOk;
}

cli::Registrar reg({"excerpt", "write a small self-contained session of a time window (a bug report's repro)",
                    [](CLI::App& app) {
                      auto o = std::make_shared<ExcerptCliOptions>();
                      app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                      app.add_option("--from", o->from, "start time (s); the excerpt starts at the checkpoint at or before it")
                          ->required();
                      app.add_option("--to", o->to, "end time (s)")->required();
                      app.add_option("--out", o->out, "excerpt database to create")->required();
                      app.add_flag("--overwrite", o->overwrite, "replace an existing --out file");
                      app.add_flag("--json", o->json, "machine-readable output");
                      app.footer("Exit codes: 0 written; 1 bad arguments (a time range that does not fit the session); "
                                 "2 bad input (the source is not a valid session, --out exists).");
                      return [o] { return run(*o); };
                    }});

}  // namespace
