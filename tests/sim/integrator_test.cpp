// Integrator tests: every integrator (symplectic Euler, implicit Euler, XPBD) against closed forms
// (damped spring, hanging chain), measured convergence order, stiff and compressed springs, and
// bit-for-bit determinism. Hand-built states (tests/sim/spring_analytic.hpp); no scene file.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "sim/forces.hpp"
#include "sim/integrator.hpp"
#include "spring_analytic.hpp"

namespace {

using sim::IntegratorKind;
using sim::Vec3;
using spring_test::DampedOscillator;

const IntegratorKind kAll[] = {IntegratorKind::SymplecticEuler, IntegratorKind::ImplicitEuler, IntegratorKind::Xpbd};

std::string kind_name(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::SymplecticEuler: return "symplectic";
    case IntegratorKind::ImplicitEuler: return "implicit";
    case IntegratorKind::Xpbd: return "xpbd";
  }
  return "?";
}

sim::Scene scene_for(IntegratorKind kind, double dt, Vec3 gravity = {}, int substeps = 4) {
  sim::Scene sc = spring_test::make_scene(kind, dt, gravity);
  sc.integrator.cg_tolerance = 1e-12;
  sc.integrator.cg_max_iterations = 1000;
  sc.integrator.substeps = substeps;
  sc.integrator.iterations = 1;
  return sc;
}

// The reference oscillator of (a) and (b): m = 1 g, k = 10 N/m (omega0 = 100 rad/s), zeta = 0.1,
// released from rest 1 mm beyond its 10 mm rest length; T = 0.1 s (about 1.6 periods).
DampedOscillator reference_oscillator() {
  DampedOscillator o;
  o.m = 1e-3;
  o.k = 10;
  o.c = 2 * 0.1 * std::sqrt(o.k * o.m);
  o.u0 = 1e-3;
  o.v0 = 0;
  return o;
}
constexpr double kRest = 0.01;
constexpr double kT = 0.1;

struct SpringErrors {
  double at_T = 0;   // |x(T) - x_exact(T)|, m
  double max = 0;    // max over the samples t = i * sample_dt
  double lateral = 0;  // max |y| + |z|: the motion must stay on the axis
};

// Runs the single spring to T with steps of dt, comparing with the closed form every `sample_every`
// steps.
SpringErrors run_spring(IntegratorKind kind, double dt, int sample_every, int substeps = 4) {
  const DampedOscillator o = reference_oscillator();
  const sim::Scene sc = scene_for(kind, dt, {}, substeps);
  sim::State s = spring_test::one_spring(o, kRest);
  auto integ = sim::make_integrator(sc.integrator);
  const int64_t steps = std::llround(kT / dt);
  SpringErrors e;
  for (int64_t i = 1; i <= steps; ++i) {
    integ->advance(sc, s, nullptr);
    const double t = static_cast<double>(i) * dt;
    const double err = std::fabs(s.x[1].x - (kRest + o.u(t)));
    if (i % sample_every == 0) e.max = std::max(e.max, err);
    if (i == steps) e.at_T = err;
    e.lateral = std::max(e.lateral, std::fabs(s.x[1].y) + std::fabs(s.x[1].z));
  }
  return e;
}

// (a) Single damped spring vs the closed form at a fine step (omega dt = 1e-3). A first-order method
// has a global error ~ (dt / 2) omega^2 T u0 ~ 5e-3 u0 here; the tolerance is 1 % of the amplitude.
TEST(Integrator, DampedSpringMatchesClosedForm) {
  const double dt = 1e-5;
  const double u0 = reference_oscillator().u0;
  for (IntegratorKind k : kAll) {
    const SpringErrors e = run_spring(k, dt, 1);
    std::printf("[closed form] %-10s dt=%g  err(T)=%.3e m  max err=%.3e m (%.3f %% of u0)\n", kind_name(k).c_str(), dt,
                e.at_T, e.max, 100 * e.max / u0);
    EXPECT_LT(e.max, 1e-2 * u0) << kind_name(k);
    EXPECT_LT(e.at_T, 1e-2 * u0) << kind_name(k);
    EXPECT_EQ(e.lateral, 0.0) << kind_name(k) << ": a spring along x must stay on x";
  }
}

// (b) Measured order of convergence from dt, dt/2, dt/4 (omega dt = 4e-3 .. 1e-3), errors compared
// at the same instants (every 4e-5 s) and at T. All three are first order: symplectic Euler's
// position error comes from the half-step offset of its velocity (the start velocity and the
// damping force are taken at t_n, not t_{n+1/2}); implicit Euler is first order; XPBD with a fixed
// number of substeps is first order in h = dt / substeps.
TEST(Integrator, ConvergenceOrderIsOne) {
  const double dt0 = 4e-5;
  for (IntegratorKind k : kAll) {
    SpringErrors e[3];
    for (int r = 0; r < 3; ++r) e[r] = run_spring(k, dt0 / (1 << r), 1 << r);
    for (int r = 0; r < 2; ++r) {
      const double p_max = std::log2(e[r].max / e[r + 1].max);
      const double p_T = std::log2(e[r].at_T / e[r + 1].at_T);
      std::printf("[order] %-10s dt=%g -> %g: order(max err)=%.3f order(err at T)=%.3f\n", kind_name(k).c_str(),
                  dt0 / (1 << r), dt0 / (2 << r), p_max, p_T);
      EXPECT_GE(p_max, 0.8) << kind_name(k);
      EXPECT_LE(p_max, 1.3) << kind_name(k);
      EXPECT_GE(p_T, 0.8) << kind_name(k);
      EXPECT_LE(p_T, 1.3) << kind_name(k);
    }
  }
}

// XPBD at a fixed dt = 1e-4 converges to the closed form as the substeps grow (first order in h),
// damping (the velocity pass) included.
TEST(Integrator, XpbdConvergesAsSubstepsGrow) {
  const double dt = 1e-4;
  double prev = 0;
  for (int sub : {1, 2, 4, 8, 16, 32}) {
    const SpringErrors e = run_spring(IntegratorKind::Xpbd, dt, 1, sub);
    std::printf("[xpbd substeps] substeps=%2d h=%.3g  max err=%.3e m\n", sub, dt / sub, e.max);
    if (sub > 1) {
      const double p = std::log2(prev / e.max);
      EXPECT_GE(p, 0.8) << sub;
      EXPECT_LE(p, 1.3) << sub;
    }
    prev = e.max;
  }
  EXPECT_LT(prev, 2e-3 * reference_oscillator().u0);  // 32 substeps: h = 3.1e-6 s
}

// Implicit Euler on a 1D linear spring is exactly the backward Euler recursion
//   (m + dt c + dt^2 k) v1 = m v0 - dt k (x0 - L0),  x1 = x0 + dt v1
// (the linearisation is exact for a linear force), so it must match it to rounding.
TEST(Integrator, ImplicitMatchesBackwardEulerRecursion) {
  const DampedOscillator o = reference_oscillator();
  const double dt = 1e-3;  // omega dt = 0.1
  const sim::Scene sc = scene_for(IntegratorKind::ImplicitEuler, dt);
  sim::State s = spring_test::one_spring(o, kRest);
  auto integ = sim::make_integrator(sc.integrator);
  double x = kRest + o.u0, v = o.v0, worst = 0;
  for (int i = 0; i < 1000; ++i) {
    sim::IntegratorStats st;
    integ->advance(sc, s, &st);
    v = (o.m * v - dt * o.k * (x - kRest)) / (o.m + dt * o.c + dt * dt * o.k);
    x += dt * v;
    worst = std::max(worst, std::fabs(s.x[1].x - x));
    ASSERT_LE(st.residual, 1e-12);
  }
  EXPECT_LT(worst, 1e-15);  // positions ~1e-2 m: a few ulp
}

// (c) Hanging chain: N = 6 free particles of 10 g below a pinned one, k = 100 N/m, rest 10 mm, damped
// until settled. Static solution: spring i (counted from the top, i = 1..N) carries the weight of
// the N - i + 1 particles below it, extension (N - i + 1) m g / k; the top spring's force is the
// pinned reaction, N m g. Symplectic and implicit Euler have the exact equilibrium as their fixed
// point (v = 0 needs f = 0): tolerance 1e-6 relative. XPBD with one Gauss-Seidel sweep per substep
// has a fixed point biased by O(h^2 k / m) = 1e-4 here (h = 1e-4): tolerance 1e-3 relative.
TEST(Integrator, HangingChainStaticEquilibrium) {
  const int N = 6;
  const double m = 0.01, k = 100, rest = 0.01, c = 2.0, g = 9.81;
  for (IntegratorKind kind : kAll) {
    const sim::Scene sc = scene_for(kind, 1e-3, {0, 0, -g}, 10);
    sim::State s = spring_test::hanging_chain(N, m, rest, k, c);
    auto integ = sim::make_integrator(sc.integrator);
    for (int i = 0; i < 8000; ++i) integ->advance(sc, s, nullptr);  // 8 s
    const double tol = kind == IntegratorKind::Xpbd ? 1e-3 : 1e-6;
    double worst = 0;
    for (int i = 1; i <= N; ++i) {
      const double ext = std::fabs(s.x[i].z - s.x[i - 1].z) - rest;
      const double exact = (N - i + 1) * m * g / k;
      worst = std::max(worst, std::fabs(ext - exact) / exact);
      EXPECT_NEAR(ext, exact, tol * exact) << kind_name(kind) << " spring " << i;
      EXPECT_NEAR(s.x[i].x, 0.0, 1e-15);
      EXPECT_NEAR(s.x[i].y, 0.0, 1e-15);
    }
    const double reaction = k * (norm(s.x[1] - s.x[0]) - rest);
    const double weight = N * m * g;
    std::printf("[chain] %-10s worst relative extension error %.3e, reaction %.9f N vs weight %.9f N\n",
                kind_name(kind).c_str(), worst, reaction, weight);
    EXPECT_NEAR(reaction, weight, tol * weight) << kind_name(kind);
    double vmax = 0;
    for (const Vec3& v : s.v) vmax = std::max(vmax, norm(v));
    EXPECT_LT(vmax, 1e-6) << kind_name(kind) << ": not settled";
  }
}

// XPBD's equilibrium bias shrinks with the substeps (~h^2): 10 -> 40 substeps cuts it >= 10x.
TEST(Integrator, XpbdChainBiasShrinksWithSubsteps) {
  const int N = 6;
  const double m = 0.01, k = 100, rest = 0.01, c = 2.0, g = 9.81;
  double bias[2];
  int idx = 0;
  for (int sub : {10, 40}) {
    const sim::Scene sc = scene_for(IntegratorKind::Xpbd, 1e-3, {0, 0, -g}, sub);
    sim::State s = spring_test::hanging_chain(N, m, rest, k, c);
    auto integ = sim::make_integrator(sc.integrator);
    for (int i = 0; i < 8000; ++i) integ->advance(sc, s, nullptr);
    const double ext = std::fabs(s.x[1].z - s.x[0].z) - rest;
    bias[idx++] = std::fabs(ext - N * m * g / k) / (N * m * g / k);
  }
  std::printf("[xpbd chain bias] 10 substeps %.3e, 40 substeps %.3e\n", bias[0], bias[1]);
  EXPECT_GT(bias[0], 0);  // the bias is real (documented), not rounding
  EXPECT_LT(bias[1], bias[0] / 10);
}

double total_energy(const sim::Scene& sc, const sim::State& s) {
  return sim::elastic_energy(s) + sim::kinetic_energy(s) + sim::gravity_energy(sc, s);
}

// (d) Stiff spring: k / m = 1e8 s^-2 (omega dt = 10 at dt = 1 ms, far beyond the explicit limit
// dt < 2 / omega = 2e-4 s). Implicit Euler stays finite and its energy never grows (backward Euler is
// dissipative on a linear spring: tolerance 1e-12 relative per step); symplectic Euler's amplification
// (|lambda| ~ omega^2 dt^2 ~ 1e2 per step) blows the energy up by > 1e6 within a few steps.
TEST(Integrator, StiffSpringImplicitStableSymplecticBlowsUp) {
  DampedOscillator o;
  o.m = 1e-3;
  o.k = 1e5;  // k / m = 1e8
  o.c = 0;
  o.u0 = 1e-3;
  const double dt = 1e-3;
  {
    const sim::Scene sc = scene_for(IntegratorKind::ImplicitEuler, dt);
    sim::State s = spring_test::one_spring(o, kRest);
    auto integ = sim::make_integrator(sc.integrator);
    const double e0 = total_energy(sc, s);
    double e_prev = e0;
    for (int i = 0; i < 300; ++i) {
      sim::IntegratorStats st;
      integ->advance(sc, s, &st);
      const double e = total_energy(sc, s);
      ASSERT_TRUE(std::isfinite(e)) << i;
      // Backward Euler multiplies the energy by ~1 / (1 + omega^2 dt^2) = 1 / 101 per step, down to the
      // rounding floor of the positions (|x| ~ 1e-2 m: 0.5 k ulp^2 ~ 1e-31 J), hence the 1e-25 E(0) slack.
      ASSERT_LE(e, e_prev * (1 + 1e-12) + 1e-25 * e0) << "step " << i;
      ASSERT_LE(st.residual, 1e-12);
      // In (omega u, v) backward Euler is a scaled rotation: the energy ratio is exactly
      // 1 / (1 + omega^2 dt^2) = 1 / 101 per step.
      if (i < 5) {
        EXPECT_NEAR(e / e_prev, 1.0 / 101.0, 1e-9 / 101.0) << "step " << i;
      }
      e_prev = e;
    }
    std::printf("[stiff] implicit: E(0)=%.3e J, E(300 steps)=%.3e J\n", e0, e_prev);
    EXPECT_LT(e_prev, 1e-20 * e0);
  }
  {
    const sim::Scene sc = scene_for(IntegratorKind::SymplecticEuler, dt);
    sim::State s = spring_test::one_spring(o, kRest);
    auto integ = sim::make_integrator(sc.integrator);
    const double e0 = total_energy(sc, s);
    int blew = -1;
    for (int i = 0; i < 300 && blew < 0; ++i) {
      integ->advance(sc, s, nullptr);
      const double e = total_energy(sc, s);
      if (!std::isfinite(e) || e > 1e6 * e0) blew = i + 1;
    }
    std::printf("[stiff] symplectic: energy > 1e6 x E(0) after %d steps\n", blew);
    EXPECT_GT(blew, 0);
    EXPECT_LE(blew, 10);
  }
  {
    // XPBD is not part of the brief's claim here, but it must not blow up either.
    const sim::Scene sc = scene_for(IntegratorKind::Xpbd, dt, {}, 10);
    sim::State s = spring_test::one_spring(o, kRest);
    auto integ = sim::make_integrator(sc.integrator);
    const double e0 = total_energy(sc, s);
    for (int i = 0; i < 300; ++i) integ->advance(sc, s, nullptr);
    EXPECT_TRUE(std::isfinite(total_energy(sc, s)));
    EXPECT_LE(total_energy(sc, s), e0);
  }
}

// Dense reference of the linearised backward Euler system for the free particles, with K and D
// from central differences of sim::accumulate_forces (K with the damping switched off: the x
// dependence of the damping force is not part of the Baraff-Witkin linearisation).
struct DenseSystem {
  std::vector<int> dof;  // free particle of each 3-block
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};

DenseSystem dense_linearised_system(const sim::Scene& sc, const sim::State& s0) {
  DenseSystem ds;
  for (size_t i = 0; i < s0.x.size(); ++i)
    if (s0.inv_mass[i] > 0) ds.dof.push_back(static_cast<int>(i));
  const int m = static_cast<int>(3 * ds.dof.size());
  sim::State sk = s0;
  for (sim::Link& l : sk.links) l.damping = 0;
  for (sim::AnchorSpring& a : sk.anchors) a.damping = 0;
  Eigen::MatrixXd K(m, m), D(m, m);
  std::vector<Vec3> fp, fm;
  auto column = [&](const sim::State& st, bool wrt_v, int col, double eps, Eigen::MatrixXd& J) {
    std::vector<Vec3> xp = st.x, vp = st.v, xm = st.x, vm = st.v;
    const int p = ds.dof[col / 3], c = col % 3;
    (wrt_v ? vp : xp)[p][c] += eps;
    (wrt_v ? vm : xm)[p][c] -= eps;
    sim::accumulate_forces(sc, st, xp, vp, fp);
    sim::accumulate_forces(sc, st, xm, vm, fm);
    for (int r = 0; r < m; ++r) {
      const int q = ds.dof[r / 3];
      J(r, col) = (fp[q][r % 3] - fm[q][r % 3]) / (2 * eps);
    }
  };
  for (int col = 0; col < m; ++col) {
    column(sk, false, col, 1e-6, K);
    column(s0, true, col, 1e-3, D);  // exactly linear in v
  }
  std::vector<Vec3> f0;
  sim::accumulate_forces(sc, s0, s0.x, s0.v, f0);
  Eigen::VectorXd v0(m), F0(m);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(m, m);
  for (int r = 0; r < m; ++r) {
    const int q = ds.dof[r / 3];
    v0[r] = s0.v[q][r % 3];
    F0[r] = f0[q][r % 3];
    M(r, r) = s0.mass[q];
  }
  const double dt = sc.dt;
  ds.A = M - dt * D - dt * dt * K;
  ds.b = dt * (F0 + dt * K * v0);
  return ds;
}

sim::State stretched_sheet_with_anchor() {
  // 4 x 4 sheet of 2 g particles, 10 mm spacing, stretched 20 % so no link is compressed, with a
  // wobble out of plane so the links point in all directions; one anchor to a moving tool.
  sim::State s = spring_test::sheet(4, 4, 0.01, 2e-3, 50, 0.05, 1.2, 0.3);
  for (size_t i = 0; i < s.v.size(); ++i)
    if (s.inv_mass[i] > 0) s.v[i] = {0.01 * std::sin(1.0 * i), 0.02 * std::cos(0.5 * i), 0.015 * std::sin(2.0 * i + 1)};
  sim::ToolState t;
  t.position = {0.02, 0.05, 0.01};
  t.velocity = {0.1, 0, -0.05};
  s.tools.push_back(t);
  sim::AnchorSpring a;
  a.particle = 13;
  a.tool = 0;
  a.local = {0, 0, 0.002};
  a.stiffness = 80;
  a.damping = 0.1;
  s.anchors.push_back(a);
  return s;
}

void expect_matches_dense(const sim::Scene& sc, const sim::State& s0, const sim::State& s1, const char* what) {
  const DenseSystem ds = dense_linearised_system(sc, s0);
  const Eigen::VectorXd dv = ds.A.ldlt().solve(ds.b);
  double worst = 0, scale = 0;
  for (size_t r = 0; r < static_cast<size_t>(dv.size()); ++r) {
    const int q = ds.dof[r / 3];
    worst = std::max(worst, std::fabs((s1.v[q][r % 3] - s0.v[q][r % 3]) - dv[r]));
    scale = std::max(scale, std::fabs(dv[r]));
  }
  std::printf("[dense check] %s: max |dv - dv_dense| = %.3e (max |dv| = %.3e)\n", what, worst, scale);
  EXPECT_LT(worst, 1e-6 * scale) << what;
  for (size_t i = 0; i < s0.x.size(); ++i)
    if (s0.inv_mass[i] == 0) {
      EXPECT_EQ(s1.x[i], s0.x[i]) << what << ": pinned particle " << i << " moved";
      EXPECT_EQ(s1.v[i], Vec3{}) << what;
    }
}

// The implicit integrator's system (per-link blocks applied matrix-free, pinned rows, anchors, full
// spring Hessian with its geometric term, damping Jacobian) equals the dense finite-difference
// linearisation, also after topology changes (a link killed, a new pair linked twice; a link killed
// without bumping topology_version).
TEST(Integrator, ImplicitSystemMatchesFiniteDifferenceLinearisation) {
  const sim::Scene sc = scene_for(IntegratorKind::ImplicitEuler, 2e-3);
  sim::State s = stretched_sheet_with_anchor();
  auto integ = sim::make_integrator(sc.integrator);
  for (int pass = 0; pass < 3; ++pass) {
    if (pass == 1) {
      s.links[5].alive = false;
      spring_test::add_link(s, 4, 14, 0.02, 30, 0.02);  // new pair
      spring_test::add_link(s, 14, 4, 0.025, 20, 0.01);  // same pair again, reversed
    }
    if (pass == 2) s.links[7].alive = false;  // no version bump: the structural check must catch it
    const sim::State s0 = s;
    sim::IntegratorStats st;
    integ->advance(sc, s, &st);
    EXPECT_LE(st.residual, 1e-12);
    EXPECT_GT(st.iterations, 3);
    expect_matches_dense(sc, s0, s, pass == 0 ? "initial" : pass == 1 ? "after topology change" : "unbumped change");
  }
}

// (e) Compressed springs: a spring at 0.1 L0 with lateral velocity. Unclamped, the geometric term
// (1 - L0 / l) = -9 makes the lateral entry m - 9 dt^2 k = -8 m (indefinite); clamped, the step is
// finite, CG converges and the spring pushes the particle outwards.
TEST(Integrator, CompressedSpringStaysSafe) {
  DampedOscillator o;
  o.m = 1e-3;
  o.k = 1e3;  // dt^2 k / m = 1 at dt = 1 ms
  o.c = 0.01;
  o.u0 = -0.9 * kRest;  // l = 0.1 L0
  const sim::Scene sc = scene_for(IntegratorKind::ImplicitEuler, 1e-3);
  sim::State s = spring_test::one_spring(o, kRest);
  s.v[1] = {0, 0.5, -0.3};
  auto integ = sim::make_integrator(sc.integrator);
  for (int i = 0; i < 50; ++i) {
    const double x_before = s.x[1].x;
    sim::IntegratorStats st;
    integ->advance(sc, s, &st);
    ASSERT_TRUE(sim::finite(s.x[1]) && sim::finite(s.v[1])) << i;
    ASSERT_LE(st.residual, 1e-12) << i;
    ASSERT_LE(st.iterations, 5) << i;  // a 3 x 3 SPD system
    if (i == 0) {
      EXPECT_GT(s.x[1].x, x_before);  // pushed apart
    }
  }
}

// (e, many particles) A sheet squeezed to half its rest size: the unclamped linearisation is
// indefinite (checked on the dense finite-difference system), the clamped CG still converges to its
// tolerance within the iteration limit every step and everything stays finite.
TEST(Integrator, CompressedSheetConverges) {
  sim::Scene sc = scene_for(IntegratorKind::ImplicitEuler, 1e-3, {0, 0, -9.81});
  sc.integrator.cg_tolerance = 1e-8;
  sc.integrator.cg_max_iterations = 200;
  sim::State s = spring_test::sheet(6, 6, 0.01, 1e-3, 400, 0.02, 0.5, 0.2);
  {
    const DenseSystem ds = dense_linearised_system(sc, s);
    const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (ds.A + ds.A.transpose())).eigenvalues()[0];
    std::printf("[compressed sheet] smallest eigenvalue of the unclamped system: %.3e\n", lmin);
    EXPECT_LT(lmin, 0);
  }
  auto integ = sim::make_integrator(sc.integrator);
  int max_it = 0;
  for (int i = 0; i < 200; ++i) {
    sim::IntegratorStats st;
    integ->advance(sc, s, &st);
    ASSERT_LE(st.residual, 1e-8) << "step " << i;
    max_it = std::max(max_it, st.iterations);
    for (size_t p = 0; p < s.x.size(); ++p) ASSERT_TRUE(sim::finite(s.x[p]) && sim::finite(s.v[p])) << p;
  }
  std::printf("[compressed sheet] max CG iterations %d\n", max_it);
  EXPECT_LT(max_it, 200);
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

sim::State busy_state() {
  sim::State s = spring_test::sheet(6, 5, 0.01, 1e-3, 60, 0.03, 1.05, 0.4);
  sim::ToolState t;
  t.position = {0.03, 0.05, 0.0};
  t.velocity = {0.05, 0.0, 0.02};
  s.tools.push_back(t);
  sim::AnchorSpring a;
  a.particle = 27;
  a.tool = 0;
  a.stiffness = 100;
  a.damping = 0.2;
  s.anchors.push_back(a);
  return s;
}

// (f) Determinism: the same run twice (fresh integrators) gives identical bits, and a fresh
// integrator taking over mid-run (as after a checkpoint restore) gives the same bits as the one that
// kept running (no integrator keeps hidden state; the CG warm start is State::warm_dv).
TEST(Integrator, BitForBitDeterministic) {
  for (IntegratorKind kind : kAll) {
    sim::Scene sc = scene_for(kind, 1e-3, {0, 0, -9.81}, 5);
    sc.integrator.cg_tolerance = 1e-6;
    sc.integrator.cg_max_iterations = 50;
    auto run = [&](sim::State& s, sim::Integrator& integ, int steps) {
      for (int i = 0; i < steps; ++i) {
        s.tools[0].position += s.tools[0].velocity * sc.dt;
        integ.advance(sc, s, nullptr);
      }
    };
    sim::State a = busy_state(), b = busy_state();
    auto ia = sim::make_integrator(sc.integrator), ib = sim::make_integrator(sc.integrator);
    run(a, *ia, 150);
    run(b, *ib, 150);
    EXPECT_TRUE(same_bits(a.x, b.x)) << kind_name(kind);
    EXPECT_TRUE(same_bits(a.v, b.v)) << kind_name(kind);
    EXPECT_TRUE(same_bits(a.warm_dv, b.warm_dv)) << kind_name(kind);
    EXPECT_TRUE(same_bits(a.warm_dv_prev, b.warm_dv_prev)) << kind_name(kind);
    sim::State c = a;
    auto ic = sim::make_integrator(sc.integrator);
    run(a, *ia, 100);
    run(c, *ic, 100);
    EXPECT_TRUE(same_bits(a.x, c.x)) << kind_name(kind) << " (fresh integrator mid-run)";
    EXPECT_TRUE(same_bits(a.v, c.v)) << kind_name(kind) << " (fresh integrator mid-run)";
    EXPECT_TRUE(same_bits(a.warm_dv, c.warm_dv)) << kind_name(kind) << " (fresh integrator mid-run)";
    EXPECT_TRUE(same_bits(a.warm_dv_prev, c.warm_dv_prev)) << kind_name(kind) << " (fresh integrator mid-run)";
    // The run did something: particles moved far beyond rounding.
    const sim::State s0 = busy_state();
    double moved = 0;
    for (size_t i = 0; i < a.x.size(); ++i) moved = std::max(moved, norm(a.x[i] - s0.x[i]));
    EXPECT_GT(moved, 1e-3) << kind_name(kind);
  }
}

// The implicit solver's warm start is the extrapolation 2 warm_dv - warm_dv_prev of the last two
// solutions: after a step warm_dv_prev holds the previous warm_dv bit for bit; a state without
// warm_dv_prev (a format-3 checkpoint) steps exactly as one whose warm_dv_prev equals warm_dv; and
// on a moving sheet the extrapolation takes fewer CG iterations than the plain last solution.
TEST(Integrator, ImplicitWarmStartExtrapolatesTheLastTwoSolutions) {
  sim::Scene sc = scene_for(IntegratorKind::ImplicitEuler, 1e-3, {0, 0, -9.81}, 5);
  sc.integrator.cg_tolerance = 1e-6;
  sc.integrator.cg_max_iterations = 200;
  auto step = [&](sim::State& s, sim::Integrator& integ) {
    s.tools[0].position += s.tools[0].velocity * sc.dt;
    sim::IntegratorStats st;
    integ.advance(sc, s, &st);
    return st.iterations;
  };
  sim::State s = busy_state();
  auto integ = sim::make_integrator(sc.integrator);
  for (int i = 0; i < 40; ++i) step(s, *integ);
  const std::vector<sim::Vec3> last = s.warm_dv;
  step(s, *integ);
  EXPECT_TRUE(same_bits(s.warm_dv_prev, last));
  EXPECT_FALSE(same_bits(s.warm_dv, last));

  sim::State a = s, b = s;
  a.warm_dv_prev.clear();
  b.warm_dv_prev = b.warm_dv;
  auto ia = sim::make_integrator(sc.integrator), ib = sim::make_integrator(sc.integrator);
  step(a, *ia);
  step(b, *ib);
  EXPECT_TRUE(same_bits(a.x, b.x));
  EXPECT_TRUE(same_bits(a.warm_dv, b.warm_dv));
  EXPECT_TRUE(same_bits(a.warm_dv_prev, b.warm_dv_prev));

  // Iterations over 200 steps of the dragged sheet: extrapolated (as the solver does) against the
  // last solution alone (warm_dv_prev reset to warm_dv before every step: 2 w - w = w exactly).
  sim::State e = busy_state(), p = busy_state();
  auto ie = sim::make_integrator(sc.integrator), ip = sim::make_integrator(sc.integrator);
  long it_e = 0, it_p = 0;
  for (int i = 0; i < 200; ++i) {
    it_e += step(e, *ie);
    p.warm_dv_prev = p.warm_dv;
    it_p += step(p, *ip);
  }
  std::printf("[warm start] CG iterations over 200 steps: extrapolated %ld, last solution %ld\n", it_e, it_p);
  EXPECT_LT(it_e, it_p);
}

// XPBD anchor: a single free particle on a stiff damped anchor to a tool held still ends at the tool
// point (zero rest length), and pinned particles never move under any integrator.
TEST(Integrator, AnchorPullsToToolAndPinnedStay) {
  for (IntegratorKind kind : kAll) {
    const sim::Scene sc = scene_for(kind, 1e-3, {0, 0, -9.81}, 10);
    sim::State s;
    spring_test::add_particle(s, {0, 0, 0}, 1e-3, true);
    spring_test::add_particle(s, {0.01, 0, 0}, 1e-3, false);
    spring_test::add_link(s, 0, 1, 0.01, 5, 0.01);
    sim::ToolState t;
    t.position = {0.01, 0.0, 0.02};
    s.tools.push_back(t);
    sim::AnchorSpring a;
    a.particle = 1;
    a.stiffness = 10;
    a.damping = 0.05;
    s.anchors.push_back(a);
    auto integ = sim::make_integrator(sc.integrator);
    for (int i = 0; i < 3000; ++i) integ->advance(sc, s, nullptr);
    EXPECT_EQ(s.x[0], Vec3{}) << kind_name(kind);
    // Equilibrium: anchor force k_a (t - x) + link force + weight = 0. Solve it by Newton in the
    // x-z plane for the reference.
    double px = 0.01, pz = 0.02;
    for (int it = 0; it < 50; ++it) {
      auto F = [&](double X, double Z, double* fx, double* fz) {
        const double l = std::sqrt(X * X + Z * Z);
        const double mag = 5 * (l - 0.01);
        *fx = 10 * (0.01 - X) - mag * X / l;
        *fz = 10 * (0.02 - Z) - mag * Z / l - 1e-3 * 9.81;
      };
      double fx, fz, fx1, fz1, fx2, fz2;
      const double e = 1e-9;
      F(px, pz, &fx, &fz);
      F(px + e, pz, &fx1, &fz1);
      F(px, pz + e, &fx2, &fz2);
      const double j11 = (fx1 - fx) / e, j21 = (fz1 - fz) / e, j12 = (fx2 - fx) / e, j22 = (fz2 - fz) / e;
      const double det = j11 * j22 - j12 * j21;
      px -= (j22 * fx - j12 * fz) / det;
      pz -= (-j21 * fx + j11 * fz) / det;
    }
    const double tol = kind == IntegratorKind::Xpbd ? 1e-6 : 1e-9;  // m (XPBD: O(h^2 k/m) bias)
    std::printf("[anchor] %-10s |x - x_eq| = %.3e m\n", kind_name(kind).c_str(), std::hypot(s.x[1].x - px, s.x[1].z - pz));
    EXPECT_NEAR(s.x[1].x, px, tol) << kind_name(kind);
    EXPECT_NEAR(s.x[1].z, pz, tol) << kind_name(kind);
    EXPECT_NEAR(s.x[1].y, 0, 1e-15) << kind_name(kind);
  }
}

}  // namespace
