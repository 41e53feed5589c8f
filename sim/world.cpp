#include "sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <chrono>

#include "sim/bending.hpp"
#include "sim/contact.hpp"
#include "sim/forces.hpp"
#include "sim/material.hpp"
#include "sim/error.hpp"
#include "sim/serialize.hpp"
#include "sim/skinning.hpp"
#include "sim/split_join.hpp"

namespace sim {

int64_t step_end_time_us(double dt, int64_t k) {
  double dt_us = dt * 1e6;
  const double r = std::nearbyint(dt_us);
  if (std::fabs(dt_us - r) < 1e-6) dt_us = r;  // 1e-3 s is 1000 us exactly, not 1000.0000000000001
  return static_cast<int64_t>(std::floor(static_cast<double>(k + 1) * dt_us));
}

World::World(std::shared_ptr<const Scene> scene) : World(Model::compile(std::move(scene))) {}

World::World(std::shared_ptr<const Model> model)
    : model_(std::move(model)), state_(model_->initial_state()), integrator_(make_integrator(scene().integrator)) {}

World::World(std::shared_ptr<const Model> model, State restored)
    : model_(std::move(model)), integrator_(make_integrator(scene().integrator)) {
  const Scene& sc = scene();
  const State& init = model_->initial_state();
  if (restored.x.size() != model_->particle_count() || restored.tools.size() != sc.tools.size() ||
      restored.meshes.size() != init.meshes.size())
    throw InputError(sc.path, "checkpoint", "the restored state does not belong to this scene (" +
                                                std::to_string(restored.x.size()) + " particles, " +
                                                std::to_string(restored.tools.size()) + " tools; scene has " +
                                                std::to_string(model_->particle_count()) + " particles, " +
                                                std::to_string(sc.tools.size()) + " tools)");
  state_ = std::move(restored);
}

double World::mechanical_energy() const {
  return mechanical_energy(bending_energy(state_, integrator_->parallel()));
}

double World::mechanical_energy(double bending) const {
  const Scene& sc = scene();
  const std::vector<double>& radius = model_->particle_radius();
  double table = 0;  // the table penalty's energy (sim/tissue_contact.hpp)
  if (sc.contact.present && sc.table.present)
    for (size_t i = 0; i < state_.x.size(); ++i) {
      if (!(state_.inv_mass[i] > 0)) continue;
      const double depth = (sc.table.height + radius[i] + sc.contact.margin) - state_.x[i].z;
      if (depth > 0) table += 0.5 * sc.contact.table_stiffness * depth * depth;
    }
  return (((kinetic_energy(state_) + gravity_energy(sc, state_)) + elastic_energy(state_)) + bending) + table;
}

StepResult World::step(const InputFrame& frame) {
  StepResult r;
  if (stopped_) {
    r.stable = false;
    r.stability.stable = false;
    r.stability.reason = "the simulation was stopped by an earlier instability";
    return r;
  }
  const Scene& sc = scene();
  const ToolContext ctx = tool_context();
  r.samples = apply_input(ctx, state_, frame, r.events);
  FireRequest fire;
  if (update_tools(ctx, state_, r.events, &fire)) on_fire(fire, r);
  // Energy check on every 10th step (both energies within the step: no history outside the state).
  // XPBD is left out: it takes hinges and contacts as constraints linearised at the step start,
  // which is not energy-consistent at first contact (a false alarm, not a runaway).
  const bool check_energy = sc.stability.energy_check && state_.step % 10 == 0 &&
                            sc.integrator.kind != IntegratorKind::Xpbd;
  bool driven = false;  // pinned particles moved from outside (kinematic work, as a tool's)
  if (check_energy)
    for (size_t i = 0; i < state_.x.size() && !driven; ++i) driven = state_.inv_mass[i] == 0 && norm2(state_.v[i]) > 0;
  const size_t anchors0 = state_.anchors.size();
  const uint64_t topo0 = state_.topology_version;

  // Force terms at the state the step starts from: hinges, then contact (table included when the
  // scene declares contact; otherwise the table is the old post-step projection).
  // The hinge stencils replace last step's in place (no clear: sim/bending.hpp), and give the
  // hinges' energy for the energy check from the same angles (bit-identical to bending_energy()).
  terms_.table.clear();
  terms_.table_z.clear();
  Parallel* par = integrator_->parallel();  // the implicit integrator's worker (sim/parallel.hpp), or none
  double e_bending = 0;
  bending_terms_replace(state_, terms_, par, check_energy ? &e_bending : nullptr);
  const double e0 = check_energy ? mechanical_energy(e_bending) : 0.0;
  if (sc.contact.present) {
    const auto c0 = std::chrono::steady_clock::now();
    contact_.terms(sc, state_, model_->particle_radius(), model_->particle_limb(), terms_, &r.contact,
                   &model_->initial_state().x, par);
    r.timings.contact_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - c0).count();
  }
  integrator_->advance(sc, state_, &r.integrator, &terms_);
  if (!sc.contact.present) resolve_table_contact(sc, model_->particle_radius(), state_);
  // A tool collider that pushes a particle does work even when the contact's velocity impulse (the
  // tool force) is zero: a forceps jaw that opens or closes sweeps particles out of its capsule by
  // position, and the tool's rotation within the step is not in the relative velocity.
  const bool tool_pushed = resolve_tool_contacts(ctx, state_) > 0;
  r.stability = check_stability(sc, state_, par);
  r.stability.cg_capped = r.integrator.capped;
  if (check_energy && r.stability.stable) {
    // Without tool work (no grasp, no tool moved a particle, no firing) the energy may not grow.
    bool tool_moved = tool_pushed;
    for (const ToolState& t : state_.tools) tool_moved = tool_moved || norm2(t.force) > 0;
    const double e1 = mechanical_energy();
    if (anchors0 == 0 && state_.anchors.empty() && !tool_moved && !driven && topo0 == state_.topology_version &&
        e1 - e0 > 0.01 * energy_scale()) {
      r.stability.stable = false;
      r.stability.reason = "mechanical energy grew without work from a tool";
      r.stability.value = (e1 - e0) / energy_scale();
      r.stability.remedy = r.integrator.capped ? "the implicit solver stopped at its iteration cap: raise "
                                                 "integrator.cg_max_iterations or lower dt_s"
                                               : "lower dt_s, or use the implicit_euler integrator";
    }
  }
  ++state_.step;
  if (!r.stability.stable) {
    stopped_ = true;
    r.stable = false;
    r.events.push_back({state_.step - 1, InstabilityEvent{r.stability.reason, r.stability.particles,
                                                          event_round(r.stability.value, kEventValueSteps),
                                                          r.stability.remedy}});
  }
  return r;
}

void World::on_fire(const FireRequest& fire, StepResult& out) {
  Events& ev = out.events;
  // Split then join in this very step (paper 5.2: no intermediate result). Forks deeper than the
  // limbs cut at most L - 1 layers (the last cut layer needs a partially split quad after it).
  const std::vector<LimbLayout>& limbs = model_->limbs();
  FireRequest f = fire;
  int requested = -1;
  if (f.limb_a >= 0 && f.limb_b >= 0 && static_cast<size_t>(f.limb_a) < limbs.size() &&
      static_cast<size_t>(f.limb_b) < limbs.size()) {
    const int max_lc = std::min(limbs[f.limb_a].layers, limbs[f.limb_b].layers) - 1;
    if (f.layers_cut > max_lc) {
      requested = f.layers_cut;
      f.layers_cut = max_lc;
    }
  }
  const SplitJoinOptions opt;
  try {
    const SplitJoinResult r = split_and_join(state_, limbs, f, opt);
    for (Event& e : split_join_events(state_.step, f, r, opt, requested)) ev.push_back(std::move(e));
    out.timings.split_us = r.split_us;
    out.timings.join_us = r.join_us;
  } catch (const std::invalid_argument& e) {  // checked before anything changed
    ev.push_back({state_.step, SplitRejectedEvent{e.what(), f.layers_cut, f.jc_a, f.jc_b}});
  }
}

uint64_t World::hash() const { return state_hash(state_); }

void World::skinned_vertices(size_t limb, std::vector<Vec3>& out) const { skin(state_, state_.meshes.at(limb), out); }

}  // namespace sim
