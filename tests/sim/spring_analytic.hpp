// Test helpers for the integrator tests: the closed-form damped oscillator and tiny hand-built
// scenes/states (no scene file). Tests only, so std:: transcendentals are allowed here.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace spring_test {

// m u'' = -k u - c u', u = x - L0, underdamped (zeta < 1), u(0) = u0, u'(0) = v0.
struct DampedOscillator {
  double m = 1, k = 1, c = 0, u0 = 0, v0 = 0;
  double omega0() const { return std::sqrt(k / m); }
  double zeta() const { return c / (2.0 * std::sqrt(k * m)); }
  double omega_d() const { return omega0() * std::sqrt(1.0 - zeta() * zeta()); }
  double u(double t) const {
    const double s = zeta() * omega0(), wd = omega_d();
    const double b = (v0 + s * u0) / wd;
    return std::exp(-s * t) * (u0 * std::cos(wd * t) + b * std::sin(wd * t));
  }
  double du(double t) const {
    const double s = zeta() * omega0(), wd = omega_d();
    const double b = (v0 + s * u0) / wd;
    const double e = std::exp(-s * t);
    return e * ((b * wd - s * u0) * std::cos(wd * t) - (u0 * wd + s * b) * std::sin(wd * t));
  }
};

inline sim::Scene make_scene(sim::IntegratorKind kind, double dt, sim::Vec3 gravity = {}) {
  sim::Scene sc;
  sc.dt = dt;
  sc.gravity = gravity;
  sc.integrator.kind = kind;
  return sc;
}

inline uint32_t add_particle(sim::State& s, sim::Vec3 x, double mass, bool pinned, sim::Vec3 v = {}) {
  s.x.push_back(x);
  s.v.push_back(v);
  s.mass.push_back(mass);
  s.inv_mass.push_back(pinned ? 0.0 : 1.0 / mass);
  s.warm_dv.push_back({});
  s.warm_dv_prev.push_back({});
  return static_cast<uint32_t>(s.x.size() - 1);
}

inline void add_link(sim::State& s, uint32_t a, uint32_t b, double rest, double k, double c) {
  sim::Link l;
  l.a = a;
  l.b = b;
  l.rest = rest;
  l.stiffness = k;
  l.damping = c;
  s.links.push_back(l);
  ++s.topology_version;
}

// Particle 0 pinned at the origin, particle 1 free at (L0 + u0, 0, 0) with velocity (v0, 0, 0).
inline sim::State one_spring(const DampedOscillator& o, double rest) {
  sim::State s;
  add_particle(s, {0, 0, 0}, o.m, true);
  add_particle(s, {rest + o.u0, 0, 0}, o.m, false, {o.v0, 0, 0});
  add_link(s, 0, 1, rest, o.k, o.c);
  return s;
}

// Vertical chain: particle 0 pinned at z = 0, particles 1..n hang below at rest spacing.
inline sim::State hanging_chain(int n, double mass, double rest, double k, double c) {
  sim::State s;
  add_particle(s, {0, 0, 0}, mass, true);
  for (int i = 1; i <= n; ++i) {
    add_particle(s, {0, 0, -rest * i}, mass, false);
    add_link(s, static_cast<uint32_t>(i - 1), static_cast<uint32_t>(i), rest, k, c);
  }
  return s;
}

// A small sheet of nx x ny particles in the x-y plane (spacing h) with stretch, shear and bend
// links, the first row pinned. `scale` multiplies the initial positions (rest lengths stay those of
// the unscaled sheet), `wobble` adds a deterministic out-of-plane displacement.
inline sim::State sheet(int nx, int ny, double h, double mass, double k, double c, double scale, double wobble) {
  sim::State s;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double z = wobble * std::sin(1.3 * i + 0.7 * j) * h;
      add_particle(s, {scale * h * i, scale * h * j, z}, mass, j == 0);
    }
  auto id = [&](int i, int j) { return static_cast<uint32_t>(j * nx + i); };
  auto link = [&](int i0, int j0, int i1, int j1, double kk) {
    const double dx = h * (i1 - i0), dy = h * (j1 - j0);
    add_link(s, id(i0, j0), id(i1, j1), std::sqrt(dx * dx + dy * dy), kk, c);
  };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (i + 1 < nx) link(i, j, i + 1, j, k);
      if (j + 1 < ny) link(i, j, i, j + 1, k);
      if (i + 1 < nx && j + 1 < ny) link(i, j, i + 1, j + 1, 0.5 * k);
      if (i > 0 && j + 1 < ny) link(i, j, i - 1, j + 1, 0.5 * k);
      if (i + 2 < nx) link(i, j, i + 2, j, 0.2 * k);
      if (j + 2 < ny) link(i, j, i, j + 2, 0.2 * k);
    }
  return s;
}

}  // namespace spring_test
