// staplesim bench step: time per step of the default scene for every integrator, and the paper's
// Table 1 grid sizes (two limbs of L x C particles each), single-threaded; implicit Euler and XPBD
// also with their two-thread step.
#include <chrono>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "common/data_dir.hpp"
#include "sim/simd_path.hpp"
#include "sim/world.hpp"

namespace {

struct Row {
  int L, C;
  std::string integrator;
  double us_per_step;
  int particles;
  double contact_us = 0;  // of which tissue contact (broadphase and terms), same block
  double cg = 0;          // CG iterations per step (implicit), same block
  double us_2t = -1;      // implicit Euler, XPBD: the same with the two-thread step (us_per_step: one thread)
};

struct Timing {
  double us = -1, contact_us = 0, cg = 0;
  int threads = 0;  // threads the step ran on (implicit Euler, XPBD; STAPLESIM_THREADS overrides the scene)
};

// Steady state: `warm` steps first (the limbs settle on the table in ~2 s), then the best of three
// blocks (the machine is shared; the minimum is the least disturbed estimate), with that block's
// contact time and CG iterations.
Timing time_steps(const std::shared_ptr<const sim::Scene>& sc, int warm, int steps) {
  sim::World w(sc);
  bench::step_n(w, warm);
  Timing best;
  if (w.stopped()) return best;
  for (int rep = 0; rep < 3; ++rep) {
    double contact = 0;
    long cg = 0;
    int threads = 0;
    const auto t0 = std::chrono::steady_clock::now();
    bench::step_n(w, steps, [&](const sim::World&, const sim::InputFrame&, const sim::StepResult& r) {
      contact += r.timings.contact_us;
      cg += r.integrator.iterations;
      threads = r.integrator.threads;
    });
    if (w.stopped()) return Timing{};  // an unstable world does no work: report it, do not time it
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / steps;
    if (best.us < 0 || us < best.us) best = Timing{us, contact / steps, static_cast<double>(cg) / steps, threads};
  }
  return best;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const sim::Scene base = sim::load_scene(common::data_dir() + "/side_to_side.json");
  const sim::IntegratorKind kinds[3] = {sim::IntegratorKind::SymplecticEuler, sim::IntegratorKind::ImplicitEuler,
                                        sim::IntegratorKind::Xpbd};
  const int steps = opt.quick ? 300 : 1000, warm = 2000;
  std::fprintf(stderr, "  SIMD path: %s\n", sim::simd::active_path_name());
  j["simd_path"] = sim::simd::active_path_name();
  std::vector<Row> rows;
  const std::vector<std::pair<int, int>> sizes =
      opt.quick ? std::vector<std::pair<int, int>>{{20, 20}}
                : std::vector<std::pair<int, int>>{{11, 10}, {20, 10}, {20, 15}, {20, 20}, {25, 20}, {25, 24},
                                                   {26, 27}, {28, 29}, {30, 30}, {32, 32}, {35, 32}, {35, 35}};
  for (auto [L, C] : sizes) {
    for (sim::IntegratorKind k : kinds) {
      sim::Scene sc = base;
      sc.integrator.kind = k;
      for (auto& l : sc.limbs) {
        l.layers = L;
        l.per_layer = C;
        l.pinned_layers = {L - 1};
        l.antimesenteric = l.antimesenteric * C / 20;
      }
      // Implicit Euler and XPBD with one thread and with two (sim/parallel.hpp; the same bits), side
      // by side.
      const bool threaded = k != sim::IntegratorKind::SymplecticEuler;
      if (threaded) sc.integrator.threads = 1;
      sim::Scene sc2 = sc;
      sc2.integrator.threads = 2;
      auto p = std::make_shared<const sim::Scene>(std::move(sc));
      const Timing t = time_steps(p, warm, steps);
      rows.push_back({L, C, sim::integrator_name(k), t.us, 2 * L * C, t.contact_us, t.cg});
      int ran2 = 0;
      if (threaded) {
        const Timing t2 = time_steps(std::make_shared<const sim::Scene>(std::move(sc2)), warm, steps);
        rows.back().us_2t = t2.us;
        ran2 = t2.threads;
      }
      std::fprintf(stderr, "  %2d x %2d  %-16s %8.1f us/step (contact %.1f us, CG %.1f)", L, C,
                   rows.back().integrator.c_str(), rows.back().us_per_step, t.contact_us, t.cg);
      if (threaded) std::fprintf(stderr, "; 2 threads %.1f us/step (ran on %d, 1 thread on %d)", rows.back().us_2t, ran2, t.threads);
      std::fprintf(stderr, "\n");
    }
  }
  const double dt_us = base.dt * 1e6;
  std::ostringstream md;
  md << "Command: `staplesim bench step" << (opt.quick ? " --quick" : "") << "`  \n";
  md << "Machine: " << j["machine"]["cpu"].get<std::string>() << ", one core used; " << j["machine"]["compiler"].get<std::string>()
     << " " << j["machine"]["flags"].get<std::string>() << "; " << j["machine"]["date"].get<std::string>() << "\n\n";
  md << "Time per step (dt = " << dt_us << " us) of the default scene's physics with two limbs of L x C particles, "
        "K = 2, tools idle, at steady state (after " << warm << " steps at rest on the table); best of three blocks of "
     << steps << " steps; the tissue-contact share of the step (broadphase and terms) and the CG iterations per "
        "step of implicit Euler in that block in the last table. "
        "Real-time factor = dt / time per step (target for the default 20 x 20 scene: >= 4 with every integrator).\n\n";
  md << "SIMD path: " << sim::simd::active_path_name() << " (sim/simd_path.hpp; STAPLESIM_SIMD=auto|sse2|avx2, the same bits on each).\n\n";
  md << "Implicit Euler and XPBD run with one thread and again with the two-thread step (sim/parallel.hpp: "
        "the two limbs side by side on a persistent worker, the same bits; STAPLESIM_THREADS in the "
        "environment overrides both).\n\n";
  md << "| L x C per limb | particles | symplectic Euler us | x RT | implicit Euler us | x RT | implicit Euler 2 threads us | x RT | XPBD us | x RT | XPBD 2 threads us | x RT |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json arr = nlohmann::json::array();
  auto cell = [&](const Row& r) {
    char c[64];
    if (r.us_per_step < 0) std::snprintf(c, sizeof c, "unstable | - ");
    else std::snprintf(c, sizeof c, "%.1f | %.1f ", r.us_per_step, dt_us / r.us_per_step);
    return std::string(c);
  };
  for (size_t i = 0; i < rows.size(); i += 3) {
    char head[64];
    std::snprintf(head, sizeof head, "| %d x %d | %d | ", rows[i].L, rows[i].C, rows[i].particles);
    Row two = rows[i + 1], xpbd_two = rows[i + 2];
    two.us_per_step = two.us_2t;
    xpbd_two.us_per_step = xpbd_two.us_2t;
    const std::string line = head + cell(rows[i]) + "| " + cell(rows[i + 1]) + "| " + cell(two) + "| " +
                             cell(rows[i + 2]) + "| " + cell(xpbd_two) + "|\n";
    md << line;
    std::printf("%s", line.c_str());
  }
  md << "\n| L x C per limb | integrator | us per step | of which contact us | CG iterations per step |\n|---|---|---|---|---|\n";
  for (const Row& r : rows)
    md << "| " << r.L << " x " << r.C << " | " << r.integrator << " | " << bench::fmt("%.1f", r.us_per_step) << " | "
       << bench::fmt("%.1f", r.contact_us) << " | " << (r.integrator == "implicit_euler" ? bench::fmt("%.1f", r.cg) : std::string("-")) << " |\n";
  for (const Row& r : rows) {
    arr.push_back({{"layers", r.L}, {"per_layer", r.C}, {"particles", r.particles}, {"integrator", r.integrator},
                   {"stable", r.us_per_step >= 0}, {"us_per_step", r.us_per_step}, {"contact_us", r.contact_us},
                   {"cg_iterations", r.cg},
                   {"realtime_factor", r.us_per_step > 0 ? dt_us / r.us_per_step : 0.0}});
    if (r.integrator != "symplectic_euler") {  // us_per_step is the one-thread step
      arr.back()["us_per_step_2_threads"] = r.us_2t;
      arr.back()["realtime_factor_2_threads"] = r.us_2t > 0 ? dt_us / r.us_2t : 0.0;
    }
  }
  j["rows"] = arr;
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "step: time per step", md.str());
  return 0;
}

bench::BenchRegistrar reg({"step", "time per step per integrator; the paper's Table 1 grid sizes", run});

}  // namespace
