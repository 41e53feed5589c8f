// Time integrators (selected per scene, IntegratorParams). Each advances particle positions and
// velocities by exactly one dt under sim/forces.hpp's model; pinned particles (inv_mass 0) stay.
//  - symplectic Euler: v += dt M^-1 f(x, v); x += dt v. Explicit: stable only for dt < 2 / omega_max.
//  - implicit Euler: one Newton step of backward Euler, linearised (Baraff & Witkin 1998), solved by
//    Jacobi-preconditioned conjugate gradient (integrator_implicit.cpp); compressed springs use a clamped (positive semi-definite) Hessian.
//  - XPBD: substeps with compliant distance constraints (Macklin et al. 2016, 2019).
#pragma once
#include <memory>

#include "sim/force_terms.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace sim {

class Parallel;

struct IntegratorStats {
  int iterations = 0;     // CG iterations (implicit) or constraint sweeps (XPBD)
  double residual = 0;    // CG residual reached relative to max(|b|, |dt M g|), the stop rule's scale (implicit)
  bool capped = false;    // CG stopped at its iteration cap without reaching the tolerance
  int threads = 0;        // threads the step ran on (implicit Euler: 1 or 2, the same bits; not state)
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  // `terms`: bending and contact forces of this step (sim/force_terms.hpp), computed at the state
  // the step starts from; nullptr: links, gravity and anchors only.
  virtual void advance(const Scene& sc, State& s, IntegratorStats* stats, const ForceTerms* terms = nullptr) = 0;
  // Threads the step runs on (implicit Euler, sim/parallel.hpp: 1 or 2; the bits do not depend on
  // it); 0 before the first step or for a single-threaded integrator.
  virtual int threads() const { return 0; }
  // The integrator's fork/join (for the per-limb force terms, sim/bending.hpp), nullptr if none.
  virtual Parallel* parallel() { return nullptr; }
};

std::unique_ptr<Integrator> make_integrator(const IntegratorParams& p);

// Individual constructors (integrator_*.cpp).
std::unique_ptr<Integrator> make_symplectic_euler();
std::unique_ptr<Integrator> make_implicit_euler(const IntegratorParams& p);
std::unique_ptr<Integrator> make_xpbd(const IntegratorParams& p);

}  // namespace sim
