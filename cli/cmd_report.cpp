// staplesim report DB --out report.html: the self-contained debrief page of one session (scoring/
// report.cpp): score with the replay, frames rendered off-screen at the key events.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>

#include "cli/command.hpp"
#include "common/data_dir.hpp"
#include "scoring/report.hpp"
#include "scoring/score.hpp"
#include "sim/error.hpp"

namespace {

struct ReportOptions {
  std::string db, out, config, backend = "auto", size = "480x360";
  bool no_frames = false;
};

int run(const ReportOptions& o) {
  const scoring::ScoringConfig cfg =
      o.config.empty() ? scoring::default_scoring_config(common::data_dir()) : scoring::load_scoring_config(o.config);
  const scoring::ScoreResult r = scoring::score_session(o.db, cfg, true);
  std::vector<scoring::ReportFrame> frames;
  if (!o.no_frames) {
    int w = 480, h = 360;
    if (std::sscanf(o.size.c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > 4096 || h > 4096)
      throw sim::InputError("--size", "", "expected WxH, e.g. 480x360");
    frames = scoring::render_key_frames(o.db, r, o.backend, w, h);
  }
  const std::string html = scoring::debrief_html(r, frames);
  std::ofstream f(o.out, std::ios::binary);
  f << html;
  if (!f) throw sim::InputError(o.out, "", "cannot write the report");
  std::printf("report %s: leak-risk index %.1f (%s), %zu metrics, %zu frames, %zu bytes\n", o.out.c_str(),
              r.leak_risk.index, r.leak_risk.band.c_str(), r.metrics.size(), frames.size(), html.size());
  return cli::kOk;
}

cli::Registrar reg({"report", "write a self-contained HTML debrief of a session (score, leak risk, timeline, plots, frames)",
                    [](CLI::App& app) {
                      auto o = std::make_shared<ReportOptions>();
                      app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                      app.add_option("--out", o->out, "HTML file to write")->required();
                      app.add_option("--config", o->config, "scoring configuration (default sessions/scoring.default.json)")
                          ->check(CLI::ExistingFile);
                      app.add_option("--size", o->size, "size of the embedded frames (default 480x360)");
                      app.add_option("--backend", o->backend, "osmesa, egl or auto (default)")
                          ->check(CLI::IsMember({"auto", "osmesa", "egl"}));
                      app.add_flag("--no-frames", o->no_frames, "no rendered frames (no OpenGL needed)");
                      return [o] { return run(*o); };
                    }});

}  // namespace
