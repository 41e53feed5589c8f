// staplesim bench stability: stiffness-to-mass ratio against dt per integrator (finite or not, energy
// growth, largest strain), the theoretical explicit limit (power iteration on M^-1 K of the actual
// network, and the Gershgorin bound) next to the measured one, the default scene's safety margin, and
// extreme cases through World::step (and a recorded session) each with its verdict.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <sstream>
#include <unistd.h>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "record/recorder.hpp"
#include "record/session_reader.hpp"
#include "sim/forces.hpp"
#include "sim/serialize.hpp"
#include "sim/state_editor.hpp"
#include "sim/tool_geometry.hpp"

namespace {

using sim::IntegratorKind;
using sim::Vec3;

const IntegratorKind kKinds[3] = {IntegratorKind::SymplecticEuler, IntegratorKind::ImplicitEuler,
                                  IntegratorKind::Xpbd};
constexpr double kDefaultKm = 10.0 / 62.5e-6;  // default stretch stiffness / particle mass, s^-2

const char* short_name(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::SymplecticEuler: return "symplectic";
    case IntegratorKind::ImplicitEuler: return "implicit";
    case IntegratorKind::Xpbd: return "XPBD";
  }
  return "?";
}

// Default limb A alone, hanging (no table), stiffness (stretch and bend) scaled so that the stretch
// stiffness / particle mass is `km`; damping unchanged.
sim::Scene stiff_limb(double km) {
  sim::Scene sc = bench::single_limb(bench::default_scene(), false);
  const double s = km / kDefaultKm;
  for (auto& l : sc.limbs) {
    l.stretch.stiffness *= s;
    l.bend.stiffness *= s;
  }
  return sc;
}

double energy_scale(const sim::Scene& sc, const sim::State& s) {
  double m = 0;
  for (double v : s.mass) m += v;
  const sim::LimbSpec& l = sc.limbs[0];
  (void)l;
  double xmin = INFINITY, xmax = -INFINITY;
  for (const Vec3& x : s.x) xmin = std::min(xmin, x.x), xmax = std::max(xmax, x.x);
  return m * 9.81 * (xmax - xmin);  // total weight times the limb length
}

struct SweepRun {
  bool stable = true;
  int64_t stop_step = -1;
  std::string reason;
  double energy_growth = 0;  // max(0, max_t E(t) - E(0)) / (m g L)
  double max_strain = 0;
  int64_t steps = 0;
};

// World::step without input for `steps` steps (or until the detector stops it).
SweepRun run_world(const sim::Scene& scene, int64_t steps, bool track_energy = true) {
  sim::World w(std::make_shared<const sim::Scene>(scene));
  const double e0 = bench::total_energy(w.scene(), w.state()), es = energy_scale(w.scene(), w.state());
  SweepRun r;
  bench::step_n(w, steps, [&](const sim::World& w, const sim::InputFrame&, const sim::StepResult& st) {
    const int64_t i = w.step_count() - 1;
    r.steps = i + 1;
    if (!st.stable) {
      r.stable = false;
      r.stop_step = i;
      r.reason = st.stability.reason;
      return;  // run_steps ends at an unstable step
    }
    if (track_energy) {
      r.energy_growth = std::max(r.energy_growth, (bench::total_energy(w.scene(), w.state()) - e0) / es);
      r.max_strain = std::max(r.max_strain, bench::max_strain(w.state()));
    }
  });
  return r;
}

// Symplectic Euler: is the hanging limb stable at dt for `steps` steps (detector)?
bool explicit_stable(const sim::Scene& base, double dt, int64_t steps) {
  const sim::Scene sc = bench::with_integrator(base, IntegratorKind::SymplecticEuler, dt);
  return run_world(sc, steps, false).stable;
}

// ---- Extreme cases ------------------------------------------------------------------------------

struct CaseOutcome {
  bool stopped = false;
  int64_t stop_step = -1;
  std::string reason;
  bool finite_end = true;       // the world's state after the last step taken
  double max_strain = 0;        // over the run (finite steps)
  double max_speed = 0;         // m/s
  double end_strain = 0, end_speed = 0;
  double extra = 0;             // case-specific number
  std::string note;
  // The recorded session (default integrator only).
  bool recorded = false;
  std::string session_status;
  int64_t session_steps = 0;
  int checkpoints = 0;
  bool checkpoints_finite = true;
};

sim::HapticSample sample(const std::string& tool, double dt, int64_t k, Vec3 pos_m, double jaw) {
  sim::HapticSample h;
  h.device_time_us = sim::step_end_time_us(dt, k);
  h.tool = tool;
  h.position_mm = pos_m * 1e3;
  h.jaw = jaw;
  return h;
}

bool state_finite(const sim::State& s) {
  for (size_t i = 0; i < s.x.size(); ++i)
    if (!sim::finite(s.x[i]) || !sim::finite(s.v[i])) return false;
  return true;
}

double max_speed(const sim::State& s) {
  double v = 0;
  for (const Vec3& u : s.v) v = std::max(v, sim::norm(u));
  return v;
}

// Inverted quads of limb 0: outward normal (p1 - p0) x (p3 - p0) pointing towards its layer's centre.
int inverted_quads(const sim::World& w, int rows) {
  const sim::State& s = w.state();
  const sim::LimbLayout& lay = w.limbs()[0];
  int n = 0;
  for (int i = 0; i + 1 < lay.layers && i < rows; ++i) {
    Vec3 c;
    for (int j = 0; j < lay.per_layer; ++j) c += s.x[lay.particle(i, j)];
    c = c / lay.per_layer;
    for (int j = 0; j < lay.per_layer; ++j) {
      const sim::Quad& q = s.quads[lay.quad(i, j)];
      if (!q.alive()) continue;
      const Vec3 nrm = sim::quad_normal(s, q);
      const Vec3 mid = (s.x[q.p[0]] + s.x[q.p[1]] + s.x[q.p[2]] + s.x[q.p[3]]) * 0.25;
      if (sim::dot(nrm, mid - c) < 0) ++n;
    }
  }
  return n;
}

// A case: sets up the world (state edits) and gives the frame of each step; returns false to end.
struct Case {
  std::string name, what;
  bool no_workspace = false;
  std::function<void(sim::World&)> setup;
  // (world, step k, frame) -> continue?
  std::function<bool(sim::World&, int64_t, sim::InputFrame&)> frame;
  std::function<double(const sim::World&)> extra;  // reported number
  std::string extra_name;
};

// A case's frames as the input source of sim::run_steps (frames look at the world as it is).
class CaseInput : public sim::InputSource {
 public:
  CaseInput(const Case& c, sim::World& w) : c_(c), w_(w) {}
  bool next(int64_t k, sim::InputFrame& out) override { return c_.frame(w_, k, out); }
  int64_t end_time_us() const override { return -1; }

 private:
  const Case& c_;
  sim::World& w_;
};

CaseOutcome run_case(const Case& c, IntegratorKind kind, const std::string& session_path) {
  sim::Scene sc = bench::default_scene();
  sc.integrator.kind = kind;
  if (c.no_workspace) sc.workspace.present = false;
  auto scp = std::make_shared<const sim::Scene>(sc);
  sim::World w(scp);
  if (c.setup) c.setup(w);
  std::unique_ptr<record::Recorder> rec;
  CaseOutcome o;
  if (!session_path.empty()) {
    record::RecorderOptions ro;
    ro.writer.overwrite = true;
    ro.writer.vacuum_on_finish = false;
    ro.checkpoint_interval = 100;
    rec = std::make_unique<record::Recorder>(session_path, w, ro);
  }
  CaseInput in(c, w);
  bench::CallbackObserver obs([&](const sim::World& w, const sim::InputFrame& f, const sim::StepResult& r) {
    if (rec) rec->on_step(w, f, r, {});
    if (!r.stable) {
      o.stopped = true;
      o.stop_step = w.step_count() - 1;
      o.reason = r.stability.reason;
      return;  // run_steps ends at an unstable step
    }
    o.max_strain = std::max(o.max_strain, bench::max_strain(w.state()));
    o.max_speed = std::max(o.max_speed, max_speed(w.state()));
  });
  sim::run_steps(w, &in, {&obs}, {});
  o.finite_end = state_finite(w.state());
  if (!o.stopped) {
    o.end_strain = bench::max_strain(w.state());
    o.end_speed = max_speed(w.state());
  }
  if (c.extra) o.extra = c.extra(w);
  if (rec) {
    rec->finish(w, o.stopped ? "failed:instability at step " + std::to_string(o.stop_step) : "completed");
    rec.reset();
    record::SessionReader rd(session_path);
    o.recorded = true;
    o.session_status = rd.status();
    o.session_steps = rd.steps_recorded();
    for (const record::CheckpointInfo& ci : rd.checkpoints()) {
      ++o.checkpoints;
      const sim::State st = sim::deserialize_state(rd.load_checkpoint(ci.step));
      o.checkpoints_finite = o.checkpoints_finite && state_finite(st);
    }
  }
  return o;
}

// Forceps hinge 10 mm before the highest particle of limb A's layer 0, pointing along +x.
Vec3 grasp_hinge(const sim::World& w) {
  const sim::LimbLayout& lay = w.limbs()[0];
  uint32_t best = lay.particle(0, 0);
  for (int j = 0; j < lay.per_layer; ++j)
    if (w.state().x[lay.particle(0, j)].z > w.state().x[best].z) best = lay.particle(0, j);
  return w.state().x[best] - Vec3{0.010, 0, 0};
}

std::vector<Case> cases(bool quick) {
  std::vector<Case> v;
  const double dt = 1e-3;
  const int64_t settle = quick ? 500 : 2000;
  for (bool snap : {false, true}) {  // 1. stretch to 10x rest length
    // hinge, step at which the target was reached (-1 before)
    auto st = std::make_shared<std::pair<Vec3, int64_t>>();
    Case c;
    c.name = snap ? "stretch to 10x, released at full stretch" : "stretch to 10x rest length";
    c.what = std::string("forceps grasps the top of limb A's open end and pulls it away (-x, slightly up) at 0.4 m/s, "
                         "no workspace limit, until some link is 10x its rest length; holds 0.1 s, then ") +
             (snap ? "releases it there (the 10x links snap back), settles"
                   : "carries it back to the start at 0.4 m/s, releases, settles");
    c.no_workspace = true;
    c.setup = [st](sim::World& w) { *st = {grasp_hinge(w), -1}; };
    c.frame = [st, dt, settle, snap](sim::World& w, int64_t k, sim::InputFrame& f) {
      const Vec3 dir = normalized(Vec3{-1, 0, 0.3});
      double ratio = 0;
      for (const sim::Link& l : w.state().links)
        if (l.alive && l.rest > 0) ratio = std::max(ratio, norm(w.state().x[l.b] - w.state().x[l.a]) / l.rest);
      if (st->second < 0 && (ratio >= 10 || k * dt * 0.4 >= 1.5)) st->second = k;
      const int64_t r = st->second;
      double travel;  // steps of motion away from the start
      int64_t release;
      if (r < 0) travel = static_cast<double>(k), release = -1;
      else if (snap) travel = static_cast<double>(r), release = r + 100;
      else {
        travel = static_cast<double>(std::max<int64_t>(0, r - std::max<int64_t>(0, k - r - 100)));
        release = r + 100 + r;
      }
      if (release >= 0 && k > release + settle) return false;
      const Vec3 p = st->first + dir * (0.4 * dt * travel);
      f.samples.push_back(sample("forceps", dt, k, p, release >= 0 && k > release ? 1.0 : 0.0));
      return true;
    };
    c.extra = [st](const sim::World&) { return static_cast<double>(st->second); };
    c.extra_name = "step at which a link reached 10x";
    v.push_back(c);
  }
  {  // 2. links compressed toward zero length
    Case c;
    c.name = "links compressed to 0.1% of rest length";
    c.what = "limb A squashed along its axis onto its pinned layer (every cross-layer link at 1e-3 of its rest "
             "length; in-layer links unchanged), released";
    c.setup = [](sim::World& w) {
      const sim::LimbLayout& lay = w.limbs()[0];
      sim::State& s = sim::testing::edit_state(w);
      const double x_pin = s.x[lay.particle(lay.layers - 1, 0)].x;
      for (uint32_t p = 0; p < lay.particle_count(); ++p) {
        Vec3& x = s.x[lay.first_particle + p];
        x.x = x_pin + (x.x - x_pin) * 1e-3;
      }
    };
    c.frame = [settle](sim::World&, int64_t k, sim::InputFrame&) { return k < settle + 1000; };
    c.extra = [](const sim::World& w) {  // length of limb A at the end / at rest
      const sim::LimbLayout& lay = w.limbs()[0];
      const sim::State& s = w.state();
      return std::fabs(s.x[lay.particle(lay.layers - 1, 0)].x - s.x[lay.particle(0, 0)].x) /
             (lay.layer_spacing * (lay.layers - 1));
    };
    c.extra_name = "limb length / rest length at the end";
    v.push_back(c);
  }
  {  // 3. fork through the wall at speed
    Case c;
    c.name = "fork driven through the wall at 4 m/s";
    c.what = "anvil fork (60 x 6 x 4 mm) along limb A's axis, moved down at 4 m/s from 60 mm through the top wall "
             "and the lumen to 3 mm above the table, held 0.1 s, pulled back up at 4 m/s, settles";
    c.frame = [dt, settle](sim::World& w, int64_t k, sim::InputFrame& f) {
      const double y = w.limbs()[0].origin.y;
      const double z0 = 0.060, z1 = 0.003, speed = 4.0;
      const int64_t down = static_cast<int64_t>((z0 - z1) / (speed * dt));
      double z;
      if (k <= down) z = z0 - speed * dt * static_cast<double>(k);
      else if (k <= down + 100) z = z1;
      else z = std::min(z0, z1 + speed * dt * static_cast<double>(k - down - 100));
      if (k > 2 * down + 100 + settle) return false;
      f.samples.push_back(sample("anvil", dt, k, {0.010, y, z}, 1.0));
      return true;
    };
    v.push_back(c);
  }
  {  // 4. inverted quads (the "what" gets the counts at the start and on an unmodified run in run())
    Case c;
    c.name = "inverted quads";
    c.what = "layers 0-4 of limb A mirrored across the plane through the axis and particle j = 0 (particle j takes "
             "the place of C - j): their quads point inwards; released";
    c.setup = [](sim::World& w) {
      const sim::LimbLayout& lay = w.limbs()[0];
      sim::State& s = sim::testing::edit_state(w);
      const std::vector<Vec3> x0 = s.x;
      for (int i = 0; i < 5; ++i)
        for (int j = 0; j < lay.per_layer; ++j) s.x[lay.particle(i, j)] = x0[lay.particle(i, lay.per_layer - j)];
    };
    c.frame = [settle](sim::World&, int64_t k, sim::InputFrame&) { return k < settle + 1000; };
    c.extra = [](const sim::World& w) { return static_cast<double>(inverted_quads(w, 5)); };
    c.extra_name = "inverted quads in rows 0-4 at the end";
    v.push_back(c);
  }
  for (double factor : {1e-6, 1e3}) {  // 5. extreme masses
    Case c;
    c.name = bench::fmt("masses x %g on one layer", factor);
    c.what = bench::fmt("the 20 particles of layer 10 of limb A get %g x the default mass (%.3g kg each); released",
                        factor, 62.5e-6 * factor);
    c.setup = [factor](sim::World& w) {
      const sim::LimbLayout& lay = w.limbs()[0];
      sim::State& s = sim::testing::edit_state(w);
      for (int j = 0; j < lay.per_layer; ++j) {
        const uint32_t p = lay.particle(10, j);
        s.mass[p] *= factor;
        s.inv_mass[p] = 1.0 / s.mass[p];
      }
    };
    c.frame = [settle](sim::World&, int64_t k, sim::InputFrame&) { return k < settle + 1000; };
    v.push_back(c);
  }
  for (bool workspace : {true, false}) {  // 6. teleport
    Case c;
    c.name = workspace ? "tool teleports 1 m (workspace on)" : "tool teleports 1 m (no workspace)";
    c.what = "forceps grasps the top of limb A's open end, holds 0.1 s, then one sample 1 m away (-x); holds 0.5 s, "
             "releases, settles" +
             std::string(workspace ? " (the scene's device workspace is 500 mm wide)" : " (workspace check off)");
    c.no_workspace = !workspace;
    auto hinge = std::make_shared<Vec3>();
    c.setup = [hinge](sim::World& w) { *hinge = grasp_hinge(w); };
    c.frame = [hinge, dt, settle](sim::World&, int64_t k, sim::InputFrame& f) {
      if (k > 700 + settle) return false;
      const Vec3 p = k < 100 ? *hinge : *hinge + Vec3{-1.0, 0, 0};
      f.samples.push_back(sample("forceps", dt, k, p, k < 600 ? 0.0 : 1.0));
      return true;
    };
    c.extra = [](const sim::World& w) { return w.state().tools[0].position.x * 1e3; };
    c.extra_name = "forceps x at the end (mm)";
    v.push_back(c);
  }
  return v;
}

std::string verdict(const CaseOutcome& o) {
  if (o.stopped)
    return "stopped by the detector at step " + std::to_string(o.stop_step) + " (" + o.reason + ")" +
           (o.finite_end ? "" : ", last state non-finite (not checkpointed)");
  if (!o.finite_end) return "**NON-FINITE without detection**";
  return o.end_speed < 0.01 ? "stable, settles" : bench::fmt("stable, still moving (%.3g m/s)", o.end_speed);
}

// ---- Suite --------------------------------------------------------------------------------------

int run(const bench::Options& opt, nlohmann::json& j) {
  const double t_start = bench::wall_seconds();
  std::ostringstream md;
  md << "Command: `staplesim bench stability" << (opt.quick ? " --quick" : "") << "`  \n" << bench::machine_line(j)
     << "\n\n";

  // ---- Theory vs measured explicit limit, per stiffness-to-mass ratio.
  const std::vector<double> kms = opt.quick ? std::vector<double>{kDefaultKm, 1e7}
                                            : std::vector<double>{1.6e4, kDefaultKm, 1e6, 1e7, 1e8};
  const int power_its = opt.quick ? 500 : 3000, lanczos = opt.quick ? 80 : 200;
  const int bisect = opt.quick ? 6 : 12;
  const int64_t bisect_steps = opt.quick ? 1000 : 3000;
  md << "### Explicit stability limit: theory and measurement\n\n";
  md << "Network: default limb A alone (20 x 20, K = 2, 62.5 mg particles), hanging from its pinned layer (no "
        "table), released from rest under gravity; stretch and bend stiffness scaled together so that "
        "k_stretch / m is the value in the first column (default 1.6e5 s^-2), link damping unchanged "
        "(0.01 / 0.002 N s/m: at rest D = beta K with beta = c / k). omega_max^2 = largest eigenvalue of M^-1 K of "
        "the actual network (free particles), computed three ways: power iteration on M^-1/2 K M^-1/2 ("
     << power_its << " iterations, Rayleigh quotient; it creeps up slowly because the top eigenvalues of a regular "
                     "grid are clustered), Lanczos with full reorthogonalisation ("
     << lanczos << " Krylov steps from the same start vector; residual of its Ritz vector listed) and, as an upper "
                   "bound, block Gershgorin max_i 2 sum_links k / m_i. Symplectic Euler limit for a mode omega with "
                   "damping ratio beta (D = beta K on that mode): sqrt(beta^2 + 4 / omega^2) - beta (undamped: "
                   "2 / omega), from the Jury conditions of v' = v + dt (-omega^2 x - beta omega^2 v), x' = x + dt v'; "
                   "beta_eff = y^T D y / y^T K y of the top Ritz vector y. *rest*: at the rest shape; *trajectory*: "
                   "the smallest limit over states every 50 steps of a stable run (symplectic Euler at 0.5 x the "
                   "measured limit, the same "
     << bisect_steps << " steps) - the released limb sags, stretched links gain transverse stiffness "
                        "k (1 - L0 / l) and lose their Rayleigh damping across the link. Measured: bisection on dt ("
     << bisect << " halvings of a log interval) of the largest dt at which symplectic Euler runs " << bisect_steps
     << " steps without the instability detector firing.\n\n";
  md << "| k/m (s^-2) | omega_max power (rad/s) | omega_max Lanczos (rad/s) [residual] | Gershgorin omega (rad/s) "
        "| 2/omega rest (ms) | damped limit rest (ms) | Gershgorin limit (ms) | damped limit trajectory (ms) "
        "| measured limit (ms) | measured / trajectory theory |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json jlim = nlohmann::json::array();
  double default_damped_limit = 0, default_undamped = 0, default_measured = 0, default_traj = 0;
  for (double km : kms) {
    const sim::Scene sc = stiff_limb(km);
    sim::World w(std::make_shared<const sim::Scene>(sc));
    const bench::OmegaMax om = bench::omega_max_sq(w.state(), power_its, lanczos);
    const double omega = std::sqrt(om.lanczos), omega_p = std::sqrt(om.power), omega_g = std::sqrt(om.gershgorin);
    const double undamped = 2 / omega, damped = bench::explicit_limit(omega, om.beta_eff), gersh = 2 / omega_g;
    double lo = 0.5 * std::min(damped, gersh), hi = 2.0 * undamped;
    while (!explicit_stable(sc, lo, bisect_steps) && lo > 1e-9) lo *= 0.5;
    while (explicit_stable(sc, hi, bisect_steps) && hi < 1) hi *= 2;
    for (int b = 0; b < bisect; ++b) {
      const double mid = std::sqrt(lo * hi);
      (explicit_stable(sc, mid, bisect_steps) ? lo : hi) = mid;
    }
    const double measured = lo;
    // Along a stable trajectory.
    double traj = damped, traj_omega = omega, traj_beta = om.beta_eff;
    {
      sim::World wt(std::make_shared<const sim::Scene>(
          bench::with_integrator(sc, IntegratorKind::SymplecticEuler, 0.5 * measured)));
      bench::step_n(wt, bisect_steps, [&](const sim::World& w, const sim::InputFrame&, const sim::StepResult& r) {
        if (!r.stable || w.step_count() % 50 != 0) return;
        const bench::OmegaMax ot = bench::omega_max_sq(w.state(), 0, lanczos);
        const double lim = bench::explicit_limit(std::sqrt(ot.lanczos), ot.beta_eff);
        if (lim < traj) traj = lim, traj_omega = std::sqrt(ot.lanczos), traj_beta = ot.beta_eff;
      });
    }
    md << bench::fmt("| %.3g | %.1f | %.1f [%.0e] | %.1f | %.4g | %.4g | %.4g | %.4g | %.4g | %.3f |\n", km, omega_p,
                     omega, om.lanczos_residual, omega_g, undamped * 1e3, damped * 1e3, gersh * 1e3, traj * 1e3,
                     measured * 1e3, measured / traj);
    jlim.push_back({{"k_over_m", km}, {"omega_power", omega_p}, {"power_rel_change", om.power_rel_change},
                    {"omega_lanczos", omega}, {"lanczos_residual", om.lanczos_residual},
                    {"omega_gershgorin", omega_g}, {"beta_eff_rest_s", om.beta_eff}, {"limit_undamped_s", undamped},
                    {"limit_damped_s", damped}, {"limit_gershgorin_s", gersh}, {"limit_trajectory_s", traj},
                    {"trajectory_omega", traj_omega}, {"trajectory_beta_eff_s", traj_beta},
                    {"limit_measured_s", measured}, {"measured_bracket_hi_s", hi}});
    std::fprintf(stderr,
                 "  k/m %.3g: omega power %.1f lanczos %.1f (G %.1f), limits undamped %.4g damped %.4g trajectory "
                 "%.4g measured %.4g ms\n",
                 km, omega_p, omega, omega_g, undamped * 1e3, damped * 1e3, traj * 1e3, measured * 1e3);
    if (km == kDefaultKm) {
      default_damped_limit = damped;
      default_undamped = undamped;
      default_measured = measured;
      default_traj = traj;
    }
  }
  j["explicit_limits"] = jlim;

  // ---- Default scene margin.
  {
    sim::World w(std::make_shared<const sim::Scene>(bench::default_scene()));
    sim::State s = w.state();
    const bench::OmegaMax om0 = bench::omega_max_sq(s, power_its, lanczos);
    // With a forceps grasp on three particles of limb A (the default grasp stiffness).
    const sim::ToolSpec& fc = w.scene().tools[0];
    for (int jj : {14, 15, 16}) {
      sim::AnchorSpring a;
      a.particle = w.limbs()[0].particle(0, jj);
      a.stiffness = fc.grasp_stiffness;
      a.damping = fc.grasp_damping;
      s.anchors.push_back(a);
    }
    const bench::OmegaMax om1 = bench::omega_max_sq(s, power_its, lanczos);
    const double dt = w.scene().dt;
    const double l0 = bench::explicit_limit(std::sqrt(om0.lanczos), om0.beta_eff);
    const double l1 = bench::explicit_limit(std::sqrt(om1.lanczos), om1.beta_eff);
    md << "\n### Safety margin of the default scene\n\n";
    md << "Default scene (two limbs, table, dt = " << dt * 1e3 << " ms, default integrator "
       << sim::integrator_name(w.scene().integrator.kind)
       << "). Implicit Euler is unconditionally stable for the linearised system (backward Euler on a linear "
          "spring multiplies the energy by 1 / (1 + omega^2 dt^2) per step; compressed links use a clamped, "
          "positive semi-definite Hessian, so the system matrix stays SPD): no dt limit from stability - but the "
          "one Newton step is not the nonlinear backward Euler, and at large omega dt on a moving network it "
          "can gain energy (see the sweep below); what limits it at dt = 1 ms is accuracy (accuracy section). "
          "XPBD's projection is stable for any compliance. Explicit (symplectic Euler) margin at dt = 1 ms for "
          "the default material:\n\n";
    md << bench::fmt("- network at rest: omega_max = %.1f rad/s (Lanczos; power iteration %.1f, Gershgorin bound "
                     "%.1f rad/s): undamped limit 2/omega = %.3f ms, with the links' Rayleigh damping (beta = %.2g s) "
                     "%.3f ms -> margin %.2fx over dt = 1 ms (Gershgorin bound, undamped: %.3f ms, %.2fx)\n",
                     std::sqrt(om0.lanczos), std::sqrt(om0.power), std::sqrt(om0.gershgorin),
                     2e3 / std::sqrt(om0.lanczos), om0.beta_eff, l0 * 1e3, l0 / dt, 2e3 / std::sqrt(om0.gershgorin),
                     2 / std::sqrt(om0.gershgorin) / dt);
    md << bench::fmt("- with a forceps grasp (3 anchors of %.0f N/m on limb A): omega_max = %.1f rad/s, damped limit "
                     "%.3f ms -> margin %.2fx\n",
                     fc.grasp_stiffness, std::sqrt(om1.lanczos), l1 * 1e3, l1 / dt);
    md << bench::fmt("- hanging limb A released under gravity (above): theory along the trajectory %.3f ms, measured "
                     "%.3f ms -> margin %.2fx\n\n",
                     default_traj * 1e3, default_measured * 1e3, default_measured / dt);
    j["default_margin"] = {{"dt_s", dt},
                           {"omega_max", std::sqrt(om0.lanczos)},
                           {"omega_power", std::sqrt(om0.power)},
                           {"omega_gershgorin", std::sqrt(om0.gershgorin)},
                           {"explicit_limit_undamped_s", 2 / std::sqrt(om0.lanczos)},
                           {"explicit_limit_damped_s", l0},
                           {"explicit_margin", l0 / dt},
                           {"explicit_limit_with_grasp_s", l1},
                           {"explicit_margin_with_grasp", l1 / dt},
                           {"hanging_limb_limit_damped_rest_s", default_damped_limit},
                           {"hanging_limb_limit_undamped_rest_s", default_undamped},
                           {"hanging_limb_limit_trajectory_s", default_traj},
                           {"hanging_limb_limit_measured_s", default_measured}};
  }

  // ---- Sweep k/m x dt x integrator.
  const std::vector<double> dts =
      opt.quick ? std::vector<double>{1e-3, 1.0 / 60} : std::vector<double>{1e-4, 2.5e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1.0 / 60};
  const double T = opt.quick ? 0.1 : 0.5;
  md << "### Stiffness-to-mass ratio against dt\n\n";
  md << "Same hanging limb, World::step (detector on: non-finite, speed > 20 m/s, stretch > 20x), "
     << T << " s simulated (at least 60 steps). Cell: `ok` or `STOP@step` (the detector stopped it), energy growth "
        "max(0, max_t E(t) - E(0)) / (m g L) (E = kinetic + elastic + gravitational; the system is passive, so any "
        "growth is the integrator's), largest strain |l / L0 - 1| over the run. XPBD: the default "
     << sim::IntegratorParams{}.substeps << " substeps x 1 iteration; implicit: CG tolerance 1e-6, at most 100 "
                                           "iterations.\n\n";
  nlohmann::json jsw = nlohmann::json::array();
  for (IntegratorKind kind : kKinds) {
    md << "**" << short_name(kind) << "**\n\n| k/m (s^-2) |";
    for (double dt : dts) md << bench::fmt(" dt %.3g ms |", dt * 1e3);
    md << "\n|---|";
    for (size_t i = 0; i < dts.size(); ++i) md << "---|";
    md << "\n";
    for (double km : kms) {
      md << bench::fmt("| %.3g |", km);
      for (double dt : dts) {
        const sim::Scene sc = bench::with_integrator(stiff_limb(km), kind, dt);
        const int64_t steps = std::max<int64_t>(60, std::llround(T / dt));
        const SweepRun r = run_world(sc, steps);
        md << " " << (r.stable ? std::string("ok") : "STOP@" + std::to_string(r.stop_step))
           << bench::fmt(", E+ %.2g, strain %.2g |", r.energy_growth, r.max_strain);
        jsw.push_back({{"integrator", sim::integrator_name(kind)}, {"k_over_m", km}, {"dt_s", dt}, {"stable", r.stable},
                       {"stop_step", r.stop_step}, {"reason", r.reason}, {"energy_growth", r.energy_growth},
                       {"max_strain", r.max_strain}, {"steps", r.steps}});
        std::fprintf(stderr, "  %-10s k/m %.3g dt %.4g ms: %s E+ %.3g strain %.3g\n", short_name(kind), km, dt * 1e3,
                     r.stable ? "ok  " : "STOP", r.energy_growth, r.max_strain);
      }
      md << "\n";
    }
    md << "\n";
  }
  j["sweep"] = jsw;

  // ---- Extreme cases.
  md << "### Extreme cases\n\n";
  md << "Default scene (two limbs on the table, dt = 1 ms), through World::step with scripted tool samples "
        "(apply_input, tools, integrator, contacts, detector). Every run is also recorded as a session "
        "(record::Recorder, checkpoint every 100 steps) and read back: its status, and whether every stored "
        "checkpoint is finite.\n\n";
  const std::string dir = (std::filesystem::temp_directory_path() / ("staplesim-stability-" + std::to_string(getpid()))).string();
  std::filesystem::create_directories(dir);
  nlohmann::json jcases = nlohmann::json::array();
  int idx = 0;
  for (const Case& c : cases(opt.quick)) {
    md << "**" << c.name << "**: " << c.what << ".";
    if (c.name == "inverted quads") {  // what the count says on a modified and an unmodified limb
      sim::World w0(std::make_shared<const sim::Scene>(bench::default_scene()));
      const int at_rest = inverted_quads(w0, 5);
      c.setup(w0);
      const int at_start = inverted_quads(w0, 5);
      sim::World w1(std::make_shared<const sim::Scene>(bench::default_scene()));
      bench::step_n(w1, opt.quick ? 1500 : 3000);
      md << bench::fmt(" Inverted quads in rows 0-4 of limb A (normal towards its layer's centroid; 100 quads): %d at "
                       "rest, %d after the mirroring, %d on an unmodified limb after the same time (the test's own "
                       "floor: a limb flattened on the table has quads whose normal points at the centroid)",
                       at_rest, at_start, inverted_quads(w1, 5));
    }
    md << "\n\n";
    md << "| integrator | verdict | max strain | max speed (m/s) | end strain | " << (c.extra_name.empty() ? "-" : c.extra_name)
       << " | session |\n|---|---|---|---|---|---|---|\n";
    for (IntegratorKind kind : kKinds) {
      const std::string path = dir + "/case" + std::to_string(idx++) + ".db";
      const CaseOutcome o = run_case(c, kind, path);
      std::filesystem::remove(path);
      md << "| " << short_name(kind) << " | " << verdict(o) << " | " << bench::fmt("%.3g | %.3g", o.max_strain, o.max_speed)
         << " | " << (o.stopped ? std::string("-") : bench::fmt("%.3g", o.end_strain)) << " | "
         << (c.extra ? bench::fmt("%.4g", o.extra) : std::string("-")) << " | "
         << bench::fmt("%s, %lld steps, %d checkpoints%s", o.session_status.c_str(),
                       static_cast<long long>(o.session_steps), o.checkpoints,
                       o.checkpoints_finite ? " all finite" : " **NON-FINITE**")
         << " |\n";
      jcases.push_back({{"case", c.name}, {"integrator", sim::integrator_name(kind)}, {"stopped", o.stopped},
                        {"stop_step", o.stop_step}, {"reason", o.reason}, {"finite_end", o.finite_end},
                        {"max_strain", o.max_strain}, {"max_speed", o.max_speed}, {"end_strain", o.end_strain},
                        {"end_speed", o.end_speed}, {"extra", o.extra}, {"extra_name", c.extra_name},
                        {"session_status", o.session_status}, {"session_steps", o.session_steps},
                        {"checkpoints", o.checkpoints}, {"checkpoints_finite", o.checkpoints_finite},
                        {"verdict", verdict(o)}});
      std::fprintf(stderr, "  %-40s %-10s %s\n", c.name.c_str(), short_name(kind), verdict(o).c_str());
    }
    md << "\n";
  }
  std::filesystem::remove_all(dir);
  j["extreme_cases"] = jcases;
  md << "Suite wall time " << bench::fmt("%.0f", bench::wall_seconds() - t_start) << " s.\n";
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "stability: stiff and extreme cases", md.str());
  return 0;
}

bench::BenchRegistrar reg({"stability",
                           "k/m against dt per integrator, theoretical vs measured explicit limit, default margin, "
                           "extreme cases with verdicts",
                           run});

}  // namespace
