// staplesim bench peer: the same hanging limb (same particles, links, masses, stiffness, dt) in Bullet.
// 1. The like-for-like timing (bench/peer_deformable.cpp): Bullet's deformable world, implicit backward
//    Euler with CG, the same model and tolerance as staplesim's default integrator, 20 x 20 and 40 x 40,
//    interleaved at steady state.
// 2. The static sag against Bullet's classic position-based soft body (btSoftBody in a
//    btSoftRigidDynamicsWorld); its times are not a like-for-like comparison (position iterations,
//    another damping) and are labelled so.
// Bullet is used only here (the staplesim target links it when CMake finds it).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/peer_deformable.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"

#if defined(STAPLESIM_HAVE_BULLET)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wpedantic"
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <btBulletDynamicsCommon.h>
#pragma GCC diagnostic pop
#endif

namespace {

using sim::IntegratorKind;
using sim::Vec3;

// Static equilibrium of the hanging limb in staplesim: implicit Euler's fixed point is the exact
// equilibrium for any dt (v = 0 needs f = 0), so a large dt (heavy numerical damping) settles fast.
sim::State staplesim_equilibrium(const sim::Scene& limb, double* vmax_out) {
  const sim::Scene sc = bench::with_integrator(limb, IntegratorKind::ImplicitEuler, 5e-3, 10, 1, 1e-10, 2000);
  sim::World w(std::make_shared<const sim::Scene>(sc));
  bench::step_n(w, 12000);  // 60 s
  double vmax = 0;
  for (const Vec3& v : w.state().v) vmax = std::max(vmax, sim::norm(v));
  *vmax_out = vmax;
  return w.state();
}

struct SagStats {
  double tip_sag_mm = 0;      // vertical drop of layer 0's centroid from its rest position
  double max_disp_mm = 0;     // largest particle displacement from rest
};
SagStats sag(const sim::World& rest, const std::vector<Vec3>& x) {
  const sim::LimbLayout& lay = rest.limbs()[0];
  Vec3 c0, c1;
  for (int j = 0; j < lay.per_layer; ++j) {
    c0 += rest.state().x[lay.particle(0, j)];
    c1 += x[lay.particle(0, j)];
  }
  SagStats s;
  s.tip_sag_mm = (c0.z - c1.z) / lay.per_layer * 1e3;
  for (size_t i = 0; i < x.size(); ++i) s.max_disp_mm = std::max(s.max_disp_mm, sim::norm(x[i] - rest.state().x[i]) * 1e3);
  return s;
}

double rms_diff_mm(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += sim::norm2(a[i] - b[i]);
  return std::sqrt(s / static_cast<double>(a.size())) * 1e3;
}

// us per step of staplesim on the hanging limb (best of blocks, integrator only).
double staplesim_us(const sim::Scene& limb, IntegratorKind kind, int substeps, int steps) {
  const sim::Scene sc = bench::with_integrator(limb, kind, 1e-3, substeps);
  sim::World w(std::make_shared<const sim::Scene>(sc));
  sim::State s = w.state();
  auto integ = sim::make_integrator(sc.integrator);
  for (int i = 0; i < 50; ++i) integ->advance(sc, s, nullptr);
  double best = 1e30;
  for (int b = 0; b < 3; ++b) {
    const double t0 = bench::wall_seconds();
    for (int i = 0; i < steps; ++i) integ->advance(sc, s, nullptr);
    best = std::min(best, (bench::wall_seconds() - t0) * 1e6 / steps);
  }
  return best;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const double t_start = bench::wall_seconds();
  std::ostringstream md;
  md << "Command: `staplesim bench peer" << (opt.quick ? " --quick" : "") << "`  \n" << bench::machine_line(j)
     << "\n\n";
#if !defined(STAPLESIM_HAVE_BULLET)
  md << "Bullet was not found at configure time (find_package(Bullet)): nothing measured.\n";
  std::printf("%s", md.str().c_str());
  j["bullet"] = false;
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "peer: Bullet soft body", md.str());
  (void)opt;
  return 0;
#else
  j["bullet"] = true;
  const sim::Scene limb = bench::single_limb(bench::default_scene(), false);
  const sim::World rest(std::make_shared<const sim::Scene>(limb));
  const sim::State& s0 = rest.state();
  const double dt = 1e-3;
  const int piterations = 1;
  const double kDP = 0.01;

  // ---- Bullet world and body.
  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btSoftRigidDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  const btVector3 g(static_cast<btScalar>(limb.gravity.x), static_cast<btScalar>(limb.gravity.y),
                    static_cast<btScalar>(limb.gravity.z));
  world.setGravity(g);
  btSoftBodyWorldInfo& wi = world.getWorldInfo();
  wi.m_gravity = g;
  wi.m_sparsesdf.Initialize();
  wi.air_density = 0;
  std::vector<btVector3> bx(s0.x.size());
  std::vector<btScalar> bm(s0.x.size());
  for (size_t i = 0; i < s0.x.size(); ++i) {
    bx[i] = btVector3(static_cast<btScalar>(s0.x[i].x), static_cast<btScalar>(s0.x[i].y), static_cast<btScalar>(s0.x[i].z));
    bm[i] = s0.inv_mass[i] > 0 ? static_cast<btScalar>(s0.mass[i]) : 0;  // mass 0 = fixed node
  }
  auto* body = new btSoftBody(&wi, static_cast<int>(bx.size()), bx.data(), bm.data());
  // kLST per link: the fraction of its length error a link removes per position iteration. Matched to
  // the implicit (backward Euler) step of an isolated spring with one end fixed: backward Euler removes
  // s = k dt^2 w / (1 + k dt^2 w) of the predicted error (w = 1/m_a + 1/m_b); n Gauss-Seidel iterations
  // of fraction kLST remove 1 - (1 - kLST)^n. So kLST = 1 - (1 - s)^(1/n).
  struct Mat {
    double k, w, kLST;
    btSoftBody::Material* m;
  };
  std::vector<Mat> mats;
  auto material_for = [&](double k, double w) {
    for (Mat& m : mats)
      if (m.k == k && m.w == w) return m.m;
    const double s = k * dt * dt * w / (1 + k * dt * dt * w);
    const double kLST = 1 - std::pow(1 - s, 1.0 / piterations);
    btSoftBody::Material* mat = body->appendMaterial();
    mat->m_kLST = static_cast<btScalar>(kLST);
    mat->m_kAST = 0;
    mat->m_kVST = 0;
    mats.push_back({k, w, kLST, mat});
    return mat;
  };
  int links = 0;
  for (const sim::Link& l : s0.links) {
    if (!l.alive || s0.inv_mass[l.a] + s0.inv_mass[l.b] == 0) continue;
    body->appendLink(static_cast<int>(l.a), static_cast<int>(l.b), material_for(l.stiffness, s0.inv_mass[l.a] + s0.inv_mass[l.b]));
    ++links;
  }
  body->m_cfg.piterations = piterations;
  body->m_cfg.viterations = 0;
  body->m_cfg.diterations = 0;
  body->m_cfg.kDP = static_cast<btScalar>(kDP);
  body->m_cfg.kDG = 0;
  body->m_cfg.kLF = 0;
  body->m_cfg.collisions = 0;  // no contacts in this scenario
  body->setTotalMass(0, false);
  for (size_t i = 0; i < bm.size(); ++i) body->setMass(static_cast<int>(i), bm[i]);
  body->updateConstants();  // rest lengths = current distances (the rest shape), link constants
  world.addSoftBody(body);

  // Bullet rest lengths equal ours (both are the distances of the rest shape).
  double rest_mismatch = 0;
  {
    int k = 0;
    for (const sim::Link& l : s0.links) {
      if (!l.alive || s0.inv_mass[l.a] + s0.inv_mass[l.b] == 0) continue;
      rest_mismatch = std::max(rest_mismatch, std::fabs(static_cast<double>(body->m_links[k].m_rl) - l.rest) / l.rest);
      ++k;
    }
  }

  // ---- Settle and time.
  const int settle = opt.quick ? 3000 : 30000;
  const double t0 = bench::wall_seconds();
  for (int i = 0; i < settle; ++i) world.stepSimulation(static_cast<btScalar>(dt), 1, static_cast<btScalar>(dt));
  const double bullet_us_all = (bench::wall_seconds() - t0) * 1e6 / settle;
  double bullet_us = 1e30;
  const int steps = opt.quick ? 200 : 2000;
  for (int b = 0; b < 3; ++b) {
    const double t1 = bench::wall_seconds();
    for (int i = 0; i < steps; ++i) world.stepSimulation(static_cast<btScalar>(dt), 1, static_cast<btScalar>(dt));
    bullet_us = std::min(bullet_us, (bench::wall_seconds() - t1) * 1e6 / steps);
  }
  std::vector<Vec3> xb(s0.x.size());
  double vmax_b = 0;
  for (size_t i = 0; i < xb.size(); ++i) {
    const btSoftBody::Node& nd = body->m_nodes[static_cast<int>(i)];
    xb[i] = {nd.m_x.x(), nd.m_x.y(), nd.m_x.z()};
    vmax_b = std::max(vmax_b, static_cast<double>(nd.m_v.length()));
  }
  double vmax_s = 0;
  const sim::State eq = staplesim_equilibrium(limb, &vmax_s);
  // staplesim XPBD at its default substeps, settled like Bullet: 30 s at dt = 1 ms with the benchmark
  // scaling every velocity by (1 - kDP) after each step (XPBD's link dashpots alone leave the hanging
  // limb swinging for minutes; the static shape does not depend on the damping).
  const sim::Scene xsc = bench::with_integrator(limb, IntegratorKind::Xpbd, dt, limb.integrator.substeps);
  sim::State xs = rest.state();
  {
    auto integ = sim::make_integrator(xsc.integrator);
    for (int i = 0; i < settle; ++i) {
      integ->advance(xsc, xs, nullptr);
      for (Vec3& v : xs.v) v = v * (1 - kDP);
    }
  }
  const SagStats sb = sag(rest, xb), ss = sag(rest, eq.x), sx = sag(rest, xs.x);
  const double us_impl = staplesim_us(limb, IntegratorKind::ImplicitEuler, 10, steps / 4);
  const double us_xpbd = staplesim_us(limb, IntegratorKind::Xpbd, limb.integrator.substeps, steps / 4);
  const double us_xpbd1 = staplesim_us(limb, IntegratorKind::Xpbd, 1, steps);
  const double us_symp = staplesim_us(limb, IntegratorKind::SymplecticEuler, 1, steps);

  md << "The default limb A alone (20 x 20 particles, K = 2, 62.5 mg each, layer 19 pinned, 1540 links: stretch "
        "10 N/m, bend 2 N/m; no table, no contact), hanging under gravity from its rest shape, dt = 1 ms, in "
        "staplesim and in Bullet "
     << BT_BULLET_VERSION / 100 << "." << BT_BULLET_VERSION % 100
     << " (Debian's libbullet, " << (sizeof(btScalar) == 8 ? "double" : "single")
     << " precision): a btSoftBody with the same nodes (masses, pinned nodes as mass 0), the same " << links
     << " links (rest lengths from the same rest shape: largest relative mismatch " << bench::fmt("%.1e", rest_mismatch)
     << ", float rounding), piterations = " << piterations << ", kDP = " << kDP
     << ", no collisions, aerodynamics off.\n\n";
  md << "Stiffness mapping. Bullet's links are position-based: each position iteration moves a link's two nodes "
        "(mass-weighted) by kLST of its length error, kLST in [0, 1], with no unit. A spring of k N/m has no "
        "exact kLST; the mapping used matches one isolated link's implicit step: backward Euler removes "
        "s = k dt^2 w / (1 + k dt^2 w) of the predicted length error (w = 1/m_a + 1/m_b), n iterations of kLST "
        "remove 1 - (1 - kLST)^n, so kLST = 1 - (1 - s)^(1/n):\n\n";
  for (const Mat& m : mats)
    md << bench::fmt("- k = %g N/m, w = %.4g 1/kg: kLST = %.4f\n", m.k, m.w, m.kLST);
  md << "\nLimits of the mapping: it is exact only for one isolated link with a fixed end at small strain (there "
        "the PBD fixed point u = (1 - s) / s g dt^2 = m g / k is the spring's static extension); in a network the "
        "Gauss-Seidel sweep couples links and the effective stiffness depends on the iteration count and the "
        "link order; it depends on dt (the same kLST is a different material at another dt); Bullet's correction "
        "(L0^2 - l^2) / (L0^2 + l^2) is not linear in the strain (stiffer in compression, softer in tension "
        "at large strain); and a kLST cannot exceed 1 (k dt^2 w is bounded only by the iteration count). "
        "Damping differs in kind: staplesim's links are dashpots along the link (c = 0.01 / 0.002 N s/m: damp "
        "only relative motion); Bullet's kDP scales every node's velocity by (1 - kDP) each step (damps "
        "absolute motion, like a drag; kDP = "
     << kDP << " per 1 ms step here, chosen only to let it settle). The static shape does not depend on either "
                "damping. Bullet also has no bending model here beyond the same ring-2 links (no angular "
                "constraints), exactly as staplesim.\n\n";
  md << "| model | time per step (us) | ratio to Bullet | tip sag (mm) | largest displacement (mm) | RMS difference "
        "to staplesim's static equilibrium (mm) | largest speed at the end (m/s) |\n|---|---|---|---|---|---|---|\n";
  md << bench::fmt("| staplesim static equilibrium (implicit Euler fixed point) | - | - | %.2f | %.2f | 0 | %.1e |\n",
                   ss.tip_sag_mm, ss.max_disp_mm, vmax_s);
  md << bench::fmt("| staplesim implicit Euler (CG 1e-6), per step | %.1f | %.2f | | | | |\n", us_impl, us_impl / bullet_us);
  md << bench::fmt("| staplesim XPBD, %d substeps, settled %g s (+ kDP-like damping) | %.1f | %.2f | %.2f | %.2f | %.3f | %.1e |\n",
                   limb.integrator.substeps, settle * dt, us_xpbd, us_xpbd / bullet_us, sx.tip_sag_mm, sx.max_disp_mm,
                   rms_diff_mm(xs.x, eq.x), [&] {
                     double v = 0;
                     for (const Vec3& u : xs.v) v = std::max(v, sim::norm(u));
                     return v;
                   }());
  md << bench::fmt("| staplesim XPBD, 1 substep (Bullet's work per step) | %.1f | %.2f | | | | |\n", us_xpbd1,
                   us_xpbd1 / bullet_us);
  md << bench::fmt("| staplesim symplectic Euler | %.1f | %.2f | | | | |\n", us_symp, us_symp / bullet_us);
  md << bench::fmt("| Bullet soft body, settled %g s | %.1f | 1 | %.2f | %.2f | %.3f | %.1e |\n\n", settle * dt,
                   bullet_us, sb.tip_sag_mm, sb.max_disp_mm, rms_diff_mm(xb, eq.x), vmax_b);
  md << bench::fmt("Times: best of 3 blocks of %d steps (wall clock, shared machine), integrator only for staplesim "
                   "(no World overhead), stepSimulation for Bullet (mean over the settling run: %.1f us). ",
                   steps, bullet_us_all);
  md << bench::fmt("Static sag: Bullet's tip sags %.2f mm against staplesim's %.2f mm (%+.1f %%).\n",
                   sb.tip_sag_mm, ss.tip_sag_mm, 100 * (sb.tip_sag_mm - ss.tip_sag_mm) / ss.tip_sag_mm);
  j["bullet_version"] = BT_BULLET_VERSION;
  j["links"] = links;
  j["kLST"] = nlohmann::json::array();
  for (const Mat& m : mats) j["kLST"].push_back({{"k", m.k}, {"w", m.w}, {"kLST", m.kLST}});
  j["us_per_step"] = {{"bullet", bullet_us}, {"implicit", us_impl}, {"xpbd_default", us_xpbd}, {"xpbd_1", us_xpbd1},
                      {"symplectic", us_symp}};
  j["tip_sag_mm"] = {{"staplesim_equilibrium", ss.tip_sag_mm}, {"xpbd", sx.tip_sag_mm}, {"bullet", sb.tip_sag_mm}};
  j["rms_to_equilibrium_mm"] = {{"xpbd", rms_diff_mm(xs.x, eq.x)}, {"bullet", rms_diff_mm(xb, eq.x)}};
  md << "\nThe times in this table are not like for like (position-based links, one iteration, a drag instead of "
        "dashpots, staplesim timed from its rest shape): the fair timing is the deformable table below.\n\n";
  {
    std::string dmd;
    bench::deformable_peer(bench::default_scene(), opt.quick, &dmd, &j);
    md << dmd;
  }
  md << "\nSuite wall time " << bench::fmt("%.0f", bench::wall_seconds() - t_start) << " s.\n";
  world.removeSoftBody(body);
  delete body;
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "peer: Bullet soft body", md.str());
  return 0;
#endif
}

bench::BenchRegistrar reg({"peer", "the hanging limb in Bullet's soft body: time per step and static sag", run});

}  // namespace
