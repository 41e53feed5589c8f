// The energy check of World::step (issue 12, stability.energy_check): on every 10th step, the
// mechanical energy may not grow by more than 1 % of m g L in the step unless a tool did work (a
// grasp, a tool force, a tool collider that moved a particle, a fire, a driven pinned particle).
// Two constructed cases: an unstable explicit integration that must stop with the instability
// event and its message, and a forceps jaw opening into the wall (it moves particles, so the energy
// grows by far more than 1 % of m g L in a checked step) that must not stop.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "sim/scene.hpp"
#include "sim/tool_geometry.hpp"
#include "sim/world.hpp"

namespace {

using nlohmann::json;
using sim::Vec3;

constexpr const char* kReason = "mechanical energy grew without work from a tool";

// One limb (a generated tube along +x, radius 15 mm, 20 x 20 particles, 25 g, layer 19 pinned),
// springs without damping, no table, no tissue contact, a forceps; energy check on and every other
// stop as loose as the schema allows, so that only the energy check can stop the run.
json scene(const char* integrator, double dt, double gravity_z) {
  json limb = {{"name", "A"},
               {"mesh", {{"tube", {{"length_mm", 120}, {"diameter_mm", 30}, {"around", 40}, {"along", 40}}}}},
               {"position_mm", {0, 0, 17}},
               {"orientation_wxyz", {0.5, 0.5, 0.5, 0.5}},
               {"grid", {{"layers", 20}, {"particles_per_layer", 20}, {"rings", 2}}},
               {"mass_g", 25},
               {"stretch", {{"stiffness_N_per_m", 10}, {"damping_N_s_per_m", 0}}},
               {"bend", {{"stiffness_N_per_m", 2}, {"damping_N_s_per_m", 0}}},
               {"pinned_layers", {19}},
               {"antimesenteric_index", 15},
               {"particle_radius_mm", 2}};
  return {{"staplesim_scene", 1},
          {"name", "energy_check_test"},
          {"dt_s", dt},
          {"integrator", {{"type", integrator}}},
          {"gravity_mm_s2", {0, 0, gravity_z}},
          {"stability", {{"max_speed_mm_s", 1e9}, {"max_stretch", 1e6}, {"max_strain", 0}, {"energy_check", true}}},
          {"device", {{"rate_hz", 1000}, {"workspace_mm", {{"min", {-250, -200, -50}}, {"max", {250, 200, 250}}}}}},
          {"limbs", {limb}},
          {"tools",
           {{{"name", "forceps"}, {"kind", "forceps"}, {"length_mm", 20}, {"width_mm", 4},
             {"grasp_stiffness_N_per_m", 20}, {"grasp_damping_N_s_per_m", 0.02}, {"start_position_mm", {-60, 0, 80}}}}}};
}

std::shared_ptr<const sim::Scene> make(const json& j) {
  return std::make_shared<const sim::Scene>(sim::parse_scene(j.dump(), "energy_check_test.json", "."));
}

const sim::InstabilityEvent* instability(const sim::Events& ev) {
  for (const sim::Event& e : ev)
    if (const auto* i = e.as<sim::InstabilityEvent>()) return i;
  return nullptr;
}

}  // namespace

// Symplectic Euler at dt = 3 ms on links of 10 N/m and 62.5 mg particles (omega_max ~ 1e3 rad/s:
// stable only below ~2 ms): the hanging limb's top mode grows several-fold per step. No tool
// touches it, so the first checked step whose growth exceeds 1 % of m g L stops the run with the
// instability event, the reason and the remedy; later steps are refused.
TEST(EnergyCheck, UnstableIntegrationStopsWithTheEvent) {
  sim::World w(make(scene("symplectic_euler", 0.003, -9810)));
  const double scale = w.energy_scale();
  ASSERT_GT(scale, 0);
  int64_t stop = -1;
  const sim::InstabilityEvent* ev = nullptr;
  sim::StepResult r;
  for (int k = 0; k < 200 && stop < 0; ++k) {
    const double e0 = w.mechanical_energy();
    const int64_t step = w.step_count();
    r = w.step(sim::InputFrame{});
    const double growth = (w.mechanical_energy() - e0) / scale;
    if (r.stable) {
      // A checked step that passed grew by at most 1 % of m g L.
      if (step % 10 == 0) {
        ASSERT_LE(growth, 0.01) << "step " << step;
      }
      continue;
    }
    stop = step;
    ev = instability(r.events);
    std::printf("[energy] symplectic Euler at dt 3 ms: stopped at step %lld, growth %.3g m g L in the step\n",
                static_cast<long long>(step), growth);
    EXPECT_GT(growth, 0.01);
    EXPECT_NEAR(r.stability.value, growth, 1e-9 * std::max(1.0, growth));
  }
  ASSERT_GE(stop, 0) << "the unstable run never stopped";
  EXPECT_EQ(stop % 10, 0);  // only checked steps can stop on energy
  EXPECT_GT(stop, 0);       // it starts at rest: the first check passes
  EXPECT_EQ(r.stability.reason, kReason);
  EXPECT_EQ(r.stability.remedy, "lower dt_s, or use the implicit_euler integrator");
  ASSERT_NE(ev, nullptr);
  EXPECT_EQ(ev->reason, kReason);
  EXPECT_EQ(ev->remedy, r.stability.remedy);
  EXPECT_GT(ev->value, 0.01);
  EXPECT_TRUE(w.stopped());
  const sim::StepResult again = w.step(sim::InputFrame{});
  EXPECT_FALSE(again.stable);
  EXPECT_EQ(again.stability.reason, "the simulation was stopped by an earlier instability");

  // The same limb with the energy check off runs on through that step.
  json off = scene("symplectic_euler", 0.003, -9810);
  off["stability"]["energy_check"] = false;
  sim::World w2(make(off));
  for (int64_t k = 0; k <= stop; ++k) ASSERT_TRUE(w2.step(sim::InputFrame{}).stable) << k;
}

// A forceps, jaws closed, lies 0.5 mm above the top of the wall along the limb; at a checked step
// its jaws open in one sample: the lower jaw swings 15 degrees down into the wall and pushes the
// particles under it out of its capsule. That step the energy grows by far more than 1 % of m g L
// (tiny gravity: m g L is small), and the run goes on: the jaw did work. The push is a tool force
// (the tissue pushes the jaw back up).
TEST(EnergyCheck, ToolWorkDoesNotStop) {
  sim::World w(make(scene("implicit_euler", 0.001, -1)));
  const double scale = w.energy_scale();
  const sim::LimbLayout& lay = w.limbs()[0];
  // The top of the tube: the particle of layer 6 highest above the axis.
  uint32_t top = lay.particle(6, 0);
  for (int j = 0; j < lay.per_layer; ++j)
    if (w.state().x[lay.particle(6, j)].z > w.state().x[top].z) top = lay.particle(6, j);
  const Vec3 xt = w.state().x[top];
  const double clear = sim::kForcepsJawRadius + 0.002 + 0.0005;  // jaw + particle radius + 0.5 mm
  // Hinge 4 mm before the particle along the axis, so the distal 16 mm of the jaw lie over the wall.
  sim::HapticSample smp;
  smp.tool = "forceps";
  smp.position_mm = Vec3{xt.x - 0.004, xt.y, xt.z + clear} * 1e3;
  smp.jaw = 0;
  auto step_with = [&](double jaw) {
    smp.device_time_us = sim::step_end_time_us(w.scene().dt, w.step_count());
    smp.jaw = jaw;
    sim::InputFrame f;
    f.samples = {smp};
    return w.step(f);
  };
  // Place it (the first sample places a tool) and hold it until the next checked step.
  do {
    const sim::StepResult r = step_with(0);
    ASSERT_TRUE(r.stable) << r.stability.reason;
    ASSERT_TRUE(w.state().anchors.empty());  // nothing between the closed jaws
  } while (w.step_count() % 10 != 0);
  const double e0 = w.mechanical_energy();
  const sim::StepResult r = step_with(1);
  const double growth = (w.mechanical_energy() - e0) / scale;
  const Vec3 f = w.state().tools[0].force;
  std::printf("[energy] forceps jaw opening into the wall: growth %.3g m g L in the checked step %lld, tool force "
              "(%.4g, %.4g, %.4g) N\n", growth, static_cast<long long>(w.step_count() - 1), f.x, f.y, f.z);
  EXPECT_TRUE(r.stable) << r.stability.reason;
  EXPECT_EQ(instability(r.events), nullptr);
  EXPECT_GT(growth, 0.01);  // without the tool's work this step would have stopped the run
  EXPECT_GT(f.z, 0);        // the wall pushes the lower jaw back up
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(step_with(1).stable) << k;
}
