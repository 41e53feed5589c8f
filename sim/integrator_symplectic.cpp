#include "sim/forces.hpp"
#include "sim/integrator.hpp"

namespace sim {

namespace {
class SymplecticEuler final : public Integrator {
 public:
  void advance(const Scene& sc, State& s, IntegratorStats* stats, const ForceTerms* terms) override {
    accumulate_forces(sc, s, s.x, s.v, f_);
    if (terms) add_term_forces(*terms, s.v, s.inv_mass, sc.dt, f_);
    const double dt = sc.dt;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (s.inv_mass[i] == 0) { s.v[i] = {}; continue; }
      s.v[i] += f_[i] * (dt * s.inv_mass[i]);
      s.x[i] += s.v[i] * dt;
    }
    if (stats) *stats = {};
  }

 private:
  std::vector<Vec3> f_;  // scratch, not state
};
}  // namespace

std::unique_ptr<Integrator> make_symplectic_euler() { return std::make_unique<SymplecticEuler>(); }

std::unique_ptr<Integrator> make_integrator(const IntegratorParams& p) {
  switch (p.kind) {
    case IntegratorKind::SymplecticEuler: return make_symplectic_euler();
    case IntegratorKind::ImplicitEuler: return make_implicit_euler(p);
    case IntegratorKind::Xpbd: return make_xpbd(p);
  }
  return make_symplectic_euler();
}

}  // namespace sim
