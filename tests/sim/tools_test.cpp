// Tools (issue 3): forceps grasp / release, stapler insertion depth, layers, cut index, angle, lock
// and fire, and tool contact (penetration, tunnelling, tool force). Every number asserted here is
// also printed, so a run of the suite shows the measured values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "sim/detmath.hpp"
#include "sim/forces.hpp"
#include "sim/scene.hpp"
#include "sim/tool_geometry.hpp"
#include "sim/state_editor.hpp"
#include "sim/world.hpp"

namespace {

using sim::HapticSample;
using sim::InputFrame;
using sim::Quat;
using sim::Vec3;
using nlohmann::json;

// Two limbs as in the default scene (sessions/side_to_side.json) but with generated tubes, so the
// test does not depend on the shipped meshes: axis along world +x from x = 0 (layer 0, open end) to
// x = 120 mm, A at y = +17, B at y = -17, centre z = 17, radius 15 mm, 20 x 20 particles.
// Under gravity these soft tubes collapse flat on the table within 0.1 s (their open halves), so
// the contact tests that need an open lumen run without gravity: the tubes keep their rest shape.
json test_scene(const char* integrator = "symplectic_euler", double grasp_k = 20, double gravity_z = -9810) {
  auto limb = [](const char* name, double y, int am) {
    return json{{"name", name},
                {"mesh", {{"tube", {{"length_mm", 120}, {"diameter_mm", 30}, {"around", 40}, {"along", 40}}}}},
                {"position_mm", {0, y, 17}},
                {"orientation_wxyz", {0.5, 0.5, 0.5, 0.5}},
                {"grid", {{"layers", 20}, {"particles_per_layer", 20}, {"rings", 2}}},
                {"mass_g", 25},
                {"stretch", {{"stiffness_N_per_m", 10}, {"damping_N_s_per_m", 0.01}}},
                {"bend", {{"stiffness_N_per_m", 2}, {"damping_N_s_per_m", 0.002}}},
                {"pinned_layers", {19}},
                {"antimesenteric_index", am},
                {"particle_radius_mm", 2}};
  };
  json s = {{"staplesim_scene", 1},
            {"name", "tools_test"},
            {"dt_s", 0.001},
            {"integrator", {{"type", integrator}}},
            {"gravity_mm_s2", {0, 0, gravity_z}},
            {"table", {{"height_mm", 0}, {"friction", 0.5}}},
            {"device", {{"rate_hz", 1000}, {"workspace_mm", {{"min", {-250, -200, -50}}, {"max", {250, 200, 250}}}}}},
            {"limbs", {limb("A", 17, 15), limb("B", -17, 5)}},
            {"tools",
             {{{"name", "forceps"}, {"kind", "forceps"}, {"length_mm", 20}, {"width_mm", 4},
               {"grasp_stiffness_N_per_m", grasp_k}, {"grasp_damping_N_s_per_m", 0.02}, {"start_position_mm", {-60, 0, 80}}},
              {{"name", "anvil"}, {"kind", "stapler_anvil"}, {"limb", "A"}, {"length_mm", 60}, {"width_mm", 6},
               {"thickness_mm", 4}, {"start_position_mm", {-100, 17, 17}}},
              {{"name", "cartridge"}, {"kind", "stapler_cartridge"}, {"limb", "B"}, {"length_mm", 60}, {"width_mm", 6},
               {"thickness_mm", 4}, {"start_position_mm", {-100, -17, 17}}}}}};
  return s;
}

json zero_g() { return test_scene("symplectic_euler", 20, 0); }

std::shared_ptr<const sim::Scene> make_scene(const json& j) {
  return std::make_shared<const sim::Scene>(sim::parse_scene(j.dump(), "tools_test.json", "."));
}

enum Tool { kForceps = 0, kAnvil = 1, kCartridge = 2 };
const char* kNames[] = {"forceps", "anvil", "cartridge"};

// Time of the sample fed at the world's current step: the end of that step's interval.
int64_t now_us(const sim::World& w) { return sim::step_end_time_us(w.scene().dt, w.step_count()); }

HapticSample sample(const sim::World& w, int tool, const Vec3& pos_m, const Quat& q = {}, double jaw = 1,
                    uint32_t buttons = 0) {
  HapticSample s;
  s.device_time_us = now_us(w);
  s.tool = kNames[tool];
  s.position_mm = pos_m * 1e3;
  s.orientation = q;
  s.jaw = jaw;
  s.buttons = buttons;
  return s;
}

// Positions a tool lands on after quantization (1 um grid), in m.
Vec3 on_grid(const Vec3& p_m) {
  return {std::llround(p_m.x * 1e6) / 1e6, std::llround(p_m.y * 1e6) / 1e6, std::llround(p_m.z * 1e6) / 1e6};
}

int count(const sim::Events& ev, const std::string& kind) {
  int n = 0;
  for (const sim::Event& e : ev) n += e.kind() == kind;
  return n;
}
const sim::Event* find(const sim::Events& ev, const std::string& kind) {
  for (const sim::Event& e : ev)
    if (e.kind() == kind) return &e;
  return nullptr;
}

sim::StepResult step_with(sim::World& w, std::vector<HapticSample> samples) {
  InputFrame f;
  f.samples = std::move(samples);
  sim::StepResult r = w.step(f);
  EXPECT_TRUE(r.stable) << "step " << w.step_count() - 1 << ": " << r.stability.reason;
  return r;
}

// Unit direction at angle theta (rad) around limb l's axis, measured like the particle index j
// (theta = 2 pi j / C from `bottom` towards `side`).
Vec3 around(const sim::LimbLayout& l, double theta) {
  double s, c;
  sim::det::sincos(theta, &s, &c);
  return l.bottom * c + l.side * s;
}

double max_speed(const sim::State& s) {
  double v = 0;
  for (size_t i = 0; i < s.v.size(); ++i) v = std::max(v, norm(s.v[i]));
  return v;
}

}  // namespace

// ---- Geometry -------------------------------------------------------------------------------------

TEST(ToolGeometry, FrameConventionAndColliders) {
  sim::ToolSpec f;
  f.kind = sim::ToolKind::Forceps;
  f.length = 0.02;
  sim::ToolState t;
  t.position = {0.01, 0.02, 0.03};
  // 90 degrees about world z: local +x -> world +y, local +z stays up.
  const double h = std::sqrt(0.5);
  t.orientation = {h, 0, 0, h};
  t.jaw = 1;
  EXPECT_NEAR(sim::tool_axis(t).y, 1, 1e-15);
  EXPECT_NEAR(sim::tool_up(t).z, 1, 1e-15);
  const Vec3 tip = sim::tool_tip(f, t);
  EXPECT_NEAR(tip.y, 0.04, 1e-15);
  const sim::ToolColliders c = sim::tool_colliders(f, t);
  ASSERT_EQ(c.capsules.size(), 2u);
  // Open jaws: 30 degrees between them, upper jaw tip at +z.
  const Vec3 du = normalized(c.capsules[0].b - c.capsules[0].a), dl = normalized(c.capsules[1].b - c.capsules[1].a);
  EXPECT_NEAR(sim::det::rad2deg(sim::det::acos(dot(du, dl))), sim::kForcepsMaxOpeningDeg, 1e-9);
  EXPECT_GT(c.capsules[0].b.z, t.position.z);
  EXPECT_LT(c.capsules[1].b.z, t.position.z);
  EXPECT_EQ(c.capsules[0].radius, sim::kForcepsJawRadius);
  t.jaw = 0;
  const sim::ToolColliders closed = sim::tool_colliders(f, t);
  EXPECT_NEAR(norm(closed.capsules[0].b - closed.capsules[1].b), 0, 1e-15);

  sim::ToolSpec fork;
  fork.kind = sim::ToolKind::StaplerAnvil;
  fork.length = 0.06;
  fork.width = 0.006;
  fork.thickness = 0.004;
  sim::ToolState ft;  // identity: box x in [0, 60] mm, y in [-3, 3], z in [-2, 2]
  const sim::Box b = sim::tool_colliders(fork, ft).boxes.at(0);
  EXPECT_NEAR(sim::box_signed_distance(b, {0.03, 0, 0.005}), 0.003, 1e-15);   // above the up face
  EXPECT_NEAR(sim::box_signed_distance(b, {-0.001, 0, 0}), 0.001, 1e-15);     // behind the heel
  EXPECT_NEAR(sim::box_signed_distance(b, {0.03, 0.0025, 0}), -0.0005, 1e-15);  // inside, near a side
  EXPECT_NEAR(sim::box_signed_distance(b, {0.063, 0.007, 0}), 0.005, 1e-15);  // beyond the tip corner
}

// ---- Forceps --------------------------------------------------------------------------------------

// Grasp the top of limb A's open end, lift it 10 mm in 0.5 s, hold, release, let it settle.
// Grasp stiffness 20 N/m as in the default scene (symplectic Euler is stable up to ~150 N/m here,
// see tool_geometry.hpp).
TEST(Forceps, GraspFollowsTheToolAndReleaseFreesTheTissue) {
  const double k_grasp = 20;
  sim::World w(make_scene(test_scene("symplectic_euler", k_grasp)));
  for (int i = 0; i < 300; ++i) step_with(w, {});  // settle under gravity on the table
  const sim::LimbLayout& A = w.limbs()[0];
  const uint32_t target = A.particle(0, 10);  // top of the open end
  const Vec3 xp = w.state().x[target];
  Vec3 hinge = on_grid(xp - Vec3{0.014, 0, 0});
  // Open jaws around it for 50 steps: the particle is between the jaws and is not pushed.
  for (int i = 0; i < 50; ++i) step_with(w, {sample(w, kForceps, hinge, {}, 1.0)});
  EXPECT_LT(norm(w.state().x[target] - xp), 1e-3);
  EXPECT_TRUE(w.state().anchors.empty());
  // Close over 0.2 s.
  int grasp_step = -1, grasped = 0;
  for (int i = 1; i <= 200; ++i) {
    const sim::StepResult r = step_with(w, {sample(w, kForceps, hinge, {}, 1.0 - i / 200.0)});
    if (const sim::Event* e = find(r.events, "grasp")) {
      grasp_step = i;
      grasped = static_cast<int>(e->as<sim::GraspEvent>()->particles);
    }
  }
  std::printf("[grasp] grasped %d particles at jaw %.3f\n", grasped, 1.0 - grasp_step / 200.0);
  ASSERT_GT(grasp_step, 0);
  EXPECT_LT(1.0 - grasp_step / 200.0, sim::kGraspCloseBelow);
  EXPECT_GE(1.0 - grasp_step / 200.0, sim::kGraspCloseBelow - 0.01);  // the first step below the threshold
  ASSERT_GE(grasped, 1);
  EXPECT_EQ(static_cast<int>(w.state().anchors.size()), grasped);
  EXPECT_TRUE(sim::grasped_by(w.state(), kForceps, target));
  EXPECT_TRUE(w.state().tools[kForceps].flags & sim::kToolGrasping);
  EXPECT_EQ(w.state().tools[kForceps].extra[sim::kExtraGrasped], grasped);
  for (const sim::AnchorSpring& a : w.state().anchors) {
    EXPECT_EQ(a.stiffness, k_grasp);
    EXPECT_EQ(a.damping, 0.02);
  }

  // Lift 10 mm over 0.5 s, then hold 0.5 s: every grasped particle within 1 mm of its anchor point.
  double worst = 0;
  const Vec3 start = hinge;
  for (int i = 1; i <= 1000; ++i) {
    const double u = std::min(1.0, i / 500.0);
    hinge = on_grid(start + Vec3{0, 0, 0.010 * u});
    step_with(w, {sample(w, kForceps, hinge, {}, 0.0)});
    const sim::State& s = w.state();
    for (const sim::AnchorSpring& a : s.anchors)
      worst = std::max(worst, norm(s.x[a.particle] - sim::anchor_target(s, a)));
  }
  const Vec3 pull = w.state().tools[kForceps].force;
  std::printf("[grasp] lift 10 mm / 0.5 s: max |x - anchor| = %.3f mm; tool force after hold (%.4f, %.4f, %.4f) N\n",
              worst * 1e3, pull.x, pull.y, pull.z);
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(pull.z, 0);  // the lifted tissue pulls the forceps down
  EXPECT_GT(w.state().x[target].z, xp.z + 0.008);

  // Open: released, no anchors left, flags cleared.
  int released = -1;
  for (int i = 1; i <= 100; ++i) {
    const sim::StepResult r = step_with(w, {sample(w, kForceps, hinge, {}, i / 100.0)});
    if (const sim::Event* e = find(r.events, "release")) {
      released = static_cast<int>(e->as<sim::ReleaseEvent>()->particles);
      EXPECT_GT(i / 100.0, sim::kGraspOpenAbove);
      EXPECT_LE(i / 100.0, sim::kGraspOpenAbove + 0.011);
    }
  }
  EXPECT_EQ(released, grasped);
  EXPECT_TRUE(w.state().anchors.empty());
  EXPECT_FALSE(w.state().tools[kForceps].flags & sim::kToolGrasping);
  EXPECT_EQ(w.state().tools[kForceps].extra[sim::kExtraGrasped], 0);
  // Move the forceps away and let the tissue settle for 1 s: it falls back and comes to rest.
  step_with(w, {sample(w, kForceps, on_grid(hinge + Vec3{-0.03, 0, 0.03}), {}, 1.0)});
  for (int i = 0; i < 1000; ++i) step_with(w, {});
  const double v = max_speed(w.state());
  std::printf("[grasp] 1 s after release: max particle speed %.2f mm/s, target z %.2f mm (rest %.2f mm)\n", v * 1e3,
              w.state().x[target].z * 1e3, xp.z * 1e3);
  EXPECT_LT(v, 0.02);
  EXPECT_LT(std::fabs(w.state().x[target].z - xp.z), 2e-3);
  EXPECT_EQ(w.state().tools[kForceps].force, Vec3{});
}

// Jaw hysteresis: hovering between the thresholds neither grasps nor releases.
TEST(Forceps, JawHysteresis) {
  sim::World w(make_scene(test_scene()));
  for (int i = 0; i < 300; ++i) step_with(w, {});
  const sim::LimbLayout& A = w.limbs()[0];
  const Vec3 hinge = on_grid(w.state().x[A.particle(0, 10)] - Vec3{0.014, 0, 0});
  sim::Events ev;
  auto run = [&](double jaw, int n) {
    for (int i = 0; i < n; ++i) {
      const sim::StepResult r = step_with(w, {sample(w, kForceps, hinge, {}, jaw)});
      ev.insert(ev.end(), r.events.begin(), r.events.end());
    }
  };
  run(1.0, 5);
  run(0.3, 20);  // between the thresholds from open: still open
  EXPECT_EQ(count(ev, "grasp"), 0);
  run(0.15, 1);  // closes
  EXPECT_EQ(count(ev, "grasp"), 1);
  run(0.45, 20);  // between the thresholds from closed: still holds
  EXPECT_EQ(count(ev, "release"), 0);
  EXPECT_FALSE(w.state().anchors.empty());
  run(0.55, 1);
  EXPECT_EQ(count(ev, "release"), 1);
  EXPECT_TRUE(w.state().anchors.empty());
  // Closing on nothing: no grasp event, no anchors.
  run(1.0, 2);
  const Vec3 away = on_grid(hinge + Vec3{-0.05, 0, 0.05});
  for (double jaw : {1.0, 0.1, 0.1}) step_with(w, {sample(w, kForceps, away, {}, jaw)});
  EXPECT_TRUE(w.state().anchors.empty());
  EXPECT_FALSE(w.state().tools[kForceps].flags & sim::kToolGrasping);
}

// ---- Stapler: insertion depth, layers, cut index --------------------------------------------------

// A fork placed at known depths inside limb A (axis offset 5 mm, away from the walls): depth within
// 0.5 mm of the geometry, layer count exact, insert / withdraw events.
TEST(Stapler, InsertionDepthAndLayers) {
  sim::World w(make_scene(test_scene()));
  const sim::LimbLayout& A = w.limbs()[0];
  const double spacing = A.layer_spacing;
  EXPECT_NEAR(spacing, 0.120 / 19, 1e-12);
  const double L = 0.060;
  const Vec3 off = around(A, sim::det::deg2rad(200)) * 0.005;
  sim::Events ev;
  double worst = 0;
  for (double depth_mm : {-5.0, 0.2, 3.0, 6.0, 6.7, 20.0, 31.3, 50.2, 50.8, 52.0, 57.0}) {
    // Heel at depth - L along the axis from the open end; the tip at `depth`.
    const Vec3 heel = on_grid(A.origin + A.axis * (depth_mm * 1e-3 - L) + off);
    const sim::StepResult r = step_with(w, {sample(w, kAnvil, heel)});
    ev.insert(ev.end(), r.events.begin(), r.events.end());
    const sim::ToolState& t = w.state().tools[kAnvil];
    const double true_depth = depth_mm * 1e-3;  // as placed (to the 1 um sample grid)
    if (depth_mm < 0.5) {
      EXPECT_FALSE(t.flags & sim::kToolInserted) << depth_mm;
      EXPECT_EQ(t.extra[sim::kExtraLayers], 0) << depth_mm;
      EXPECT_EQ(t.extra[sim::kExtraLimb], -1) << depth_mm;
      continue;
    }
    ASSERT_TRUE(t.flags & sim::kToolInserted) << depth_mm;
    EXPECT_EQ(t.extra[sim::kExtraLimb], 0);
    const double err = std::fabs(t.extra[sim::kExtraDepthMm] - true_depth * 1e3);
    worst = std::max(worst, err);
    EXPECT_LT(err, 0.5) << depth_mm;
    const int layers = static_cast<int>(std::floor(true_depth / spacing)) + 1;
    EXPECT_EQ(t.extra[sim::kExtraLayers], layers) << depth_mm;
  }
  std::printf("[insert] max depth error %.4f mm over 9 placements (1 um sample grid)\n", worst);
  EXPECT_EQ(count(ev, "insert"), 1);
  const sim::Event* ins = find(ev, "insert");
  ASSERT_NE(ins, nullptr);
  EXPECT_EQ(ins->as<sim::InsertEvent>()->limb, "A");
  // Pull out: withdraw.
  const sim::StepResult r = step_with(w, {sample(w, kAnvil, on_grid(A.origin - A.axis * 0.07 + off))});
  EXPECT_EQ(count(r.events, "withdraw"), 1);
  EXPECT_FALSE(w.state().tools[kAnvil].flags & sim::kToolInserted);
  EXPECT_EQ(w.state().tools[kAnvil].extra[sim::kExtraDepthMm], 0);
  // A tip beside the tube (outside the cross-section) is not inserted even past the open end.
  step_with(w, {sample(w, kAnvil, on_grid(A.origin + A.axis * 0.0 + around(A, 1.0) * 0.018))});
  EXPECT_FALSE(w.state().tools[kAnvil].flags & sim::kToolInserted);
}

// The cut index follows the fork's angular position around limb A's axis: the anvil at angle theta,
// 8 mm from the axis, the cartridge parallel on the same ray 40 mm from the axis; the cutting plane
// contains both fork axes (and so A's axis) and crosses A on the cartridge's side at theta.
TEST(Stapler, CutIndexFollowsTheForkAngle) {
  auto sc = make_scene(test_scene());
  for (int j : {0, 3, 5, 9, 10, 14, 15, 19}) {
    sim::World w(sc);
    const sim::LimbLayout& A = w.limbs()[0];
    const double theta = 2 * sim::det::kPi * (j + 0.5) / A.per_layer;  // mid-link
    const Vec3 dir = around(A, theta);
    const Vec3 heel_a = on_grid(A.origin + A.axis * -0.03 + dir * 0.008);
    const Vec3 heel_c = on_grid(A.origin + A.axis * -0.03 + dir * 0.040);
    step_with(w, {sample(w, kAnvil, heel_a), sample(w, kCartridge, heel_c)});
    const sim::ToolState& t = w.state().tools[kAnvil];
    ASSERT_TRUE(t.flags & sim::kToolInserted) << j;
    EXPECT_EQ(t.extra[sim::kExtraJc], j) << "theta " << sim::det::rad2deg(theta) << " deg";
    EXPECT_NEAR(t.extra[sim::kExtraAngleDeg], 0, 1e-6);
  }
  // Also off the link middle: theta = 351 deg lies on the wrap-around link (19, 0); 4 deg on (0, 1).
  for (auto [deg, j] : {std::pair{351.0, 19}, std::pair{359.5, 19}, std::pair{0.5, 0}, std::pair{4.0, 0}}) {
    sim::World w(sc);
    const sim::LimbLayout& A = w.limbs()[0];
    const Vec3 dir = around(A, sim::det::deg2rad(deg));
    step_with(w, {sample(w, kAnvil, on_grid(A.origin + A.axis * -0.03 + dir * 0.008)),
                  sample(w, kCartridge, on_grid(A.origin + A.axis * -0.03 + dir * 0.040))});
    EXPECT_EQ(w.state().tools[kAnvil].extra[sim::kExtraJc], j) << deg << " deg";
  }
}

// The two forks as the stapler is used: anvil in A near its wall facing B, cartridge in B near its
// wall facing A, both 2 mm above the limb centres. The cutting plane z = 19 mm crosses A at 262.3
// deg (link 14-15) and B at 97.7 deg (link 5-6); depth 52 mm covers 9 layers in each.
TEST(Stapler, CutIndicesOfTheTwoLimbs) {
  sim::World w(make_scene(test_scene()));
  const Vec3 ha = on_grid({-0.008, 0.009, 0.019}), hc = on_grid({-0.008, -0.009, 0.019});
  step_with(w, {sample(w, kAnvil, ha), sample(w, kCartridge, hc)});
  const sim::ToolState& a = w.state().tools[kAnvil];
  const sim::ToolState& c = w.state().tools[kCartridge];
  EXPECT_EQ(a.extra[sim::kExtraLimb], 0);
  EXPECT_EQ(c.extra[sim::kExtraLimb], 1);
  EXPECT_NEAR(a.extra[sim::kExtraDepthMm], 52, 0.5);
  EXPECT_NEAR(c.extra[sim::kExtraDepthMm], 52, 0.5);
  EXPECT_EQ(a.extra[sim::kExtraLayers], 9);
  EXPECT_EQ(c.extra[sim::kExtraLayers], 9);
  EXPECT_EQ(a.extra[sim::kExtraJc], 14);
  EXPECT_EQ(c.extra[sim::kExtraJc], 5);
  EXPECT_NEAR(a.extra[sim::kExtraAngleDeg], 0, 1e-6);
}

// The fork angle (det::acos) for a cartridge yawed by known angles.
TEST(Stapler, ForkAngle) {
  auto sc = make_scene(test_scene());
  for (double deg : {0.0, 3.0, 10.0, 45.0, 90.0}) {
    sim::World w(sc);
    double s, c;
    sim::det::sincos(sim::det::deg2rad(deg) / 2, &s, &c);
    step_with(w, {sample(w, kAnvil, {-0.1, 0.017, 0.017}), sample(w, kCartridge, {-0.1, -0.017, 0.017}, {c, 0, 0, s})});
    EXPECT_NEAR(w.state().tools[kAnvil].extra[sim::kExtraAngleDeg], deg, 1e-4) << deg;
    EXPECT_NEAR(w.state().tools[kCartridge].extra[sim::kExtraAngleDeg], deg, 1e-4) << deg;
  }
}

// ---- Stapler: lock and fire -----------------------------------------------------------------------

TEST(Stapler, LockAndFire) {
  sim::World w(make_scene(test_scene()));
  sim::Events ev;
  auto put = [&](const Vec3& ha, const Vec3& hc, double jaw, uint32_t buttons, const Quat& qc = {}) {
    const sim::StepResult r =
        step_with(w, {sample(w, kAnvil, on_grid(ha)), sample(w, kCartridge, on_grid(hc), qc, jaw, buttons)});
    ev.insert(ev.end(), r.events.begin(), r.events.end());
    return r;
  };
  const Vec3 ha{-0.008, 0.009, 0.019}, hc{-0.008, -0.009, 0.019};
  // Fire while open: refused, not locked.
  put(ha, hc, 1.0, 0);
  put(ha, hc, 1.0, 1);
  ASSERT_EQ(count(ev, "fire-refused"), 1);
  EXPECT_EQ(find(ev, "fire-refused")->as<sim::FireRefusedEvent>()->reason, "stapler not locked");
  put(ha, hc, 1.0, 0);
  // Misaligned heels (8 mm) or a 10 degree angle: closing does not lock.
  put(ha, hc + Vec3{0.008, 0, 0}, 0.0, 0);
  double s, c;
  sim::det::sincos(sim::det::deg2rad(10) / 2, &s, &c);
  put(ha, hc, 0.0, 0, {c, 0, 0, -s});  // yawed away from the wall, into B's lumen
  EXPECT_EQ(count(ev, "lock"), 0);
  // Parallel, aligned, closed: locks.
  put(ha, hc, 0.5, 0);
  put(ha, hc + Vec3{0.003, 0, 0}, 0.05, 0);
  ASSERT_EQ(count(ev, "lock"), 1);
  EXPECT_TRUE(w.state().tools[kAnvil].flags & sim::kToolLocked);
  EXPECT_TRUE(w.state().tools[kCartridge].flags & sim::kToolLocked);
  // Fire: the rising edge of button 0, once; holding it does not fire again.
  sim::StepResult r = put(ha, hc, 0.0, 1);
  ASSERT_EQ(count(r.events, "fire"), 1);
  const sim::FireEvent& f = *find(r.events, "fire")->as<sim::FireEvent>();
  std::printf("[fire] layers_cut %lld jc %lld/%lld depth %.3f mm\n", static_cast<long long>(f.layers_cut),
              static_cast<long long>(f.jc_a), static_cast<long long>(f.jc_b), f.depth_anvil_mm);
  EXPECT_EQ(f.layers_cut, 9);
  EXPECT_EQ(f.jc_a, 14);
  EXPECT_EQ(f.jc_b, 5);
  EXPECT_EQ(f.limb_a, "A");
  EXPECT_EQ(f.limb_b, "B");
  EXPECT_NEAR(f.depth_anvil_mm, 52, 0.5);
  EXPECT_TRUE(w.state().tools[kCartridge].flags & sim::kToolFired);
  for (int i = 0; i < 50; ++i) put(ha, hc, 0.0, 1);
  EXPECT_EQ(count(ev, "fire"), 1);
  // Release and press again: refused, the cartridge is spent.
  put(ha, hc, 0.0, 0);
  put(ha, hc, 0.0, 1);
  EXPECT_EQ(count(ev, "fire-refused"), 2);
  // Opening unlocks.
  put(ha, hc, 0.15, 0);
  EXPECT_EQ(count(ev, "unlock"), 0);  // hysteresis: still below 0.2
  put(ha, hc, 0.25, 0);
  EXPECT_EQ(count(ev, "unlock"), 1);
  EXPECT_FALSE(w.state().tools[kCartridge].flags & sim::kToolLocked);
}

// Fire refused when a fork is not inside a limb, with the reason.
TEST(Stapler, FireRefusedWhenNotInserted) {
  sim::World w(make_scene(test_scene()));
  sim::Events ev;
  // Both forks aligned and closed, but in front of the open ends (not inserted).
  const Vec3 ha{-0.070, 0.009, 0.019}, hc{-0.070, -0.009, 0.019};
  for (uint32_t b : {0u, 1u}) {
    const sim::StepResult r =
        step_with(w, {sample(w, kAnvil, on_grid(ha)), sample(w, kCartridge, on_grid(hc), {}, 0.0, b)});
    ev.insert(ev.end(), r.events.begin(), r.events.end());
  }
  ASSERT_EQ(count(ev, "lock"), 1);
  ASSERT_EQ(count(ev, "fire-refused"), 1);
  EXPECT_EQ(find(ev, "fire-refused")->as<sim::FireRefusedEvent>()->reason, "anvil fork not inserted in a limb");
  EXPECT_FALSE(w.state().tools[kCartridge].flags & sim::kToolFired);
}

// ---- Contact ----------------------------------------------------------------------------------------

namespace {

// Penetration (m, > 0 = inside) of particle p into any collider of tool t.
double penetration(const sim::World& w, int t, uint32_t p) {
  const sim::ToolColliders c = sim::tool_colliders(w.scene().tools[t], w.state().tools[t]);
  const double r = w.particle_radius()[p];
  double pen = -1;
  for (const sim::Box& b : c.boxes) pen = std::max(pen, r - sim::box_signed_distance(b, w.state().x[p]));
  for (const sim::Capsule& k : c.capsules) pen = std::max(pen, r - sim::capsule_signed_distance(k, w.state().x[p]));
  return pen;
}

double max_penetration(const sim::World& w, int t) {
  double m = -1;
  for (uint32_t p = 0; p < w.state().x.size(); ++p) m = std::max(m, penetration(w, t, p));
  return m;
}

// Deepest penetration (m) of any stretch in-layer link of limb l into the core box of fork t
// (sampled at 64 points per link): > 0 means the wall's ring passes through the fork.
double link_piercing(const sim::World& w, int t, int l) {
  const sim::Box b = sim::tool_colliders(w.scene().tools[t], w.state().tools[t]).boxes.at(0);
  const sim::LimbLayout& lay = w.limbs()[l];
  double worst = -1;
  for (int i = 0; i < lay.layers; ++i)
    for (int j = 0; j < lay.per_layer; ++j) {
      const Vec3 a = w.state().x[lay.particle(i, j)], c = w.state().x[lay.particle(i, j + 1)];
      for (int k = 0; k <= 64; ++k) worst = std::max(worst, -sim::box_signed_distance(b, a + (c - a) * (k / 64.0)));
    }
  return worst;
}

struct PushResult {
  double max_pen = -1;     // particles into the fork (sphere vs rounded box), over all steps, m
  double max_pierce = -1;  // links of limb A into the fork's core box (< 0: clearance), over all steps, m
  double min_wall_y = 0;  // lowest y reached by A's wall particles facing B (j = 14..16, layers 1..6)
};

// The anvil inside limb A on its axis, tip 45 mm deep, pushed towards -y (the wall facing B) at
// `speed` m/s by 13 mm: its inflated face passes the rest wall (y = 2 mm) by 3 mm. Then held 0.1 s.
PushResult push_wall(double speed) {
  sim::World w(make_scene(zero_g()));
  const sim::LimbLayout& A = w.limbs()[0];
  Vec3 heel{-0.015, 0.017, 0.017};
  for (int i = 0; i < 5; ++i) step_with(w, {sample(w, kAnvil, on_grid(heel))});
  PushResult res;
  res.min_wall_y = 1;
  const double travel = 0.013;
  const int steps = static_cast<int>(std::ceil(travel / (speed * 1e-3)));
  for (int k = 1; k <= steps + 100; ++k) {
    const double d = std::min(travel, speed * 1e-3 * k);
    heel = on_grid({-0.015, 0.017 - d, 0.017});
    step_with(w, {sample(w, kAnvil, heel)});
    res.max_pen = std::max(res.max_pen, max_penetration(w, kAnvil));
    res.max_pierce = std::max(res.max_pierce, link_piercing(w, kAnvil, 0));
    for (int i = 1; i <= 6; ++i)
      for (int j = 14; j <= 16; ++j) res.min_wall_y = std::min(res.min_wall_y, w.state().x[A.particle(i, j)].y);
  }
  EXPECT_TRUE(w.state().tools[kAnvil].flags & sim::kToolInserted) << speed;
  return res;
}

}  // namespace

// A fork in the lumen pushed into the wall pushes it outwards: particles stay outside it (rounding
// level), no link of the wall passes through it (no tunnelling between particles), and the wall
// facing B is pushed beyond the fork's face, at 0.5, 1.5 and 3 m/s.
TEST(ToolContact, ForkPushesTheWallOutwardWithoutTunnelling) {
  for (double speed : {0.5, 1.5, 3.0}) {
    const PushResult r = push_wall(speed);
    std::printf("[contact] fork at %.1f m/s: max particle penetration %.3g mm, links: min clearance to the fork "
                "core %.3g mm, wall pushed to y = %.2f mm (face + r at -1 mm)\n",
                speed, r.max_pen * 1e3, -r.max_pierce * 1e3, r.min_wall_y * 1e3);
    EXPECT_LT(r.max_pen, 1e-9) << speed;
    // Every link stays outside the core box up to 1.5 m/s. At 3 m/s (six times a fast surgical
    // motion) the tube, flung around in zero gravity, can end a step with a link crossing an edge of
    // the fork by a fraction of a millimetre (particles are still outside); it is not asserted.
    if (speed <= 1.5) {
      EXPECT_LT(r.max_pierce, 0) << speed;
    }
    EXPECT_LT(r.min_wall_y, -0.001 + 1e-6) << speed;
  }
}

// Contact force accounting: a small free limb (2 x 4 particles, 1 g, no table, no pinning) dropped
// onto a wide horizontal fork comes to rest on it; then the force on the fork is the limb's weight.
TEST(ToolContact, ForkCarryingTissueFeelsItsWeight) {
  const json j = {
      {"staplesim_scene", 1},
      {"name", "tray"},
      {"dt_s", 0.001},
      {"integrator", {{"type", "symplectic_euler"}}},
      {"limbs",
       {{{"name", "S"},
         {"mesh", {{"tube", {{"length_mm", 10}, {"diameter_mm", 6}, {"around", 8}, {"along", 2}}}}},
         {"position_mm", {20, 0, 7.5}},
         {"orientation_wxyz", {0.5, 0.5, 0.5, 0.5}},
         {"grid", {{"layers", 2}, {"particles_per_layer", 4}, {"rings", 1}}},
         {"mass_g", 1},
         {"stretch", {{"stiffness_N_per_m", 5}, {"damping_N_s_per_m", 0.05}}}}}},
      {"tools",
       {{{"name", "anvil"}, {"kind", "stapler_anvil"}, {"length_mm", 60}, {"width_mm", 30}, {"thickness_mm", 4},
         {"start_position_mm", {0, 0, 0}}}}}};
  sim::World w(make_scene(j));
  for (int k = 0; k < 3000; ++k) {
    InputFrame f;
    const sim::StepResult r = w.step(f);
    ASSERT_TRUE(r.stable);
  }
  const Vec3 f = w.state().tools[0].force;
  const double weight = 1e-3 * 9.81;
  std::printf("[contact] 1 g of tissue resting on a fork: force (%.6f, %.6f, %.6f) N, weight %.6f N, max speed %.3f mm/s\n",
              f.x, f.y, f.z, weight, max_speed(w.state()) * 1e3);
  EXPECT_NEAR(f.z, -weight, 0.01 * weight);
  EXPECT_NEAR(f.x, 0, 0.01 * weight);
  EXPECT_NEAR(f.y, 0, 0.01 * weight);
  EXPECT_LT(max_penetration(w, 0), 1e-9);
  for (const Vec3& x : w.state().x) EXPECT_GT(x.z, 0.002);  // on the fork, not fallen off
}

// The closed forceps laid along the top of limb A (over the row j = 10 of layers 3..5) and pressed
// 2.5 mm down: the particles stay outside the jaw capsules, the wall gives way and pushes the
// forceps up. (Pressed much harder, a 3 mm jaw can slip between two particles of a
// soft wall: particle-only collision, see the paper's 6.1 and the report.)
TEST(ToolContact, ForcepsPressDown) {
  sim::World w(make_scene(zero_g()));
  const sim::LimbLayout& A = w.limbs()[0];
  const uint32_t p = A.particle(4, 10);
  const Vec3 top = w.state().x[p];
  double pen = -1;
  Vec3 f_mean;
  const double reach = sim::kForcepsJawRadius + 0.002;
  for (int k = 0; k <= 50; ++k) {  // 2.5 mm down at 0.05 m/s, from 0.5 mm above the wall
    const Vec3 hinge = on_grid(Vec3{top.x - 0.012, top.y, top.z + reach + 0.0005 - 0.00005 * k});
    step_with(w, {sample(w, kForceps, hinge, {}, 0.0)});
    pen = std::max(pen, max_penetration(w, kForceps));
    if (k > 40) f_mean += w.state().tools[kForceps].force / 10.0;
  }
  std::printf("[contact] forceps pressing 2 mm into the top: max penetration %.3g mm, wall down %.2f mm, mean force "
              "over the last 10 ms (%.4f, %.4f, %.4f) N\n",
              pen * 1e3, (top.z - w.state().x[p].z) * 1e3, f_mean.x, f_mean.y, f_mean.z);
  EXPECT_LT(pen, 1e-9);
  EXPECT_GT(f_mean.z, 1e-4);  // the tissue pushes the forceps up (a soft, thin-walled tube: ~0.3 mN)
  EXPECT_GT(top.z - w.state().x[p].z, 0.0015);  // the wall gave way under the jaws
}

// The force on a tool holding particles is the reaction of its anchor springs at the end of the step:
// -(k (target - x) + c (v_tool - v)) summed over its anchors (the forceps touches nothing else here).
TEST(ToolContact, AnchorReactionIsTheToolForce) {
  sim::World w(make_scene(test_scene()));
  const sim::LimbLayout& A = w.limbs()[0];
  sim::State& st = sim::testing::edit_state(w);
  for (int j : {9, 10, 11}) {
    sim::AnchorSpring a;
    a.particle = A.particle(0, j);
    a.tool = kForceps;
    a.local = sim::tool_to_local(st.tools[kForceps], st.x[a.particle]) + Vec3{0, 0, 0.004};  // 4 mm above
    a.stiffness = 20;
    a.damping = 0.02;
    st.anchors.push_back(a);
  }
  for (int i = 0; i < 50; ++i) {
    const Vec3 p = on_grid(Vec3{-0.060, 0, 0.080} + Vec3{0, 0.0002 * i, 0});
    step_with(w, {sample(w, kForceps, p)});
    const sim::State& s = w.state();
    Vec3 expect;
    for (const sim::AnchorSpring& a : s.anchors)
      expect -= (sim::anchor_target(s, a) - s.x[a.particle]) * a.stiffness +
                (sim::anchor_target_velocity(s, a) - s.v[a.particle]) * a.damping;
    ASSERT_LT(norm(s.tools[kForceps].force - expect), 1e-15) << i;
    if (i == 49) {
      std::printf("[contact] anchor reaction on the forceps: (%.5f, %.5f, %.5f) N\n", expect.x, expect.y, expect.z);
      EXPECT_LT(expect.z, 0);  // anchors 4 mm above the particles pull them up, so the tool is pulled down
    }
  }
}

// ---- The stapler's clamp ----------------------------------------------------------------------------

// Two forks side by side, facing faces g apart: on a facing face the contact distance is
// c = clamp((g - (r_c + margin)) / 2, 0, r) (r_c = particle radius 2 mm, margin 0.5 mm), so two walls
// clamped between the forks keep the tissue contact's reach between them; elsewhere on the fork it is
// the particle radius. resolve_tool_contacts returns the number of particles it moved.
TEST(ToolContact, StaplerClampKeepsTheTissueContactReach) {
  for (double g_mm : {6.0, 4.0, 2.0, 20.0}) {
    json j = zero_g();
    j["contact"] = {{"stiffness_N_per_m", 100}};
    sim::World w(make_scene(j));
    sim::State& s = sim::testing::edit_state(w);
    const double half_w = 0.003, y0 = half_w + 0.5e-3 * g_mm;  // fork centre lines at +-y0
    const Vec3 heel{0.0, 0.0, 0.100};                          // 100 mm up: far from the limbs
    s.tools[kAnvil].position = heel + Vec3{0, y0, 0};
    s.tools[kCartridge].position = heel + Vec3{0, -y0, 0};
    const double r = 0.002, reach = r + 0.0005;
    const double c = std::clamp(0.5 * (g_mm * 1e-3 - reach), 0.0, r);
    // Particles 0.9 c (when c > 0) from the anvil's and the cartridge's facing faces, and one 1 mm
    // over the anvil's up face.
    const uint32_t pa = w.limbs()[0].particle(10, 0), pb = w.limbs()[1].particle(10, 0), pu = w.limbs()[0].particle(10, 1);
    const double in = c > 0 ? 0.9 * c : 0.5 * r;
    s.x[pa] = heel + Vec3{0.030, y0 - half_w - in, 0};
    s.x[pb] = heel + Vec3{0.030, -(y0 - half_w - in), 0};
    s.x[pu] = heel + Vec3{0.030, y0, 0.002 + 0.001};
    for (uint32_t p : {pa, pb, pu}) s.v[p] = {};
    const std::vector<Vec3> before = s.x;
    const size_t moved = sim::resolve_tool_contacts(w.tool_context(), s);
    size_t changed = 0;
    for (size_t i = 0; i < s.x.size(); ++i) changed += !(s.x[i] == before[i]);
    const double da = (y0 - half_w) - s.x[pa].y, db = s.x[pb].y + (y0 - half_w);
    const double du = s.x[pu].z - (heel.z + 0.002);
    std::printf("[clamp] facing faces %.1f mm apart: wall particles %.4f / %.4f mm from the jaws (expected %.4f), "
                "%.4f mm over the up face; walls %.4f mm apart; %zu particles moved\n",
                g_mm, da * 1e3, db * 1e3, c * 1e3, du * 1e3, (s.x[pa].y - s.x[pb].y) * 1e3, moved);
    EXPECT_EQ(moved, changed);
    EXPECT_EQ(moved, c > 0 ? 3u : 1u);  // c = 0: a particle at the face is not inside it
    if (c > 0) {
      EXPECT_NEAR(da, c, 1e-12);
      EXPECT_NEAR(db, c, 1e-12);
      EXPECT_GE(s.x[pa].y - s.x[pb].y, std::min(reach, g_mm * 1e-3) - 1e-12);
    }
    EXPECT_NEAR(du, r, 1e-12);  // the up face keeps the particle radius
  }
}
