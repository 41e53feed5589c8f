// Bullet's deformable world against staplesim's implicit Euler, like for like (issue "Performance at
// scale"): both take one Newton step of backward Euler per dt (linearised: Baraff & Witkin 1998) on
// the same particles, links, masses, stiffnesses, dashpots and dt, and solve it with a conjugate
// gradient to the same relative tolerance. Bullet: btDeformableMultiBodyDynamicsWorld, implicit
// scheme, one Newton iteration, projection on (CG instead of conjugate residual), no line search,
// btDeformableMassSpringForce (elastic k on stretch links, its bending stiffness on the ring-2 links,
// damping along the link) and btDeformableGravityForce, in double precision when Debian's -float64
// libraries are there. Timed on thread CPU, interleaved block by block, after both have settled.
#include "bench/peer_deformable.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "bench/scenarios.hpp"

#if defined(STAPLESIM_HAVE_BULLET)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wextra"
#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableMassSpringForce.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <btBulletDynamicsCommon.h>
#pragma GCC diagnostic pop
#endif

namespace bench {

#if !defined(STAPLESIM_HAVE_BULLET)

bool deformable_peer(const sim::Scene&, bool, std::string* md, nlohmann::json* j) {
  *md += "Bullet was not found at configure time (find_package(Bullet)): no deformable comparison.\n";
  (*j)["deformable"] = false;
  return false;
}

#else

namespace {

using sim::Vec3;

// The solver's CG settings are protected members: a subclass sets them.
class PeerSolver : public btDeformableBodySolver {
 public:
  PeerSolver(double tolerance, int max_iterations) {
    m_cg.setTolerance(static_cast<btScalar>(tolerance));
    m_cg.m_maxIterations = max_iterations;
    m_useProjection = true;
  }
};

// One comparison: a hanging limb of L x C particles in both engines.
struct Pair {
  sim::Scene sc;
  std::unique_ptr<sim::World> rest;
  sim::State s;
  std::unique_ptr<sim::Integrator> integ;
  // Bullet
  btSoftBodyRigidBodyCollisionConfiguration config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  btDbvtBroadphase broadphase;
  std::unique_ptr<PeerSolver> solver;
  btDeformableMultiBodyConstraintSolver csolver;
  std::unique_ptr<btDeformableMultiBodyDynamicsWorld> world;
  btSoftBody* body = nullptr;
  std::unique_ptr<btDeformableMassSpringForce> springs;
  std::unique_ptr<btDeformableGravityForce> gravity;
  int links = 0;
  double k_stretch = 0, k_bend = 0, c = 0;
  double cg_iterations = 0;  // staplesim, mean per timed step
  int64_t cg_steps = 0;

  ~Pair() {
    if (world && body) {
      world->removeSoftBody(body);
      delete body;
    }
  }
};

// Same physical scene for both: the default limb A resized to L x C, hanging from its pinned far
// layer, no table; every link's dashpot set to the stretch links' value (Bullet's mass-spring force
// has one damping coefficient for all its links).
sim::Scene peer_scene(const sim::Scene& base, int L, int C) {
  sim::Scene sc = single_limb(resized(base, L, C), false);
  sc.limbs[0].bend.damping = sc.limbs[0].stretch.damping;
  return with_integrator(sc, sim::IntegratorKind::ImplicitEuler, 1e-3, -1, 1, 1e-6, 100);
}

void build_bullet(Pair& p) {
  const sim::State& s0 = p.rest->state();
  const btVector3 g(static_cast<btScalar>(p.sc.gravity.x), static_cast<btScalar>(p.sc.gravity.y),
                    static_cast<btScalar>(p.sc.gravity.z));
  p.dispatcher = std::make_unique<btCollisionDispatcher>(&p.config);
  // Bullet's CG stops when r.M^-1 r < tol * min(1, b.M^-1 b) (a squared, preconditioned norm);
  // staplesim's when |r| < 1e-6 |b|: 1e-12 squared is the same relative size.
  p.solver = std::make_unique<PeerSolver>(1e-12, p.sc.integrator.cg_max_iterations);
  p.solver->setImplicit(true);
  p.solver->setLineSearch(false);
  // Jacobi (the diagonal of the system matrix), as staplesim's CG.
  p.solver->setPreconditioner(btDeformableBackwardEulerObjective::KKT_preconditioner);
  p.csolver.setDeformableSolver(p.solver.get());
  p.world = std::make_unique<btDeformableMultiBodyDynamicsWorld>(p.dispatcher.get(), &p.broadphase, &p.csolver,
                                                                  &p.config, p.solver.get());
  p.world->setImplicit(true);
  p.world->setLineSearch(false);
  p.world->setUseProjection(true);
  p.world->setGravity(g);
  btSoftBodyWorldInfo& wi = p.world->getWorldInfo();
  wi.m_gravity = g;
  wi.air_density = 0;
  wi.m_sparsesdf.Initialize();

  std::vector<btVector3> bx(s0.x.size());
  std::vector<btScalar> bm(s0.x.size());
  for (size_t i = 0; i < s0.x.size(); ++i) {
    bx[i] = btVector3(static_cast<btScalar>(s0.x[i].x), static_cast<btScalar>(s0.x[i].y), static_cast<btScalar>(s0.x[i].z));
    bm[i] = s0.inv_mass[i] > 0 ? static_cast<btScalar>(s0.mass[i]) : 0;
  }
  p.body = new btSoftBody(&wi, static_cast<int>(bx.size()), bx.data(), bm.data());
  for (const sim::Link& l : s0.links) {
    if (!l.alive || s0.inv_mass[l.a] + s0.inv_mass[l.b] == 0) continue;
    p.body->appendLink(static_cast<int>(l.a), static_cast<int>(l.b));
    p.body->m_links[p.body->m_links.size() - 1].m_bbending = l.ring >= 2 ? 1 : 0;
    (l.ring >= 2 ? p.k_bend : p.k_stretch) = l.stiffness;
    p.c = l.damping;
    ++p.links;
  }
  p.body->m_cfg.collisions = 0;
  p.body->m_cfg.drag = 0;
  p.body->m_cfg.kDP = 0;
  p.body->setTotalMass(0, false);
  for (size_t i = 0; i < bm.size(); ++i) p.body->setMass(static_cast<int>(i), bm[i]);
  p.body->updateConstants();  // rest lengths = the rest shape's distances
  p.body->setActivationState(DISABLE_DEACTIVATION);  // a sleeping body would skip its solve
  p.world->addSoftBody(p.body);
  p.springs = std::make_unique<btDeformableMassSpringForce>(static_cast<btScalar>(p.k_stretch), static_cast<btScalar>(p.c),
                                                            true, static_cast<btScalar>(p.k_bend));
  p.gravity = std::make_unique<btDeformableGravityForce>(g);
  p.world->addForce(p.body, p.springs.get());
  p.world->addForce(p.body, p.gravity.get());
}

void step_staplesim(Pair& p, int n, bool count) {
  sim::IntegratorStats st;
  for (int i = 0; i < n; ++i) {
    p.integ->advance(p.sc, p.s, &st);
    if (count) {
      p.cg_iterations += st.iterations;
      ++p.cg_steps;
    }
  }
}
void step_bullet(Pair& p, int n) {
  const btScalar dt = static_cast<btScalar>(p.sc.dt);
  for (int i = 0; i < n; ++i) p.world->stepSimulation(dt, 1, dt);
}

std::vector<Vec3> bullet_positions(const Pair& p) {
  std::vector<Vec3> x(p.s.x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const btSoftBody::Node& nd = p.body->m_nodes[static_cast<int>(i)];
    x[i] = {static_cast<double>(nd.m_x.x()), static_cast<double>(nd.m_x.y()), static_cast<double>(nd.m_x.z())};
  }
  return x;
}

double tip_sag_mm(const sim::World& rest, const std::vector<Vec3>& x) {
  const sim::LimbLayout& lay = rest.limbs()[0];
  double z0 = 0, z1 = 0;
  for (int j = 0; j < lay.per_layer; ++j) {
    z0 += rest.state().x[lay.particle(0, j)].z;
    z1 += x[lay.particle(0, j)].z;
  }
  return (z0 - z1) / lay.per_layer * 1e3;
}

double max_speed_bullet(const Pair& p) {
  double v = 0;
  for (int i = 0; i < p.body->m_nodes.size(); ++i) v = std::max(v, static_cast<double>(p.body->m_nodes[i].m_v.length()));
  return v;
}
double max_speed(const sim::State& s) {
  double v = 0;
  for (const Vec3& u : s.v) v = std::max(v, sim::norm(u));
  return v;
}
double max_pinned_drift_mm(const Pair& p, const std::vector<Vec3>& xb) {
  double d = 0;
  const sim::State& s0 = p.rest->state();
  for (size_t i = 0; i < xb.size(); ++i)
    if (s0.inv_mass[i] == 0) d = std::max(d, sim::norm(xb[i] - s0.x[i]) * 1e3);
  return d;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

bool deformable_peer(const sim::Scene& base, bool quick, std::string* md, nlohmann::json* j) {
  const int settle = quick ? 500 : 10000;   // steps (10 s at dt = 1 ms)
  const int rounds = quick ? 3 : 9;         // interleaved blocks per engine
  (*j)["deformable"] = nlohmann::json::array();
  std::string& out = *md;
  out += fmt("Like-for-like peer: Bullet %d.%02d `btDeformableMultiBodyDynamicsWorld` (%s precision) with "
             "`btDeformableMassSpringForce` and `btDeformableGravityForce`, implicit scheme, one Newton iteration, "
             "CG (projection on, line search off, Jacobi/KKT preconditioner), against staplesim's implicit Euler "
             "(one linearised Newton step, Jacobi-preconditioned CG, warm start). Same scene for both: the default "
             "limb A resized, hanging from its pinned far layer, no table, no contact; the same particles, masses, "
             "links and rest lengths, stretch and ring-2 bend stiffness, one dashpot c for every link (Bullet's "
             "force has one), dt = 1 ms, CG to a relative residual of 1e-6 (Bullet: r.M^-1 r < 1e-12 min(1, "
             "b.M^-1 b)), at most 100 iterations. Both settle %d steps, then blocks of steps alternate "
             "(staplesim, Bullet) %d times; time per step = median block, thread CPU time.\n\n",
             BT_BULLET_VERSION / 100, BT_BULLET_VERSION % 100, sizeof(btScalar) == 8 ? "double" : "single", settle,
             rounds);
  out += "| grid | particles | links | staplesim us/step | Bullet us/step | staplesim / Bullet | staplesim CG it./step | "
         "tip sag staplesim (mm) | tip sag Bullet (mm) | RMS difference (mm) | pinned drift Bullet (mm) | "
         "largest speed s / B (m/s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const int n : {20, 40}) {
    Pair p;
    p.sc = peer_scene(base, n, n);
    p.rest = std::make_unique<sim::World>(std::make_shared<const sim::Scene>(p.sc));
    p.s = p.rest->state();
    p.integ = sim::make_integrator(p.sc.integrator);
    build_bullet(p);
    step_staplesim(p, settle, false);
    step_bullet(p, settle);
    const int block = n == 20 ? (quick ? 100 : 500) : (quick ? 25 : 150);
    std::vector<double> ts, tb;
    for (int r = 0; r < rounds; ++r) {
      double t0 = thread_seconds();
      step_staplesim(p, block, true);
      ts.push_back((thread_seconds() - t0) * 1e6 / block);
      t0 = thread_seconds();
      step_bullet(p, block);
      tb.push_back((thread_seconds() - t0) * 1e6 / block);
    }
    const double us_s = median(ts), us_b = median(tb);
    const std::vector<Vec3> xb = bullet_positions(p);
    double rms = 0;
    for (size_t i = 0; i < xb.size(); ++i) rms += sim::norm2(xb[i] - p.s.x[i]);
    rms = std::sqrt(rms / static_cast<double>(xb.size())) * 1e3;
    const double sag_s = tip_sag_mm(*p.rest, p.s.x), sag_b = tip_sag_mm(*p.rest, xb);
    const double it = p.cg_steps ? p.cg_iterations / static_cast<double>(p.cg_steps) : 0;
    out += fmt("| %d x %d | %zu | %d | %.1f | %.1f | %.2f | %.1f | %.2f | %.2f | %.3f | %.1e | %.1e / %.1e |\n", n, n,
               p.s.x.size(), p.links, us_s, us_b, us_s / us_b, it, sag_s, sag_b, rms, max_pinned_drift_mm(p, xb),
               max_speed(p.s), max_speed_bullet(p));
    (*j)["deformable"].push_back({{"grid", n},
                                  {"particles", p.s.x.size()},
                                  {"links", p.links},
                                  {"us_staplesim", us_s},
                                  {"us_bullet", us_b},
                                  {"ratio", us_s / us_b},
                                  {"cg_iterations_staplesim", it},
                                  {"tip_sag_mm_staplesim", sag_s},
                                  {"tip_sag_mm_bullet", sag_b},
                                  {"rms_difference_mm", rms}});
  }
  out += "\nDifferences that remain: Bullet linearises about x_n + dt v_n (its Newton step starts from dv = 0 with "
         "the forces at the predicted position), staplesim about x_n with the right-hand side dt (f + dt K v); "
         "Bullet's CG measures the residual in the M^-1 norm and starts from dv = 0, staplesim's in the Euclidean "
         "norm and warm-starts from the previous step's dv; Bullet clamps nothing here (max displacement 1000 m). "
         "Compressed links: staplesim clamps g = 1 - L0/l at 0 (definite system), Bullet uses the full spring "
         "Hessian. Bullet's world also runs its (empty) broadphase, island and constraint stages every step.\n";
  return true;
}

#endif

}  // namespace bench
