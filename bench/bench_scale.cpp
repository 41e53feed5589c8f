// staplesim bench scale: how the step cost grows with the grid (issue "Performance at scale"). Two
// limbs of N x N particles (N = 10 ... 80) with K = 1 ... 4 link rings, the default scene otherwise
// (table, tools idle), every integrator; thread CPU time per World::step at steady state (after the
// limbs have settled), the CG iterations per step of implicit Euler, the exponent b of a least-squares
// fit time = a * links^b over N = 10 ... 80 per integrator and K, and the largest grid that stays real
// time (time per step <= dt). Benchmark code: libm is allowed here.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <vector>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "sim/world.hpp"

namespace {

struct Cell {
  int n = 0, K = 0;
  sim::IntegratorKind kind{};
  size_t links = 0;
  double us = -1;          // thread CPU per step; < 0: unstable
  double cg_it = 0;        // implicit: mean CG iterations per step in the timed blocks
  int cg_capped = 0;       // implicit: timed steps whose CG stopped at the cap
};

size_t alive_links(const sim::State& s) {
  size_t n = 0;
  for (const sim::Link& l : s.links) n += l.alive ? 1 : 0;
  return n;
}

Cell measure(const sim::Scene& base, int n, int K, sim::IntegratorKind kind, bool quick) {
  sim::Scene sc = bench::resized(base, n, n);
  for (auto& l : sc.limbs) l.rings = K;
  sc.integrator.kind = kind;
  // The scene's CG cap (100 iterations) stops grids from about 80 x 80 in their first step (the
  // capped solve lets the energy grow, and the energy check stops the world); the scaling is
  // measured with a cap of 1000 and the capped steps counted.
  sc.integrator.cg_max_iterations = 1000;
  // Thread CPU time of one thread is the measure: the step runs on one (the two-thread step is timed
  // by bench step).
  sc.integrator.threads = 1;
  Cell c;
  c.n = n;
  c.K = K;
  c.kind = kind;
  sim::World w(std::make_shared<const sim::Scene>(std::move(sc)));
  c.links = alive_links(w.state());
  // Settle: the first 0.3 s are the fall onto the table (more CG iterations than the steady state).
  const int settle = quick ? 100 : 300;
  bench::step_n(w, settle);
  if (w.stopped()) return c;
  // Blocks of about 0.2 s of CPU each (at least 20 steps), best of three.
  const double t0 = bench::thread_seconds();
  bench::step_n(w, 10);
  const double per = (bench::thread_seconds() - t0) / 10;
  const int steps = std::max(20, static_cast<int>((quick ? 0.05 : 0.2) / std::max(per, 1e-7)));
  double best = 1e30;
  double it_sum = 0;
  int64_t it_n = 0;
  for (int b = 0; b < 3; ++b) {
    const double t1 = bench::thread_seconds();
    const sim::RunOutcome o =
        bench::step_n(w, steps, [&](const sim::World& ww, const sim::InputFrame&, const sim::StepResult& r) {
          it_sum += r.integrator.iterations;
          ++it_n;
          if (kind == sim::IntegratorKind::ImplicitEuler && r.integrator.iterations >= ww.scene().integrator.cg_max_iterations)
            ++c.cg_capped;
        });
    const double cpu = bench::thread_seconds() - t1;
    if (!o.stable) return c;
    best = std::min(best, cpu * 1e6 / steps);
  }
  c.us = best;
  c.cg_it = it_n ? it_sum / static_cast<double>(it_n) : 0;
  return c;
}

// Least-squares slope of log(us) against log(links) over the stable cells.
double exponent(const std::vector<const Cell*>& cells) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int m = 0;
  for (const Cell* c : cells) {
    if (c->us <= 0) continue;
    const double x = std::log(static_cast<double>(c->links)), y = std::log(c->us);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++m;
  }
  if (m < 2) return NAN;
  return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const double t_start = bench::wall_seconds();
  const sim::Scene base = bench::default_scene();
  const std::vector<int> ns = opt.quick ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 30, 40, 60, 80};
  const std::vector<int> Ks = opt.quick ? std::vector<int>{2} : std::vector<int>{1, 2, 3, 4};
  const sim::IntegratorKind kinds[3] = {sim::IntegratorKind::SymplecticEuler, sim::IntegratorKind::ImplicitEuler,
                                        sim::IntegratorKind::Xpbd};
  std::vector<Cell> cells;
  for (sim::IntegratorKind k : kinds)
    for (int K : Ks)
      for (int n : ns) {
        cells.push_back(measure(base, n, K, k, opt.quick));
        const Cell& c = cells.back();
        std::fprintf(stderr, "  %-16s K=%d %2dx%-2d links %6zu  %10.1f us/step  CG %.1f\n",
                     sim::integrator_name(k), K, n, n, c.links, c.us, c.cg_it);
      }
  const double dt_us = base.dt * 1e6;
  std::ostringstream md;
  md << "Command: `staplesim bench scale" << (opt.quick ? " --quick" : "") << "`  \n" << bench::machine_line(j) << "\n\n";
  md << "Two limbs of N x N particles with K link rings, the default scene otherwise (table, tools idle, dt = "
     << dt_us << " us); thread CPU time per `World::step` after " << (opt.quick ? 100 : 300)
     << " settling steps, best of three blocks of ~0.2 s; CG = mean implicit-Euler CG iterations per step (capped "
        "steps counted apart; one thread; CG capped at 1000 iterations instead of the scene's 100, which stops the 80 x 80 grid in its first step). Exponent b: least-squares fit of time = a links^b over the N of the row.\n\n";
  md << "| integrator | K |";
  for (int n : ns) md << " " << n << "x" << n << " us (links) |";
  md << " exponent b | largest real-time N |\n|---|---|";
  for (size_t i = 0; i < ns.size(); ++i) md << "---|";
  md << "---|---|\n";
  nlohmann::json arr = nlohmann::json::array();
  for (sim::IntegratorKind k : kinds)
    for (int K : Ks) {
      std::vector<const Cell*> row;
      for (const Cell& c : cells)
        if (c.kind == k && c.K == K) row.push_back(&c);
      const double b = exponent(row);
      int largest = 0;
      md << "| " << sim::integrator_name(k) << " | " << K << " |";
      for (const Cell* c : row) {
        if (c->us < 0) {
          md << " unstable |";
        } else {
          md << bench::fmt(" %.0f (%zu)", c->us, c->links);
          if (k == sim::IntegratorKind::ImplicitEuler)
            md << bench::fmt(", CG %.1f%s", c->cg_it, c->cg_capped ? bench::fmt(" (%d capped)", c->cg_capped).c_str() : "");
          md << " |";
          if (c->us <= dt_us) largest = std::max(largest, c->n);
        }
        arr.push_back({{"integrator", sim::integrator_name(k)}, {"K", K}, {"n", c->n}, {"links", c->links},
                       {"us_per_step", c->us}, {"cg_iterations", c->cg_it}, {"cg_capped", c->cg_capped}});
      }
      md << bench::fmt(" %.2f | %s |\n", b, largest ? std::to_string(largest).c_str() : "none");
    }
  j["cells"] = arr;
  md << "\nSuite wall time " << bench::fmt("%.0f", bench::wall_seconds() - t_start) << " s.\n";
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "scale: step cost against grid size", md.str());
  return 0;
}

bench::BenchRegistrar reg({"scale", "step time per integrator for 10x10 ... 80x80 and K = 1...4, fitted exponent", run});

}  // namespace
