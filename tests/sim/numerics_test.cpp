// Numerics checks (issue 7), small and fast versions of what `staplesim bench accuracy` and
// `staplesim bench stability` measure: convergence orders on the damped spring at the step sizes the
// benchmark uses, XPBD's static bias order, a stiff network implicit Euler must survive, a case the
// explicit integrator must report through the instability detector, and XPBD's cached colour order
// following a topology change nobody announced. Timings are benchmarks, never asserted here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "sim/forces.hpp"
#include "sim/integrator.hpp"
#include "sim/scene.hpp"
#include "sim/world.hpp"
#include "spring_analytic.hpp"

namespace {

using sim::IntegratorKind;
using sim::Vec3;

// The oscillator of tests/sim/integrator_test.cpp and bench accuracy: m = 1 g, k = 10 N/m
// (omega0 = 100 rad/s), zeta = 0.1, released 1 mm beyond its 10 mm rest length, T = 0.1 s.
spring_test::DampedOscillator oscillator() {
  spring_test::DampedOscillator o;
  o.m = 1e-3;
  o.k = 10;
  o.c = 2 * 0.1 * std::sqrt(o.k * o.m);
  o.u0 = 1e-3;
  return o;
}

// Largest |x - x_exact| over samples every 1 ms up to T = 0.1 s.
double spring_max_error(IntegratorKind kind, double dt, int substeps) {
  const spring_test::DampedOscillator o = oscillator();
  sim::Scene sc = spring_test::make_scene(kind, dt);
  sc.integrator.substeps = substeps;
  sc.integrator.cg_tolerance = 1e-12;
  sc.integrator.cg_max_iterations = 100;
  sim::State s = spring_test::one_spring(o, 0.01);
  auto integ = sim::make_integrator(sc.integrator);
  const int64_t steps = std::llround(0.1 / dt), every = std::llround(1e-3 / dt);
  double worst = 0;
  for (int64_t i = 1; i <= steps; ++i) {
    integ->advance(sc, s, nullptr);
    if (i % every == 0) worst = std::max(worst, std::fabs(s.x[1].x - (0.01 + o.u(static_cast<double>(i) * dt))));
  }
  return worst;
}

// Orders from dt = 0.25 ms to 0.0625 ms (omega dt = 0.025 .. 0.00625; bench accuracy sweeps up to 1 ms).
// Measured (bench accuracy): symplectic 1.005 / 1.003, implicit 0.958 / 0.979 (it approaches 1 from
// below: the leading error term of backward Euler's damping is large at these omega dt), XPBD with its
// 10 substeps 0.996 / 0.998. Band: [0.9, 1.1] for all.
TEST(Numerics, DampedSpringOrderPerIntegrator) {
  for (IntegratorKind k : {IntegratorKind::SymplecticEuler, IntegratorKind::ImplicitEuler, IntegratorKind::Xpbd}) {
    const int sub = k == IntegratorKind::Xpbd ? 10 : 1;
    double e[3];
    for (int r = 0; r < 3; ++r) e[r] = spring_max_error(k, 2.5e-4 / (1 << r), sub);
    for (int r = 0; r < 2; ++r) {
      const double p = std::log2(e[r] / e[r + 1]);
      std::printf("[order] %-16s dt %.4g -> %.4g ms: max error %.3e -> %.3e m, order %.3f\n", sim::integrator_name(k),
                  0.25 / (1 << r), 0.25 / (2 << r), e[r], e[r + 1], p);
      EXPECT_GE(p, 0.9) << sim::integrator_name(k);
      EXPECT_LE(p, 1.1) << sim::integrator_name(k);
    }
  }
}

// XPBD with one Gauss-Seidel sweep per substep: the static extension of a hanging chain is biased by
// O(h^2 k / m); doubling the substeps must divide the bias by 4 (order 2 in h, band [1.9, 2.1]).
// Chain of bench accuracy: 20 particles of 62.5 mg, 10 N/m, rest 5 mm, link damping 0.02 N s/m.
TEST(Numerics, XpbdStaticBiasIsSecondOrderInSubsteps) {
  const int N = 20;
  const double m = 62.5e-6, k = 10, rest = 0.005, c = 0.02, g = 9.81;
  double bias[2];
  int idx = 0;
  for (int sub : {10, 20}) {
    sim::Scene sc = spring_test::make_scene(IntegratorKind::Xpbd, 1e-3, {0, 0, -g});
    sc.integrator.substeps = sub;
    sim::State s = spring_test::hanging_chain(N, m, rest, k, c);
    auto integ = sim::make_integrator(sc.integrator);
    for (int i = 0; i < 20000; ++i) integ->advance(sc, s, nullptr);  // 20 s: settled (bench: < 1e-12 m/s)
    double worst = 0;
    for (int i = 1; i <= N; ++i) {
      const double ext = std::fabs(s.x[i].z - s.x[i - 1].z) - rest;
      const double exact = (N - i + 1) * m * g / k;
      worst = std::max(worst, std::fabs(ext - exact) / exact);
    }
    bias[idx++] = worst;
  }
  const double p = std::log2(bias[0] / bias[1]);
  std::printf("[xpbd bias] 10 substeps %.4e, 20 substeps %.4e, order %.3f\n", bias[0], bias[1], p);
  EXPECT_GT(bias[1], 1e-6);  // a real bias, not rounding (bench: 3.2e-3 and 8.0e-4)
  EXPECT_GE(p, 1.9);
  EXPECT_LE(p, 2.1);
}

// A generated tube like the default limb (20 x 20, K = 2, 25 g, far layer pinned), hanging (no table),
// stretch / bend stiffness given; dashpots 0.01 / 0.002 N s/m as in the default scene.
std::shared_ptr<const sim::Scene> hanging_tube(IntegratorKind kind, double dt, double k_stretch, double k_bend) {
  const char* kinds[3] = {"symplectic_euler", "implicit_euler", "xpbd"};
  char text[2048];
  std::snprintf(text, sizeof text, R"({
    "staplesim_scene": 1, "name": "numerics", "dt_s": %.17g,
    "integrator": {"type": "%s", "cg_tolerance": 1e-6, "cg_max_iterations": 100},
    "limbs": [{"name": "A", "mesh": {"tube": {"length_mm": 100, "diameter_mm": 30, "around": 24, "along": 20}},
      "position_mm": [0, 0, 0], "orientation_wxyz": [0.5, 0.5, 0.5, 0.5],
      "grid": {"layers": 20, "particles_per_layer": 20, "rings": 2}, "mass_g": 25,
      "stretch": {"stiffness_N_per_m": %.17g, "damping_N_s_per_m": 0.01},
      "bend": {"stiffness_N_per_m": %.17g, "damping_N_s_per_m": 0.002}, "pinned_layers": [19]}]})",
                dt, kinds[static_cast<int>(kind)], k_stretch, k_bend);
  return std::make_shared<const sim::Scene>(sim::parse_scene(text, "numerics.json", "."));
}

double energy(const sim::World& w) {
  return sim::kinetic_energy(w.state()) + sim::elastic_energy(w.state()) + sim::gravity_energy(w.scene(), w.state());
}

// Stiff network: k / m = 1e8 s^-2 (k = 6250 N/m on 62.5 mg particles; the explicit limit is ~0.02 ms,
// so dt = 1 ms is ~50x beyond it). Implicit Euler must stay finite (the detector never fires) and the
// total energy of this passive system must never exceed its initial value (tolerance 1e-9 of
// m g L, L = 0.1 m: rounding). 300 steps.
TEST(Numerics, ImplicitSurvivesStiffNetwork) {
  sim::World w(hanging_tube(IntegratorKind::ImplicitEuler, 1e-3, 6250, 1250));
  const double e0 = energy(w), scale = 0.025 * 9.81 * 0.1;
  double worst = -1e300;
  const sim::InputFrame none;
  for (int i = 0; i < 300; ++i) {
    const sim::StepResult r = w.step(none);
    ASSERT_TRUE(r.stable) << "step " << i << ": " << r.stability.reason;
    const double e = energy(w);
    ASSERT_TRUE(std::isfinite(e)) << i;
    worst = std::max(worst, (e - e0) / scale);
    ASSERT_LE(e, e0 + 1e-9 * scale) << "energy grew at step " << i;
  }
  std::printf("[stiff implicit] max (E - E0) / (m g L) = %.3e over 300 steps\n", worst);
  // It did move: the free end falls under gravity (not a frozen state that trivially keeps its energy).
  EXPECT_LT(energy(w), e0 - 1e-3 * scale);
}

// The same stiff network with symplectic Euler at dt = 1 ms is beyond its explicit limit: the World's
// detector must stop it (StepResult.stable == false, an "instability" event, the world refuses further
// steps), within 50 steps, before any non-finite number (the speed or stretch check fires first). At
// dt = 0.025 ms (about a third of its explicit limit: bench stability measures ~0.22 ms at k/m = 1e7,
// so ~0.07 ms at 1e8) the same network runs 400 steps without a stop.
TEST(Numerics, ExplicitBeyondItsLimitIsStoppedByTheDetector) {
  {
    sim::World w(hanging_tube(IntegratorKind::SymplecticEuler, 1e-3, 6250, 1250));
    const sim::InputFrame none;
    int stopped_at = -1;
    std::string reason;
    bool event = false;
    for (int i = 0; i < 50 && stopped_at < 0; ++i) {
      const sim::StepResult r = w.step(none);
      if (!r.stable) {
        stopped_at = i;
        reason = r.stability.reason;
        for (const sim::Event& e : r.events) event = event || e.kind() == "instability";
      }
    }
    std::printf("[explicit] stopped at step %d: %s\n", stopped_at, reason.c_str());
    ASSERT_GE(stopped_at, 0) << "symplectic Euler at 50x its limit was not stopped";
    EXPECT_TRUE(event);
    EXPECT_TRUE(w.stopped());
    EXPECT_FALSE(w.step(none).stable);  // refuses to go on
    EXPECT_NE(reason.find("speed"), std::string::npos) << reason;  // caught while still finite
    for (const Vec3& x : w.state().x) EXPECT_TRUE(sim::finite(x));
  }
  {
    sim::World w(hanging_tube(IntegratorKind::SymplecticEuler, 2.5e-5, 6250, 1250));
    const sim::InputFrame none;
    for (int i = 0; i < 400; ++i) ASSERT_TRUE(w.step(none).stable) << "step " << i;
  }
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// XPBD keeps its colour order between steps. Links killed and added without bumping
// State::topology_version must still be seen: a running integrator and a fresh one (which computes
// everything from the state) give the same bits after such a change.
TEST(Numerics, XpbdColourOrderFollowsUnannouncedTopologyChanges) {
  sim::Scene sc = spring_test::make_scene(IntegratorKind::Xpbd, 1e-3, {0, 0, -9.81});
  sc.integrator.substeps = 4;
  sim::State s = spring_test::sheet(6, 6, 0.01, 1e-3, 80, 0.02, 1.05, 0.3);
  auto running = sim::make_integrator(sc.integrator);
  for (int i = 0; i < 50; ++i) running->advance(sc, s, nullptr);
  s.links[3].alive = false;                           // no version bump
  s.links.push_back(s.links[10]);                     // a duplicate of an existing pair, appended
  std::swap(s.links.back().a, s.links.back().b);
  s.inv_mass[20] = 0;                                 // a particle pinned on the fly
  s.v[20] = {};
  sim::State t = s;
  auto fresh = sim::make_integrator(sc.integrator);
  for (int i = 0; i < 50; ++i) {
    running->advance(sc, s, nullptr);
    fresh->advance(sc, t, nullptr);
  }
  EXPECT_TRUE(same_bits(s.x, t.x));
  EXPECT_TRUE(same_bits(s.v, t.v));
  // The change mattered: without it the run ends elsewhere.
  sim::State u = spring_test::sheet(6, 6, 0.01, 1e-3, 80, 0.02, 1.05, 0.3);
  auto plain = sim::make_integrator(sc.integrator);
  for (int i = 0; i < 100; ++i) plain->advance(sc, u, nullptr);
  double diff = 0;
  for (size_t i = 0; i < u.x.size(); ++i) diff = std::max(diff, sim::norm(u.x[i] - s.x[i]));
  EXPECT_GT(diff, 1e-4);
}

}  // namespace
