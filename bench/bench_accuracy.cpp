// staplesim bench accuracy: position error against run time for every integrator and a sweep of its
// cost parameters, on the standard pull scenario of the default limb (bench/scenarios.hpp) against a
// converged reference; analytic cases (damped spring in closed form, hanging chain at static
// equilibrium) with measured orders of convergence; a work-precision SVG plot.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "bench/svg_plot.hpp"
#include "sim/forces.hpp"

namespace {

using sim::IntegratorKind;
using sim::Vec3;

const char* short_name(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::SymplecticEuler: return "symplectic Euler";
    case IntegratorKind::ImplicitEuler: return "implicit Euler";
    case IntegratorKind::Xpbd: return "XPBD";
  }
  return "?";
}

// ---- Pull scenario ------------------------------------------------------------------------------

struct Config {
  std::string family;  // curve in the plot
  IntegratorKind kind;
  double dt;
  int substeps = 10, iterations = 1;
  double tol = 1e-6;
  int cg_max = 100;
  std::string label;  // the swept parameter's value, shown next to the point
};

struct Result {
  Config c;
  double order = NAN;  // log(e_prev / e) / log(h_prev / h) against the previous point of the family
  bool stable = true;
  bench::ErrorStats err;
  double cpu_per_sim_s = 0;  // s of integrator CPU time per simulated s
  double cg_iterations = 0;  // mean per step (implicit)
  int64_t capped_steps = 0, steps = 0;  // implicit: steps whose CG stopped at its cap
  bool capped() const { return capped_steps > 0; }
  bool usable() const { return stable && !capped(); }  // plotted / ordered as the integrator's accuracy
};

std::string dt_label(double dt) { return bench::fmt("dt=%gms", dt * 1e3); }

std::vector<Config> sweep(bool quick) {
  std::vector<Config> c;
  const IntegratorKind SE = IntegratorKind::SymplecticEuler, IE = IntegratorKind::ImplicitEuler,
                       XP = IntegratorKind::Xpbd;
  const std::vector<double> se_dt = quick ? std::vector<double>{1e-3, 5e-4, 2.5e-4}
                                          : std::vector<double>{2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5};
  for (double dt : se_dt) c.push_back({"symplectic Euler (dt)", SE, dt, 10, 1, 1e-6, 100, dt_label(dt)});
  const std::vector<double> ie_dt = quick ? std::vector<double>{2e-3, 1e-3, 5e-4}
                                          : std::vector<double>{5e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5};
  const sim::IntegratorParams defaults;  // the dt sweep at the default CG tolerance and cap
  for (double dt : ie_dt)
    c.push_back({bench::fmt("implicit Euler (dt, tol %g)", defaults.cg_tolerance), IE, dt, 10, 1,
                 defaults.cg_tolerance, defaults.cg_max_iterations, dt_label(dt)});
  const std::vector<double> tols = quick ? std::vector<double>{1e-2, 1e-4, 1e-6}
                                         : std::vector<double>{1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10};
  for (double tol : tols)
    c.push_back({"implicit Euler (CG tolerance, dt 1ms)", IE, 1e-3, 10, 1, tol, 1000, bench::fmt("tol=%g", tol)});
  if (!quick)
    for (int cap : {1, 2, 3, 5})
      c.push_back({"implicit Euler (CG cap, dt 1ms)", IE, 1e-3, 10, 1, 1e-6, cap, bench::fmt("cap=%d", cap)});
  const std::vector<int> subs = quick ? std::vector<int>{2, 10} : std::vector<int>{1, 2, 3, 5, 10, 20, 40, 80, 160};
  for (int s : subs) c.push_back({"XPBD (substeps, dt 1ms)", XP, 1e-3, s, 1, 1e-6, 100, bench::fmt("sub=%d", s)});
  if (!quick) {
    for (int it : {2, 4})
      c.push_back({"XPBD (iterations, 10 substeps)", XP, 1e-3, 10, it, 1e-6, 100, bench::fmt("it=%d", it)});
    for (double dt : {5e-3, 2e-3, 5e-4})
      c.push_back({"XPBD (dt, 10 substeps)", XP, dt, 10, 1, 1e-6, 100, dt_label(dt)});
  }
  return c;
}

bench::PullRun run_config(const sim::Scene& limb, const bench::PullSpec& spec, const Config& c,
                          const sim::State* start) {
  return bench::run_pull(bench::with_integrator(limb, c.kind, c.dt, c.substeps, c.iterations, c.tol, c.cg_max), spec,
                         start);
}

// Richardson extrapolation 2 x(h/2) - x(h) of two first-order runs (same samples).
bench::PullRun richardson(const bench::PullRun& coarse, const bench::PullRun& fine) {
  bench::PullRun r = fine;
  for (size_t k = 0; k < r.samples.size(); ++k)
    for (size_t i = 0; i < r.samples[k].size(); ++i) r.samples[k][i] = fine.samples[k][i] * 2.0 - coarse.samples[k][i];
  return r;
}

// ---- Analytic cases -----------------------------------------------------------------------------

// m u'' = -k u - c u', u(0) = u0, u'(0) = 0: m = 1 g, k = 10 N/m (omega0 = 100 rad/s), zeta = 0.1,
// u0 = 1 mm beyond the 10 mm rest length, T = 0.1 s.
struct Osc {
  double m = 1e-3, k = 10, zeta = 0.1, u0 = 1e-3, rest = 0.01, T = 0.1;
  double c() const { return 2 * zeta * std::sqrt(k * m); }
  double u(double t) const {
    const double w0 = std::sqrt(k / m), s = zeta * w0, wd = w0 * std::sqrt(1 - zeta * zeta);
    return std::exp(-s * t) * (u0 * std::cos(wd * t) + (s * u0 / wd) * std::sin(wd * t));
  }
};

void add_particle(sim::State& s, Vec3 x, double m, bool pinned) {
  s.x.push_back(x);
  s.v.push_back({});
  s.mass.push_back(m);
  s.inv_mass.push_back(pinned ? 0.0 : 1.0 / m);
  s.warm_dv.push_back({});
  s.warm_dv_prev.push_back({});
}
void add_link(sim::State& s, uint32_t a, uint32_t b, double rest, double k, double c) {
  sim::Link l;
  l.a = a;
  l.b = b;
  l.rest = rest;
  l.stiffness = k;
  l.damping = c;
  s.links.push_back(l);
  ++s.topology_version;
}

sim::Scene tiny_scene(IntegratorKind kind, double dt, Vec3 g, int substeps) {
  sim::Scene sc;
  sc.dt = dt;
  sc.gravity = g;
  sc.integrator.kind = kind;
  sc.integrator.substeps = substeps;
  sc.integrator.iterations = 1;
  sc.integrator.cg_tolerance = 1e-12;
  sc.integrator.cg_max_iterations = 1000;
  return sc;
}

struct SpringErr {
  double max = 0, at_T = 0;  // m
};

// Errors sampled every 1 ms (a multiple of every dt used).
SpringErr spring_error(IntegratorKind kind, double dt, int substeps) {
  const Osc o;
  const sim::Scene sc = tiny_scene(kind, dt, {}, substeps);
  sim::State s;
  add_particle(s, {0, 0, 0}, o.m, true);
  add_particle(s, {o.rest + o.u0, 0, 0}, o.m, false);
  add_link(s, 0, 1, o.rest, o.k, o.c());
  auto integ = sim::make_integrator(sc.integrator);
  const int64_t steps = std::llround(o.T / dt), every = std::max<int64_t>(1, std::llround(1e-3 / dt));
  SpringErr e;
  for (int64_t i = 1; i <= steps; ++i) {
    integ->advance(sc, s, nullptr);
    const double err = std::fabs(s.x[1].x - (o.rest + o.u(static_cast<double>(i) * dt)));
    if (i % every == 0) e.max = std::max(e.max, err);
    if (i == steps) e.at_T = err;
  }
  return e;
}

// Hanging chain: N free particles of the default particle mass below a pinned one, default stretch
// stiffness, rest 5 mm, link damping 0.02 N s/m, settled for `T` s. Exact static extensions:
// spring i (from the top) carries (N - i + 1) m g.
struct ChainErr {
  double worst_rel = 0;   // worst relative extension error
  double sag_err_mm = 0;  // bottom particle position error
  double vmax = 0;        // largest speed at the end (settled?)
};
ChainErr chain_error(IntegratorKind kind, double dt, int substeps, double T) {
  const int N = 20;
  const double m = 62.5e-6, k = 10, rest = 0.005, c = 0.02, g = 9.81;
  const sim::Scene sc = tiny_scene(kind, dt, {0, 0, -g}, substeps);
  sim::State s;
  add_particle(s, {0, 0, 0}, m, true);
  for (int i = 1; i <= N; ++i) {
    add_particle(s, {0, 0, -rest * i}, m, false);
    add_link(s, static_cast<uint32_t>(i - 1), static_cast<uint32_t>(i), rest, k, c);
  }
  auto integ = sim::make_integrator(sc.integrator);
  const int64_t steps = std::llround(T / dt);
  for (int64_t i = 0; i < steps; ++i) integ->advance(sc, s, nullptr);
  ChainErr e;
  double z_exact = 0;
  for (int i = 1; i <= N; ++i) {
    const double ext = std::fabs(s.x[i].z - s.x[i - 1].z) - rest;
    const double exact = (N - i + 1) * m * g / k;
    e.worst_rel = std::max(e.worst_rel, std::fabs(ext - exact) / exact);
    z_exact -= rest + exact;
  }
  e.sag_err_mm = std::fabs(s.x[N].z - z_exact) * 1e3;
  for (const Vec3& v : s.v) e.vmax = std::max(e.vmax, sim::norm(v));
  return e;
}

double order(double e_coarse, double e_fine, double ratio) { return std::log(e_coarse / e_fine) / std::log(ratio); }

// ---- Suite --------------------------------------------------------------------------------------

// One scenario (pull from equilibrium, or the drop from the rest shape): reference, sweep, table,
// plot. Appends its markdown to md and its JSON to jcase.
struct Case {
  std::string key, title, what, svg, plot_title;
  bench::PullSpec spec;
  const sim::State* start = nullptr;
};

bool run_case(const bench::Options& opt, const sim::Scene& limb, const Case& cs, std::ostringstream& md,
              nlohmann::json& jcase) {
  const bench::PullSpec& spec = cs.spec;
  // Reference: symplectic Euler at h_r, h_r / 2, h_r / 4, Richardson-extrapolated (first order:
  // R(h) = 2 x(h / 2) - x(h) is second order), R(h_r) is the reference and |R(h_r) - R(h_r / 2)|
  // says how much it still moves when refined.
  const double h_r = opt.quick ? 1e-3 / 32 : 1e-3 / 128;
  std::fprintf(stderr, "accuracy (%s): reference runs (symplectic Euler at %g, %g, %g us)\n", cs.key.c_str(),
               h_r * 1e6, h_r * 5e5, h_r * 2.5e5);
  const Config refc{"ref", IntegratorKind::SymplecticEuler, h_r};
  const bench::PullRun r1 = run_config(limb, spec, refc, cs.start);
  Config refc2 = refc;
  refc2.dt = h_r / 2;
  const bench::PullRun r2 = run_config(limb, spec, refc2, cs.start);
  Config refc4 = refc;
  refc4.dt = h_r / 4;
  const bench::PullRun r4 = run_config(limb, spec, refc4, cs.start);
  if (!r1.stable || !r2.stable || !r4.stable) {
    std::fprintf(stderr, "accuracy (%s): the reference runs went unstable\n", cs.key.c_str());
    return false;
  }
  const bench::PullRun ref = richardson(r1, r2), ref_fine = richardson(r2, r4);
  const bench::ErrorStats ref_change = bench::compare(ref, ref_fine);   // extrapolated, refined once more
  const bench::ErrorStats plain_change = bench::compare(r2, r4);        // un-extrapolated h_r/2 vs h_r/4
  // Scale of the errors: largest displacement from the start.
  double max_disp_mm = 0;
  for (const auto& smp : ref.samples)
    for (size_t i = 0; i < smp.size(); ++i)
      max_disp_mm = std::max(max_disp_mm, sim::norm(smp[i] - ref.samples[0][i]) * 1e3);

  std::vector<Result> results;
  for (const Config& c : sweep(opt.quick)) {
    const bench::PullRun r = run_config(limb, spec, c, cs.start);
    Result res;
    res.c = c;
    res.stable = r.stable;
    res.cpu_per_sim_s = r.cpu_s / spec.T;
    res.cg_iterations = r.cg_iterations;
    res.capped_steps = c.kind == IntegratorKind::ImplicitEuler ? r.capped_steps : 0;
    res.steps = r.steps;
    if (r.stable) res.err = bench::compare(r, ref);
    results.push_back(res);
    std::fprintf(stderr, "  %-40s %-10s %s%s  rms %.3e mm  max %.3e mm  final %.3e mm  cpu %.3f s/s\n",
                 c.family.c_str(), c.label.c_str(), r.stable ? "stable  " : "UNSTABLE",
                 res.capped() ? bench::fmt(" capped %lld/%lld", static_cast<long long>(res.capped_steps),
                                           static_cast<long long>(res.steps)).c_str()
                              : "",
                 res.err.rms_mm, res.err.max_mm, res.err.final_mm, res.cpu_per_sim_s);
  }
  // Orders along dt / substep sweeps (h = dt / substeps for XPBD, dt otherwise); capped points are
  // not the integrator's accuracy and break the chain.
  auto h_of = [](const Config& c) { return c.kind == IntegratorKind::Xpbd ? c.dt / c.substeps : c.dt; };
  for (size_t i = 1; i < results.size(); ++i) {
    Result& r = results[i];
    const Result& p = results[i - 1];
    if (p.c.family != r.c.family || !p.usable() || !r.usable()) continue;
    if (h_of(p.c) == h_of(r.c)) continue;  // tolerance / cap / iteration sweeps: same h
    r.order = std::log(p.err.rms_mm / r.err.rms_mm) / std::log(h_of(p.c) / h_of(r.c));
  }
  double smallest = INFINITY;
  int n_capped = 0;
  for (const Result& r : results) {
    if (r.usable()) smallest = std::min(smallest, r.err.rms_mm);
    if (r.stable && r.capped()) ++n_capped;
  }

  md << "### " << cs.title << "\n\n" << cs.what;
  md << "Default limb A alone (" << limb.limbs[0].layers << " x " << limb.limbs[0].per_layer
     << ", the scene's links (stretch, shear) and bending hinges, layer " << limb.limbs[0].layers - 1
     << " pinned), no table and no contact (nothing to touch). ";
  if (!spec.grasp_j.empty())
    md << "Three particles of layer 0 (j = 14, 15, 16) held by zero-rest-length anchors (the forceps' grasp "
          "springs, "
       << limb.tools[0].grasp_stiffness << " N/m, " << limb.tools[0].grasp_damping
       << " N s/m) to a tool point moving 20 mm (up and away from the limb at 45 degrees) along a quintic "
          "smoothstep from t = "
       << spec.pull_start << " s to " << spec.pull_start + spec.pull_duration << " s. ";
  md << spec.T << " s simulated, positions of the free particles compared every " << spec.sample_dt * 1e3
     << " ms. Same scenario and start for every integrator (the integrator is called directly with the hinges "
        "of the step's start state, the tool pose is set analytically at the end of each step). The particles "
        "move up to "
     << bench::fmt("%.1f", max_disp_mm) << " mm from the start.\n\n";
  md << "Reference: the same model by symplectic Euler at h = " << bench::fmt("%.4g", h_r * 1e6) << " us and h/2, "
        "Richardson-extrapolated (2 x(h/2) - x(h), second order). Refined once more (h/2 and h/4), the reference "
        "changes by "
     << bench::fmt("%.2e mm RMS, %.2e mm max", ref_change.rms_mm, ref_change.max_mm)
     << "; the smallest RMS error reported below (uncapped) is " << bench::fmt("%.2e mm", smallest) << " ("
     << bench::fmt("%.0f", smallest / std::max(ref_change.rms_mm, 1e-300))
     << " x larger). (Without extrapolation, h/2 against h/4 differ by "
     << bench::fmt("%.2e mm RMS", plain_change.rms_mm) << ".)\n\n";
  md << "Errors: *final* = RMS over the particles at t = T; *max* = largest particle error at any sample; "
        "*RMS* = over particles and samples. *CPU s / sim s* = thread CPU time spent in the integrator per "
        "simulated second (CPU time rather than wall time because the machine is shared; single run per "
        "configuration). Real-time needs < 1; the 4x real-time target < 0.25 (for two limbs: twice this). "
        "*capped*: implicit Euler runs in which CG stopped at its iteration cap in some steps (count of "
        "steps given); their error is that of an unconverged solve, not of implicit Euler, so they are listed "
        "but left out of the orders, the smallest error and the plot ("
     << n_capped << " such runs here).\n\n";
  md << "| integrator / swept parameter | value | stable | final mm | max mm | RMS mm | order (RMS, in h) | CPU s / sim s | CG it/step |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json jr = nlohmann::json::array();
  for (const Result& r : results) {
    std::string st = r.stable ? "yes" : "**no** (detector)";
    if (r.stable && r.capped())
      st = bench::fmt("capped (%lld of %lld steps)", static_cast<long long>(r.capped_steps),
                      static_cast<long long>(r.steps));
    md << "| " << r.c.family << " | " << r.c.label << " | " << st << " | "
       << (r.stable ? bench::fmt("%.3g | %.3g | %.3g", r.err.final_mm, r.err.max_mm, r.err.rms_mm) : "- | - | -")
       << " | " << (std::isfinite(r.order) ? bench::fmt("%.2f", r.order) : std::string("-")) << " | "
       << bench::fmt("%.3f", r.cpu_per_sim_s) << " | "
       << (r.c.kind == IntegratorKind::ImplicitEuler ? bench::fmt("%.1f", r.cg_iterations) : "-") << " |\n";
    jr.push_back({{"family", r.c.family}, {"integrator", sim::integrator_name(r.c.kind)}, {"dt_s", r.c.dt},
                  {"substeps", r.c.substeps}, {"iterations", r.c.iterations}, {"cg_tolerance", r.c.tol},
                  {"cg_max_iterations", r.c.cg_max}, {"stable", r.stable}, {"capped_steps", r.capped_steps},
                  {"steps", r.steps}, {"final_mm", r.err.final_mm},
                  {"max_mm", r.err.max_mm}, {"rms_mm", r.err.rms_mm}, {"cpu_s_per_sim_s", r.cpu_per_sim_s},
                  {"cg_iterations_per_step", r.cg_iterations},
                  {"order_rms", std::isfinite(r.order) ? nlohmann::json(r.order) : nlohmann::json()}});
  }
  // At the default settings (dt = 1 ms; implicit: the default CG tolerance and cap; XPBD: the default
  // substeps, 1 iteration).
  {
    const sim::IntegratorParams defaults;
    md << "\nAt the default settings (dt = 1 ms):";
    bool any = false;
    for (const Result& r : results) {
      const bool is_default =
          r.c.dt == 1e-3 &&
          ((r.c.kind == IntegratorKind::SymplecticEuler) ||
           (r.c.kind == IntegratorKind::ImplicitEuler && r.c.tol == defaults.cg_tolerance &&
            r.c.cg_max == defaults.cg_max_iterations) ||
           (r.c.kind == IntegratorKind::Xpbd && r.c.substeps == defaults.substeps && r.c.iterations == 1));
      if (!is_default || !r.stable) continue;
      any = true;
      md << bench::fmt(" %s%s%s %.3g mm RMS / %.3g mm max / %.3g mm final at %.3f CPU s per simulated s;",
                       short_name(r.c.kind),
                       r.c.kind == IntegratorKind::Xpbd ? bench::fmt(" (%d substeps)", r.c.substeps).c_str() : "",
                       r.capped() ? " (capped)" : "", r.err.rms_mm, r.err.max_mm, r.err.final_mm, r.cpu_per_sim_s);
    }
    md << (any ? "" : " (no run of the sweep at the defaults)") << " (one limb).\n";
  }
  jcase = {{"T_s", spec.T},
           {"from_equilibrium", cs.start != nullptr},
           {"reference", {{"integrator", "symplectic_euler"}, {"h_s", h_r}, {"richardson", true}}},
           {"reference_change_rms_mm", ref_change.rms_mm},
           {"reference_change_max_mm", ref_change.max_mm},
           {"plain_refinement_rms_mm", plain_change.rms_mm},
           {"smallest_reported_rms_mm", smallest},
           {"max_displacement_mm", max_disp_mm},
           {"capped_runs", n_capped},
           {"runs", jr}};

  // Work-precision plot: stable, uncapped runs only.
  bench::Plot plot;
  plot.title = cs.plot_title;
  plot.xlabel = "integrator CPU time per simulated second (s)";
  plot.ylabel = "RMS position error vs reference (mm)";
  std::vector<std::string> families;
  for (const Result& r : results)
    if (std::find(families.begin(), families.end(), r.c.family) == families.end()) families.push_back(r.c.family);
  for (size_t f = 0; f < families.size(); ++f) {
    bench::PlotSeries s;
    s.name = families[f];
    s.color = bench::palette(static_cast<int>(f));
    for (const Result& r : results)
      if (r.c.family == families[f] && r.usable()) {
        s.x.push_back(r.cpu_per_sim_s);
        s.y.push_back(r.err.rms_mm);
        s.labels.push_back(r.c.label);
      }
    if (!s.x.empty()) plot.series.push_back(s);
  }
  const std::string svg = opt.out_dir + "/" + cs.svg;
  const bool wrote = bench::write_svg(plot, svg);
  if (wrote)
    md << "\nPlot: `" << cs.svg
       << "` (log-log, one curve per integrator and swept parameter; capped and unstable runs left out).\n\n";
  jcase["plot"] = wrote ? svg : "";
  return true;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const double t_start = bench::wall_seconds();
  const sim::Scene limb = bench::single_limb(bench::default_scene(), false);
  std::ostringstream md;
  md << "Command: `staplesim bench accuracy" << (opt.quick ? " --quick" : "") << "`  \n" << bench::machine_line(j)
     << "\n\n";

  // Pull from the static equilibrium of the hanging limb.
  std::fprintf(stderr, "accuracy: settling the hanging limb\n");
  const bench::Settled eq = bench::settle_hanging(limb);
  {
    Case cs;
    cs.key = "pull";
    cs.title = "Standard pull scenario (from equilibrium)";
    cs.what = bench::fmt(
        "Starts from the static equilibrium of the hanging limb, found once and used by every integrator and the "
        "reference: implicit Euler (dt 5 ms, CG 1e-10) with the velocities zeroed after every step (a damped "
        "Newton iteration on f = 0), stopped at a largest net force on a free particle of 1e-9 m g or after 3000 "
        "steps: %d steps, largest net force %.1e m g (an acceleration of %.1e m/s^2; the limb sags up to %.1f mm "
        "from its rest shape). Before the pull starts (almost) nothing moves, so the errors are those of the "
        "pull.\n\n",
        eq.steps, eq.residual_mg, eq.residual_mg * 9.81, eq.sag_mm);
    cs.svg = "accuracy_work_precision.svg";
    cs.plot_title = "Work-precision, pull from equilibrium (default limb)";
    if (opt.quick) {
      cs.spec.T = 0.5;
      cs.spec.pull_start = 0.05;
      cs.spec.pull_duration = 0.4;
    }
    cs.start = &eq.state;
    nlohmann::json jc;
    if (!run_case(opt, limb, cs, md, jc)) return 1;
    jc["settle"] = {{"steps", eq.steps}, {"residual_mg", eq.residual_mg}, {"sag_mm", eq.sag_mm}};
    j["pull"] = jc;
  }
  // Drop: released from the rest shape under gravity, no tool.
  {
    Case cs;
    cs.key = "drop";
    cs.title = "Drop from the rest shape";
    cs.what =
        "The limb released at rest from its rest shape under gravity (no tool, no anchors): the transient of the "
        "fall onto its equilibrium, which is what the old pull scenario measured before its pull began.\n\n";
    cs.svg = "accuracy_drop_work_precision.svg";
    cs.plot_title = "Work-precision, drop from the rest shape (default limb)";
    cs.spec.grasp_j.clear();
    cs.spec.pull = {};
    cs.spec.T = opt.quick ? 0.3 : 1.0;
    nlohmann::json jc;
    if (!run_case(opt, limb, cs, md, jc)) return 1;
    j["drop"] = jc;
  }

  // Analytic: damped spring.
  md << "### Damped spring (closed form)\n\n";
  md << "One free particle (1 g) on a pinned spring, k = 10 N/m (omega0 = 100 rad/s), zeta = 0.1, released 1 mm "
        "beyond its 10 mm rest length; errors against the closed form, max over samples every 1 ms up to T = 0.1 s "
        "and at T. XPBD with its default "
     << sim::IntegratorParams{}.substeps
     << " substeps (h = dt / substeps) for the dt sweep, and a substep sweep at dt = 1 ms. Orders from successive "
        "halvings.\n\n";
  md << "| integrator | dt (ms) | substeps | max error (um) | error at T (um) | order (max) | order (at T) |\n";
  md << "|---|---|---|---|---|---|---|\n";
  nlohmann::json jspring = nlohmann::json::array();
  const IntegratorKind kinds[3] = {IntegratorKind::SymplecticEuler, IntegratorKind::ImplicitEuler, IntegratorKind::Xpbd};
  std::vector<double> dts = {1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5};
  if (opt.quick) dts.resize(3);
  auto spring_rows = [&](IntegratorKind k, const std::vector<std::pair<double, int>>& pts) {
    SpringErr prev;
    double prev_h = 0;
    std::vector<double> orders;
    for (size_t i = 0; i < pts.size(); ++i) {
      const SpringErr e = spring_error(k, pts[i].first, pts[i].second);
      const double h = pts[i].first / pts[i].second;
      double om = NAN, ot = NAN;
      if (i > 0) {
        om = order(prev.max, e.max, prev_h / h);
        ot = order(prev.at_T, e.at_T, prev_h / h);
        orders.push_back(om);
      }
      md << "| " << short_name(k) << " | " << bench::fmt("%g", pts[i].first * 1e3) << " | " << pts[i].second << " | "
         << bench::fmt("%.4g | %.4g", e.max * 1e6, e.at_T * 1e6) << " | "
         << (i > 0 ? bench::fmt("%.3f | %.3f", om, ot) : std::string("- | -")) << " |\n";
      jspring.push_back({{"integrator", sim::integrator_name(k)}, {"dt_s", pts[i].first}, {"substeps", pts[i].second},
                         {"max_error_m", e.max}, {"error_at_T_m", e.at_T},
                         {"order_max", i > 0 ? nlohmann::json(om) : nlohmann::json()}});
      prev = e;
      prev_h = h;
    }
    return orders;
  };
  nlohmann::json jorders;
  for (IntegratorKind k : kinds) {
    std::vector<std::pair<double, int>> pts;
    for (double dt : dts) pts.push_back({dt, k == IntegratorKind::Xpbd ? sim::IntegratorParams{}.substeps : 1});
    const std::vector<double> o = spring_rows(k, pts);
    jorders[std::string(sim::integrator_name(k)) + "_dt"] = o;
  }
  {
    std::vector<std::pair<double, int>> pts;
    for (int s : {1, 2, 4, 8, 16}) pts.push_back({1e-3, s});
    if (opt.quick) pts.resize(3);
    jorders["xpbd_substeps"] = spring_rows(IntegratorKind::Xpbd, pts);
  }
  j["spring"] = {{"rows", jspring}, {"orders", jorders}};

  // Analytic: hanging chain.
  const double Tc = opt.quick ? 10.0 : 30.0;
  md << "\n### Hanging chain at static equilibrium\n\n";
  md << "20 free particles of 62.5 mg below a pinned one, k = 10 N/m, rest 5 mm, link damping 0.02 N s/m, "
        "gravity, settled for " << bench::fmt("%g", Tc) << " s (from rest at rest spacing); exact extension of spring i (from the top): (21 - i) m g / k. Symplectic and "
        "implicit Euler have the exact equilibrium as their fixed point (what remains is settling and rounding); "
        "XPBD with one Gauss-Seidel sweep per substep has an O(h^2 k / m) bias.\n\n";
  md << "| integrator | dt (ms) | substeps | worst relative extension error | bottom particle error (mm) | "
        "largest speed at the end (m/s) | order in h |\n|---|---|---|---|---|---|---|\n";
  nlohmann::json jchain = nlohmann::json::array();
  
  for (IntegratorKind k : {IntegratorKind::SymplecticEuler, IntegratorKind::ImplicitEuler}) {
    const ChainErr e = chain_error(k, 1e-3, 1, Tc);
    md << "| " << short_name(k) << " | 1 | - | " << bench::fmt("%.3e | %.3e | %.2e", e.worst_rel, e.sag_err_mm, e.vmax)
       << " | - |\n";
    jchain.push_back({{"integrator", sim::integrator_name(k)}, {"dt_s", 1e-3}, {"worst_rel", e.worst_rel},
                      {"sag_error_mm", e.sag_err_mm}, {"vmax", e.vmax}});
  }
  {
    double prev = 0;
    std::vector<double> o;
    std::vector<int> subs = {5, 10, 20, 40};
    if (opt.quick) subs = {5, 10};
    for (size_t i = 0; i < subs.size(); ++i) {
      const ChainErr e = chain_error(IntegratorKind::Xpbd, 1e-3, subs[i], Tc);
      const double p = i > 0 ? order(prev, e.worst_rel, 2.0) : NAN;
      if (i > 0) o.push_back(p);
      md << "| XPBD | 1 | " << subs[i] << " | " << bench::fmt("%.3e | %.3e | %.2e", e.worst_rel, e.sag_err_mm, e.vmax)
         << " | " << (i > 0 ? bench::fmt("%.2f", p) : std::string("-")) << " |\n";
      jchain.push_back({{"integrator", "xpbd"}, {"dt_s", 1e-3}, {"substeps", subs[i]}, {"worst_rel", e.worst_rel},
                        {"sag_error_mm", e.sag_err_mm}, {"vmax", e.vmax}});
      prev = e.worst_rel;
    }
    jorders["xpbd_chain_bias_substeps"] = o;
  }
  j["chain"] = jchain;
  j["spring"]["orders"] = jorders;
  // Default scene: time per World::step (the 4x real-time target: < 250 us at dt = 1 ms).
  {
    md << "\n### Default scene: time per step\n\n";
    const int blocks = opt.quick ? 3 : 15, steps = opt.quick ? 50 : 200;
    md << "sessions/side_to_side.json (two 20 x 20 limbs on the table, tools idle, settling), World::step, 200 "
          "warm-up steps, then the best of "
       << blocks << " blocks of " << steps
       << " steps, one thread (STAPLESIM_THREADS overrides), as thread CPU time (what the step costs when it has the core; robust to time slicing by the "
          "other jobs on this machine) and as wall time. Same measurement as `staplesim bench step` (wall clock, "
          "best of 3 x 1000), which on a loaded machine reads higher.\n\n";
    md << "| integrator | CPU us/step | x real time (CPU) | wall us/step | x real time (wall) |\n|---|---|---|---|---|\n";
    nlohmann::json jst = nlohmann::json::array();
    const sim::Scene base = bench::default_scene();
    struct K {
      IntegratorKind kind;
      int substeps;
    };
    for (const K& k : {K{IntegratorKind::SymplecticEuler, 0}, K{IntegratorKind::ImplicitEuler, 0},
                       K{IntegratorKind::Xpbd, sim::IntegratorParams{}.substeps}, K{IntegratorKind::Xpbd, 10}}) {
      sim::Scene sc = base;
      sc.integrator.kind = k.kind;
      sc.integrator.threads = 1;  // thread CPU time would count only the caller's share of a two-thread step
      if (k.substeps > 0) sc.integrator.substeps = k.substeps;
      sim::World w(std::make_shared<const sim::Scene>(sc));
      bench::step_n(w, 200);
      double cpu = 1e30, wall = 1e30;
      for (int b = 0; b < blocks; ++b) {
        const double c0 = bench::thread_seconds(), w0 = bench::wall_seconds();
        bench::step_n(w, steps);
        cpu = std::min(cpu, (bench::thread_seconds() - c0) * 1e6 / steps);
        wall = std::min(wall, (bench::wall_seconds() - w0) * 1e6 / steps);
      }
      const std::string name = k.kind == IntegratorKind::Xpbd
                                   ? bench::fmt("XPBD, %d substeps%s", k.substeps,
                                                k.substeps == sim::IntegratorParams{}.substeps ? " (default)" : "")
                                   : std::string(short_name(k.kind));
      md << bench::fmt("| %s | %.1f | %.1f | %.1f | %.1f |\n", name.c_str(), cpu, base.dt * 1e6 / cpu, wall,
                       base.dt * 1e6 / wall);
      jst.push_back({{"integrator", sim::integrator_name(k.kind)}, {"substeps", k.substeps}, {"cpu_us", cpu},
                     {"wall_us", wall}});
    }
    j["default_scene_step"] = jst;
  }
  const double secs = bench::wall_seconds() - t_start;
  md << "\nSuite wall time " << bench::fmt("%.0f", secs) << " s.\n";
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "accuracy: error against run time", md.str());
  return 0;
}

bench::BenchRegistrar reg({"accuracy",
                           "position error vs run time per integrator and cost parameter (pull scenario, "
                           "damped spring, hanging chain); work-precision SVG",
                           run});

}  // namespace
