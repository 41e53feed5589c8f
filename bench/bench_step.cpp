// staplesim bench step: time per step of the default scene for every integrator, and the paper's
// Table 1 grid sizes (two limbs of L x C particles each), single-threaded.
#include <chrono>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/stepping.hpp"
#include "common/data_dir.hpp"
#include "sim/world.hpp"

namespace {

struct Row {
  int L, C;
  std::string integrator;
  double us_per_step;
  int particles;
};

double time_steps(const std::shared_ptr<const sim::Scene>& sc, int warm, int steps) {
  sim::World w(sc);
  bench::step_n(w, warm);
  if (w.stopped()) return -1;
  // Best of three blocks: the machine is shared; the minimum is the least disturbed estimate.
  double best = 1e30;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    bench::step_n(w, steps);
    if (w.stopped()) return -1;  // an unstable world does no work: report it, do not time it
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / steps;
    best = std::min(best, us);
  }
  return best;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const sim::Scene base = sim::load_scene(common::data_dir() + "/side_to_side.json");
  const sim::IntegratorKind kinds[3] = {sim::IntegratorKind::SymplecticEuler, sim::IntegratorKind::ImplicitEuler,
                                        sim::IntegratorKind::Xpbd};
  const int steps = opt.quick ? 100 : 1000, warm = opt.quick ? 20 : 200;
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
      auto p = std::make_shared<const sim::Scene>(std::move(sc));
      rows.push_back({L, C, sim::integrator_name(k), time_steps(p, warm, steps), 2 * L * C});
      std::fprintf(stderr, "  %2d x %2d  %-16s %8.1f us/step\n", L, C, rows.back().integrator.c_str(),
                   rows.back().us_per_step);
    }
  }
  const double dt_us = base.dt * 1e6;
  std::ostringstream md;
  md << "Command: `staplesim bench step" << (opt.quick ? " --quick" : "") << "`  \n";
  md << "Machine: " << j["machine"]["cpu"].get<std::string>() << ", one core used; " << j["machine"]["compiler"].get<std::string>()
     << " " << j["machine"]["flags"].get<std::string>() << "; " << j["machine"]["date"].get<std::string>() << "\n\n";
  md << "Time per step (dt = " << dt_us << " us) of the default scene's physics with two limbs of L x C particles, "
        "K = 2, tools idle, limbs settling on the table; best of three blocks of " << steps << " steps. "
        "Real-time factor = dt / time per step (target for the default 20 x 20 scene: >= 4 with every integrator).\n\n";
  md << "| L x C per limb | particles | symplectic Euler us | x RT | implicit Euler us | x RT | XPBD us | x RT |\n";
  md << "|---|---|---|---|---|---|---|---|\n";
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
    const std::string line = head + cell(rows[i]) + "| " + cell(rows[i + 1]) + "| " + cell(rows[i + 2]) + "|\n";
    md << line;
    std::printf("%s", line.c_str());
  }
  for (const Row& r : rows)
    arr.push_back({{"layers", r.L}, {"per_layer", r.C}, {"particles", r.particles}, {"integrator", r.integrator},
                   {"stable", r.us_per_step >= 0}, {"us_per_step", r.us_per_step},
                   {"realtime_factor", r.us_per_step > 0 ? dt_us / r.us_per_step : 0.0}});
  j["rows"] = arr;
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "step: time per step", md.str());
  return 0;
}

bench::BenchRegistrar reg({"step", "time per step per integrator; the paper's Table 1 grid sizes", run});

}  // namespace
