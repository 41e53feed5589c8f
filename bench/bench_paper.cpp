// staplesim bench paper: the paper's Tables 1, 2 and 3 (Qi & De 2023, section 5) on this machine, with
// the published numbers side by side. Table 1 as physics steps per second (every integrator) and as
// frames per second with rendering (one physics step of the default integrator + skinning + an
// off-screen 640 x 480 frame per frame, replay::build_frame and replay::Renderer); Tables 2 and 3 as
// split and join times of sim::split_and_join (median of repetitions, each on a fresh state copy;
// `staplesim bench split-join` has the same measurement with more detail).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "replay/render.hpp"
#include "replay/scene_draw.hpp"
#include "sim/split_join.hpp"

namespace {

using sim::IntegratorKind;

struct T1 {
  int L, C, particles;
  double fps;
};
const T1 kTable1[] = {{11, 10, 220, 71}, {20, 10, 400, 68}, {20, 15, 600, 62}, {20, 20, 800, 58},
                      {25, 20, 1000, 56}, {25, 24, 1200, 52}, {26, 27, 1404, 49}, {28, 29, 1624, 46},
                      {30, 30, 1800, 43}, {32, 32, 2048, 32}, {35, 32, 2240, 29}, {35, 35, 2450, 25}};
struct T23 {
  int table, L, C, layers;
  double split_ms, join_ms, total_ms;
};
const T23 kTable23[] = {{2, 20, 20, 10, 73, 5, 78}, {2, 25, 20, 10, 75, 5, 80}, {2, 25, 24, 10, 78, 5, 83},
                        {2, 26, 27, 10, 80, 5, 85}, {3, 20, 20, 5, 58, 4, 62},  {3, 20, 20, 10, 73, 5, 78},
                        {3, 20, 20, 15, 98, 7, 105}, {3, 20, 20, 20, 121, 9, 130}};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Best of `blocks` blocks of `steps` physics steps (wall clock), us per step; NaN if the instability
// detector stopped the world (a stopped world's step returns at once and must not be timed).
double step_us(sim::World& w, int steps, int blocks) {
  double best = 1e30;
  for (int b = 0; b < blocks; ++b) {
    const double t0 = bench::wall_seconds();
    if (!bench::step_n(w, steps).stable) return NAN;
    best = std::min(best, (bench::wall_seconds() - t0) * 1e6 / steps);
  }
  return best;
}

std::string sps_text(double us) { return std::isfinite(us) ? bench::fmt("%.0f", 1e6 / us) : "unstable"; }


int run(const bench::Options& opt, nlohmann::json& j) {
  const double t_start = bench::wall_seconds();
  setenv("LP_NUM_THREADS", "1", 0);  // llvmpipe on one thread (unless the caller chose otherwise)
  const sim::Scene base = bench::default_scene();
  std::ostringstream md;
  md << "Command: `staplesim bench paper" << (opt.quick ? " --quick" : "") << "`  \n" << bench::machine_line(j)
     << ". Paper: Unity (PhysX configurable joints as springs, rigid-sphere particles), Intel Core i7-4930K 3.4 GHz, "
        "with rendering.\n\n";

  // ---- Table 1.
  const int steps = opt.quick ? 50 : 300, blocks = 3, frames = opt.quick ? 5 : 30;
  std::unique_ptr<replay::Renderer> renderer;
  std::string gl, render_error;
  std::unique_ptr<replay::Renderer> plain;  // no MSAA
  try {
    renderer = replay::Renderer::create(replay::Backend::Auto, 640, 480);
    gl = renderer->gl_description();
    replay::RendererOptions ro;
    ro.msaa_samples = 1;
    plain = replay::Renderer::create(replay::Backend::Auto, 640, 480, ro);
  } catch (const std::exception& e) {
    render_error = e.what();
  }
  md << "### Table 1: frame rate against particle count\n\n";
  md << "Default scene (two limbs of the same ~6K-triangle meshes as in the paper, K = 2, dt = 1 ms, limbs "
        "settling on the table, tools idle) with both limbs resized to L x C particles. *steps/s*: physics only, "
        "best of "
     << blocks << " blocks of " << steps
     << " World::step calls (wall clock). *FPS*: frames per second when every frame is one physics step of the "
        "default integrator (implicit Euler) + skinning of both meshes (replay::build_frame, tools, table and "
        "overlay included) + one 640 x 480 off-screen frame (replay::Renderer, MSAA 4x"
     << (renderer ? ", " + renderer->gl_description() + ", LP_NUM_THREADS=" + std::string(getenv("LP_NUM_THREADS"))
                  : std::string(", renderer unavailable: " + render_error))
     << "), median over " << frames
     << " frames; *step + skin ms* and *render ms* split that frame time; *render ms no MSAA*: the same frame "
        "rendered without multisampling. Ratio = our FPS / the paper's. (Real time at dt = 1 ms needs 1000 "
        "physics steps/s; *unstable*: the instability detector stopped that integrator on that grid - the "
        "resized limbs keep their mass and length, so finer grids have lighter particles and shorter links and "
        "symplectic Euler's limit drops below 1 ms.) XPBD at its default "
     << sim::IntegratorParams{}.substeps << " substeps.\n\n";
  md << "| layers | per layer | particles | paper FPS | steps/s implicit | steps/s symplectic | steps/s XPBD | FPS "
        "(step + skin + render) | step + skin ms | render ms | render ms no MSAA | FPS no MSAA | FPS ratio | FPS ratio no "
        "MSAA |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json j1 = nlohmann::json::array();
  for (const T1& t : kTable1) {
    if (opt.quick && t.particles != 800 && t.particles != 220) continue;
    const sim::Scene sized = bench::resized(base, t.L, t.C);
    double sps[3] = {0, 0, 0};
    const IntegratorKind kinds[3] = {IntegratorKind::ImplicitEuler, IntegratorKind::SymplecticEuler,
                                     IntegratorKind::Xpbd};
    for (int k = 0; k < 3; ++k) {
      sim::Scene sc = sized;
      sc.integrator.kind = kinds[k];
      sim::World w(std::make_shared<const sim::Scene>(sc));
      bench::step_n(w, 20);
      sps[k] = step_us(w, steps, blocks);  // us per step (NaN: stopped by the detector)
    }
    double fps = 0, render_ms = 0, phys_ms = 0, render_plain_ms = 0;
    if (renderer) {
      sim::World w(std::make_shared<const sim::Scene>(sized));
      const replay::Camera cam = replay::camera_for(w.scene(), "");
      bench::step_n(w, 20);
      std::vector<double> frame_s, rend_s;
      replay::FrameGeometry g;
      for (int f = 0; f < frames + 2; ++f) {
        const double t0 = bench::wall_seconds();
        bench::step_n(w, 1);
        replay::build_frame(w, cam, "staplesim", &g);
        const double t1 = bench::wall_seconds();
        const replay::Image img = renderer->render(g.frame);
        const double t2 = bench::wall_seconds();
        if (f >= 2) {  // the first frames warm the renderer up
          frame_s.push_back(t2 - t0);
          rend_s.push_back(t2 - t1);
        }
        (void)img;
      }
      fps = 1.0 / median(frame_s);
      render_ms = median(rend_s) * 1e3;
      phys_ms = (median(frame_s) - median(rend_s)) * 1e3;
      if (plain) {  // the same frame without multisampling
        std::vector<double> p;
        for (int f = 0; f < frames / 2 + 2; ++f) {
          const double t1 = bench::wall_seconds();
          plain->render(g.frame);
          if (f >= 2) p.push_back(bench::wall_seconds() - t1);
        }
        render_plain_ms = median(p) * 1e3;
      }
    }
    const double fps_plain = plain ? 1e3 / (phys_ms + render_plain_ms) : 0;
    md << bench::fmt("| %d | %d | %d | %.0f | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", t.L, t.C, t.particles,
                     t.fps,
                     sps_text(sps[0]).c_str(), sps_text(sps[1]).c_str(), sps_text(sps[2]).c_str(),
                     renderer ? bench::fmt("%.1f", fps).c_str() : "-", renderer ? bench::fmt("%.2f", phys_ms).c_str() : "-",
                     renderer ? bench::fmt("%.1f", render_ms).c_str() : "-",
                     plain ? bench::fmt("%.1f", render_plain_ms).c_str() : "-",
                     plain ? bench::fmt("%.1f", fps_plain).c_str() : "-",
                     renderer ? bench::fmt("%.2f", fps / t.fps).c_str() : "-",
                     plain ? bench::fmt("%.2f", fps_plain / t.fps).c_str() : "-");
    auto js = [](double us) { return std::isfinite(us) ? nlohmann::json(1e6 / us) : nlohmann::json(); };
    j1.push_back({{"layers", t.L}, {"per_layer", t.C}, {"particles", t.particles}, {"paper_fps", t.fps},
                  {"steps_per_s_implicit", js(sps[0])}, {"steps_per_s_symplectic", js(sps[1])},
                  {"steps_per_s_xpbd", js(sps[2])}, {"fps_with_render", fps}, {"step_skin_ms", phys_ms},
                  {"render_ms", render_ms}, {"render_ms_no_msaa", render_plain_ms}, {"fps_no_msaa", fps_plain},
                  {"fps_ratio", renderer ? fps / t.fps : 0.0}});
    std::fprintf(stderr, "  table 1: %2d x %2d  steps/s %s / %s / %s  fps %.1f (render %.1f ms)\n", t.L, t.C,
                 sps_text(sps[0]).c_str(), sps_text(sps[1]).c_str(), sps_text(sps[2]).c_str(), fps, render_ms);
  }
  j["table1"] = j1;
  j["renderer"] = renderer ? gl : "unavailable: " + render_error;

  // ---- Tables 2 and 3.
  const int reps = opt.quick ? 3 : 51;
  md << "\n### Tables 2 and 3: split and join times\n\n";
  md << "sim::split_and_join on the default scene's limbs (both limbs' particles and meshes, conforming seam and "
        "bending links on) resized to L x C, cut at limb A's link facing limb B; split and join timed separately "
        "by the library (SplitJoinResult::split_us / join_us); median of "
     << reps
     << " runs, each on a fresh copy of the state. \"20\" split layers on a 20-layer grid cut L_c = 19 (the last "
        "cut layer needs a partially split quad after it). Ratio = paper / ours (speed-up).\n\n";
  md << "| table | layers x per layer | split layers (L_c) | paper split / join / total ms | split ms | join ms | "
        "total ms | speed-up (total) |\n|---|---|---|---|---|---|---|---|\n";
  nlohmann::json j23 = nlohmann::json::array();
  for (const T23& t : kTable23) {
    if (opt.quick && !(t.table == 3 && t.layers == 20)) continue;
    const sim::World w(std::make_shared<const sim::Scene>(bench::resized(base, t.L, t.C)));
    const int Lc = std::min(t.layers, t.L - 1);
    const sim::FireRequest f = bench::facing_fire(w.state(), w.limbs(), Lc);
    std::vector<double> split, join, total;
    std::string error;
    for (int k = 0; k < reps + 1 && error.empty(); ++k) {
      sim::State s = w.state();
      try {
        const sim::SplitJoinResult r = sim::split_and_join(s, w.limbs(), f);
        if (k == 0) continue;  // warm-up
        split.push_back(r.split_us * 1e-3);
        join.push_back(r.join_us * 1e-3);
        total.push_back((r.split_us + r.join_us) * 1e-3);
      } catch (const std::exception& e) {
        error = e.what();
      }
    }
    const double sm = median(split), jm = median(join), tm = median(total);
    if (!error.empty())
      md << bench::fmt("| %d | %d x %d | %d (%d) | %.0f / %.0f / %.0f | rejected: %s | | | |\n", t.table, t.L, t.C,
                       t.layers, Lc, t.split_ms, t.join_ms, t.total_ms, error.c_str());
    else
      md << bench::fmt("| %d | %d x %d | %d (%d) | %.0f / %.0f / %.0f | %.3f | %.3f | %.3f | %.0fx |\n", t.table, t.L,
                       t.C, t.layers, Lc, t.split_ms, t.join_ms, t.total_ms, sm, jm, tm, t.total_ms / tm);
    j23.push_back({{"table", t.table}, {"layers", t.L}, {"per_layer", t.C}, {"split_layers", t.layers},
                   {"layers_cut", Lc}, {"paper_split_ms", t.split_ms}, {"paper_join_ms", t.join_ms},
                   {"paper_total_ms", t.total_ms}, {"split_ms", sm}, {"join_ms", jm}, {"total_ms", tm},
                   {"speedup", tm > 0 ? t.total_ms / tm : 0.0}, {"error", error}});
    std::fprintf(stderr, "  table %d: %d x %d, %d layers: split %.3f join %.3f ms\n", t.table, t.L, t.C, t.layers, sm, jm);
  }
  j["tables23"] = j23;
  md << "\nSuite wall time " << bench::fmt("%.0f", bench::wall_seconds() - t_start) << " s.\n";
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "paper: Tables 1, 2 and 3", md.str());
  return 0;
}

bench::BenchRegistrar reg({"paper", "the paper's Tables 1-3 (steps/s, FPS with 640x480 rendering, split/join ms)", run});

}  // namespace
