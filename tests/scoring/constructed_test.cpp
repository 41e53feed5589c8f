// Every metric group against a hand-computed or independently computed value on a constructed
// input (issue 13, "Must show"). The source of each expected value is stated next to it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <memory>
#include <nlohmann/json.hpp>

#include "scoring/metrics.hpp"
#include "sim/scene.hpp"
#include "sim/state_editor.hpp"
#include "sim/world.hpp"
#include "record/event_json.hpp"

using namespace scoring;
using sim::Vec3;

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

ScoringConfig cfg() { return default_scoring_config(kSrc + "/sessions"); }

// A session of n steps (dt 1 ms) with one forceps, an anvil and a cartridge, all at rest at the
// origin; limbs as in the default scene (C = 20, radius 15 mm, spacing 6.32 mm).
SessionData session(int64_t n) {
  SessionData s;
  s.dt = 1e-3;
  s.steps = n;
  s.info.steps = n;
  s.info.dt_s = s.dt;
  const sim::ToolKind kinds[3] = {sim::ToolKind::Forceps, sim::ToolKind::StaplerAnvil, sim::ToolKind::StaplerCartridge};
  const char* names[3] = {"forceps", "anvil", "cartridge"};
  for (int t = 0; t < 3; ++t) {
    ToolTrack tr;
    tr.name = names[t];
    tr.kind = kinds[t];
    tr.length_mm = t == 0 ? 20 : 60;
    tr.tip_mm.assign(n, Vec3{});
    tr.q.assign(n, sim::Quat{});
    tr.jaw.assign(n, 1.0);
    s.tools.push_back(tr);
  }
  s.limbs.push_back({"A", 20, 20, 15, 15.0, 6.32});
  s.limbs.push_back({"B", 20, 20, 5, 15.0, 6.32});
  return s;
}

// Straight-line motion of tool t from p to q over steps [a, b] (linear in the step), held after.
void line(SessionData& s, int t, Vec3 p, Vec3 q, int64_t a, int64_t b) {
  for (int64_t k = a; k < s.steps; ++k) {
    const double u = k >= b ? 1.0 : static_cast<double>(k - a) / static_cast<double>(b - a);
    s.tools[t].tip_mm[k] = p + (q - p) * u;
  }
}

struct Scored {
  std::vector<Kinematics> kin;
  Timeline tl;
  std::vector<Metric> m;
};
Scored score(const SessionData& s, const ScoringConfig& c) {
  Scored r;
  for (const ToolTrack& t : s.tools) r.kin.push_back(kinematics(t, s.dt, c));
  r.tl = timing_metrics(s, r.kin, c, r.m);
  motion_metrics(s, r.kin, r.tl, c, r.m);
  alignment_metrics(s, r.m);
  handling_metrics(s, r.m);
  return r;
}
double val(const std::vector<Metric>& m, const std::string& id, const std::string& tool = "") {
  const Metric* x = find_metric(m, id, tool);
  EXPECT_NE(x, nullptr) << id << " " << tool;
  EXPECT_TRUE(x && x->value) << id << " " << tool << " has no value";
  return x && x->value ? *x->value : NAN;
}

// An event as a session row holds it (kind and JSON payload), read as the session reader reads it.
sim::Event ev(int64_t step, const char* kind, const std::string& payload) {
  return record::event_from_row(step, kind, payload, "constructed");
}

std::string fire_payload(double depth_a, double depth_b, int jc_a, int jc_b, int64_t lock_step, bool with_dj = true) {
  nlohmann::json p;
  p["angle_deg"] = 1.5;
  p["depth_anvil_mm"] = depth_a;
  p["depth_cartridge_mm"] = depth_b;
  p["layers_anvil"] = static_cast<int>(std::floor(depth_a / 6.32)) + 1;
  p["layers_cartridge"] = static_cast<int>(std::floor(depth_b / 6.32)) + 1;
  p["layers_cut"] = std::min(p["layers_anvil"].get<int>(), p["layers_cartridge"].get<int>());
  p["limb_a"] = "A";
  p["limb_b"] = "B";
  p["jc_a"] = jc_a;
  p["jc_b"] = jc_b;
  p["heel_offset_mm"] = -2.25;
  p["lock_step"] = lock_step;
  if (with_dj) {
    p["am_a"] = 15;
    p["am_b"] = 5;
    auto off = [](int jc, int am) {
      double d = jc + 0.5 - am;
      while (d > 10) d -= 20;
      while (d <= -10) d += 20;
      return d;
    };
    p["dj_a"] = off(jc_a, 15);
    p["dj_b"] = off(jc_b, 5);
  }
  return p.dump();
}

}  // namespace

// Polyline path 0 -> (3, 4, 0) -> (3, 4, 12): 5 + 12 = 17 mm (3-4-5 and the 12 mm leg), straight
// distance 13 mm (3-4-12-13), economy 17 / 13. Hand computed.
TEST(ScoringConstructed, PathLengthAndEconomyOfAPolyline) {
  SessionData s = session(4000);
  line(s, 1, {0, 0, 0}, {3, 4, 0}, 1000, 2000);
  line(s, 1, {3, 4, 0}, {3, 4, 12}, 2000, 3000);
  s.events.push_back(ev(3000, "insert", R"({"tool":"anvil"})"));
  s.events.push_back(ev(3500, "withdraw", R"({"tool":"anvil"})"));
  const Scored r = score(s, cfg());
  EXPECT_NEAR(val(r.m, "path_length", "anvil"), 17.0, 1e-9);
  EXPECT_NEAR(val(r.m, "economy_of_motion", "anvil"), 17.0 / 13.0, 1e-9);
  EXPECT_NEAR(val(r.m, "path_length", "forceps"), 0.0, 1e-12);
  // The task starts when the tip is motion_start_mm (0.5) from its start: 0.5 mm of 5 mm along
  // the first leg, 1/10 of its 1000 steps after step 1000 -> step 1100 (+1: strictly beyond).
  EXPECT_NEAR(r.tl.start, 1101, 1);
  EXPECT_EQ(r.tl.end, 3500);
  EXPECT_NEAR(val(r.m, "task_time"), (3500 - r.tl.start) * 1e-3, 1e-12);
  // The peak filtered speed is that of the faster leg, 12 mm/s (12 mm in 1 s), within the
  // Butterworth step-response overshoot (4 % for 2nd order, forward-backward: below 5 %).
  EXPECT_NEAR(val(r.m, "peak_speed", "anvil"), 12.0, 12.0 * 0.05);
}

// A rotation of 90 degrees about z spread over 1000 steps: the angular path is 90 degrees (the
// sum of equal steps of 0.09 degrees). Hand computed.
TEST(ScoringConstructed, AngularPathOfAQuarterTurn) {
  SessionData s = session(3000);
  for (int64_t k = 0; k < 3000; ++k) {
    const double a = (k < 1000 ? 0 : k > 2000 ? 1 : (k - 1000) / 1000.0) * M_PI / 2;
    s.tools[2].q[k] = {std::cos(a / 2), 0, 0, std::sin(a / 2)};
  }
  line(s, 2, {0, 0, 0}, {10, 0, 0}, 500, 2500);  // the tip moves too, so there is a task window
  s.events.push_back(ev(2900, "withdraw", R"({"tool":"cartridge"})"));
  const Scored r = score(s, cfg());
  EXPECT_NEAR(val(r.m, "angular_path", "cartridge"), 90.0, 1e-6);
  EXPECT_NEAR(val(r.m, "angular_path", "anvil"), 0.0, 1e-12);
}

// A known pause: the forceps moves at 20 mm/s for 1 s, stops for 2.000 s, moves again for 1 s;
// every other tool is still. Idle time = 2 s (constructed) within the filter's smearing of the
// two speed steps: with a 10 Hz zero-phase Butterworth the filtered speed crosses 5 mm/s (a
// quarter of 20) within 20 ms of each step, so 2 s +- 0.05 s.
TEST(ScoringConstructed, IdleTimeOfAKnownPause) {
  SessionData s = session(6000);
  line(s, 0, {0, 0, 0}, {20, 0, 0}, 1000, 2000);
  line(s, 0, {20, 0, 0}, {40, 0, 0}, 4000, 5000);
  s.events.push_back(ev(5000, "withdraw", R"({"tool":"anvil"})"));
  const Scored r = score(s, cfg());
  EXPECT_NEAR(val(r.m, "idle_time"), 2.0, 0.05);
  EXPECT_EQ(val(r.m, "idle_periods"), 1);
  EXPECT_EQ(val(r.m, "movements", "forceps"), 2);
  EXPECT_NEAR(val(r.m, "path_length", "forceps"), 40.0, 1e-9);
  // Mean filtered speed over the task window (first motion, 0.5 mm = 25 steps into the first leg,
  // to step 5000): the 39.5 mm travelled in it over its duration.
  EXPECT_NEAR(val(r.m, "mean_speed", "forceps"), 39.5 / ((5000 - r.tl.start) * 1e-3), 0.1);
}

// Known events: each phase is the difference of two constructed event steps (hand computed).
TEST(ScoringConstructed, PhaseTimesFromKnownEvents) {
  SessionData s = session(32000);
  line(s, 0, {0, 0, 0}, {10, 0, 0}, 500, 900);     // forceps moves first: task start ~ step 520
  line(s, 1, {0, 0, 0}, {0, 10, 0}, 3500, 4500);   // anvil approach from ~3550
  line(s, 2, {0, 0, 0}, {0, -10, 0}, 4000, 5500);  // cartridge approach from ~4075
  s.events = {ev(1000, "grasp", R"({"tool":"forceps"})"),
              ev(3000, "release", R"({"tool":"forceps"})"),
              ev(5000, "insert", R"({"tool":"anvil"})"),
              ev(6000, "insert", R"({"tool":"cartridge"})"),
              ev(6500, "lock", "{}"),
              ev(6800, "unlock", "{}"),
              ev(7000, "lock", "{}"),
              ev(22000, "fire", fire_payload(52, 52, 14, 4, 7000)),
              ev(24000, "unlock", "{}"),
              ev(30000, "withdraw", R"({"tool":"anvil"})"),
              ev(30010, "withdraw", R"({"tool":"cartridge"})")};
  const Scored r = score(s, cfg());
  EXPECT_NEAR(val(r.m, "grasp_to_release", "forceps"), 2.0, 1e-12);  // 3000 - 1000 steps
  EXPECT_NEAR(val(r.m, "insert_to_lock"), 1.0, 1e-12);               // 7000 - 6000 (the lock the fire used)
  EXPECT_NEAR(val(r.m, "compression_time"), 15.0, 1e-12);            // 22000 - 7000
  EXPECT_NEAR(val(r.m, "fire_to_unlock"), 2.0, 1e-12);               // 24000 - 22000
  EXPECT_NEAR(val(r.m, "unlock_to_withdraw"), 6.01, 1e-12);          // 30010 - 24000
  // Approach: from the fork's first motion (0.5 mm of 10 mm along a 1000-step line: step 3551)
  EXPECT_NEAR(val(r.m, "approach_to_insert", "anvil"), (5000 - 3551) * 1e-3, 2e-3);
  EXPECT_EQ(r.tl.end, 30010);
  EXPECT_EQ(val(r.m, "unlocks_before_fire"), 1);
  EXPECT_EQ(val(r.m, "fire_attempts"), 1);
  EXPECT_EQ(val(r.m, "grasps"), 1);
  EXPECT_EQ(val(r.m, "regrasps"), 0);
  // Without lock_step in the payload (an older session) the last lock before the fire is used.
  nlohmann::json p = nlohmann::json::parse(record::event_payload(s.events[7]));
  p.erase("lock_step");
  s.events[7] = ev(s.events[7].step, "fire", p.dump());
  EXPECT_NEAR(val(score(s, cfg()).m, "compression_time"), 15.0, 1e-12);
}

// Forks at known depths and a known roll of the cut away from the antimesenteric border.
// Anvil 52 mm (9 layers at 6.32 mm spacing: floor(52 / 6.32) + 1), cartridge 40 mm (7 layers):
// mismatch 12 mm, 2 layers; ratios 52/60 and 40/60. Cut in A at j_c = 14: j_c + 1/2 = 14.5 is 1/2
// link from am = 15 (the grid floor): 9 deg, 1/2 * 2 pi 15 / 20 mm. Cut in B at j_c = 9: 9.5 - 5 =
// 4.5 links = 81 deg = 4.5 * 2 pi * 15 / 20 mm of arc. Hand computed.
TEST(ScoringConstructed, DepthAlignmentAndAntimesentericError) {
  SessionData s = session(100);
  s.events = {ev(50, "fire", fire_payload(52, 40, 14, 9, 10))};
  std::vector<Metric> m;
  alignment_metrics(s, m);
  EXPECT_NEAR(val(m, "insertion_depth_mm", "anvil"), 52, 1e-12);
  EXPECT_NEAR(val(m, "insertion_depth_layers", "cartridge"), 7, 1e-12);
  EXPECT_NEAR(val(m, "insertion_ratio", "anvil"), 52.0 / 60, 1e-12);
  EXPECT_NEAR(val(m, "insertion_ratio", "cartridge"), 40.0 / 60, 1e-12);
  EXPECT_NEAR(val(m, "min_insertion_ratio"), 40.0 / 60, 1e-12);
  EXPECT_NEAR(val(m, "depth_mismatch_mm"), 12, 1e-12);
  EXPECT_NEAR(val(m, "depth_mismatch_layers"), 2, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_links", "anvil"), 0.5, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_deg", "anvil"), 9, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_mm", "anvil"), 0.5 * 2 * M_PI * 15 / 20, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_links", "cartridge"), 4.5, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_deg", "cartridge"), 81, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_mm", "cartridge"), 4.5 * 2 * M_PI * 15 / 20, 1e-12);
  EXPECT_NEAR(val(m, "antimesenteric_error_deg"), 81, 1e-12);
  EXPECT_NEAR(val(m, "fork_angle_deg"), 1.5, 1e-12);
  EXPECT_NEAR(val(m, "heel_offset_mm"), 2.25, 1e-12);
  EXPECT_NEAR(val(m, "layers_cut"), 7, 1e-12);
  // Fully inserted 60 mm forks cover floor(60 / 6.32) + 1 = 10 layers; split and join cut at most
  // L - 1 = 19: 10 possible, 7 / 10.
  EXPECT_NEAR(val(m, "layers_possible"), 10, 1e-12);
  EXPECT_NEAR(val(m, "layers_cut_ratio"), 0.7, 1e-12);
  EXPECT_NEAR(val(m, "staple_line_length_mm"), 6 * 6.32, 1e-12);  // (L_c - 1) * spacing
  // An older payload without dj: computed from j_c and the limb's index, wrapping round the ring:
  // j_c = 19 in B: 19.5 - 5 = 14.5 links one way = 5.5 links the other way.
  s.events = {ev(50, "fire", fire_payload(52, 40, 14, 19, 10, false))};
  m.clear();
  alignment_metrics(s, m);
  EXPECT_NEAR(val(m, "antimesenteric_error_links", "cartridge"), 5.5, 1e-12);
  // No fire: the alignment metrics are null, not zero.
  s.events.clear();
  m.clear();
  alignment_metrics(s, m);
  EXPECT_FALSE(find_metric(m, "depth_mismatch_mm")->value);
}

// LDLJ of a minimum-jerk movement x(t) = D (10 tau^3 - 15 tau^4 + 6 tau^5), D = 100 mm, T = 1 s,
// against the same formula evaluated on the analytic velocity and its second derivative
// d2v/dt2 = D / T^3 (60 - 360 tau + 360 tau^2), integrated by Simpson's rule over the interval where
// the analytic speed exceeds the segmentation threshold (the whole movement would give
// -ln(720 / 1.875^2) = -5.32, Hogan & Sternad 2009): -4.655 here. Tolerance 2 %: finite
// differences of the sampled movement, and with the default 10 Hz low-pass the rounding of the
// steps of d2v/dt2 at the movement's ends (an independent Python check of the same pipeline gives
// -4.654 at 50 Hz and -4.678 at 10 Hz).
TEST(ScoringConstructed, LdljOfAMinimumJerkMovement) {
  const double D = 100, T = 1;
  SessionData s = session(3000);
  for (int64_t k = 0; k < 3000; ++k) {
    const double tau = std::clamp((k - 1000) * 1e-3 / T, 0.0, 1.0);
    s.tools[1].tip_mm[k] = {D * (10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5)), 0, 0};
  }
  s.events.push_back(ev(2900, "withdraw", R"({"tool":"anvil"})"));
  ScoringConfig c = cfg();
  const Scored r10 = score(s, c);
  c.lowpass_cutoff_hz = 50;
  const Scored r = score(s, c);
  const double thr = c.movement_speed_mm_s;
  auto v = [&](double tau) { return D / T * (30 * tau * tau - 60 * tau * tau * tau + 30 * tau * tau * tau * tau); };
  // The threshold crossings of the analytic speed (bisection on the rising and the falling side).
  auto cross = [&](double lo, double hi, bool rising) {
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      ((v(mid) > thr) == rising ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
  };
  const double t1 = cross(0, 0.5, true), t2 = cross(0.5, 1, false);
  const int N = 20000;
  double integral = 0;
  for (int i = 0; i <= N; ++i) {
    const double tau = t1 + (t2 - t1) * i / N;
    const double a = D / (T * T * T) * (60 - 360 * tau + 360 * tau * tau);
    integral += (i == 0 || i == N ? 1 : i % 2 ? 4 : 2) * a * a;
  }
  integral *= (t2 - t1) * T / (3 * N);
  const double vpeak = 1.875 * D / T, Ti = (t2 - t1) * T;
  const double expected = -std::log(Ti * Ti * Ti / (vpeak * vpeak) * integral);
  EXPECT_EQ(val(r.m, "movements", "anvil"), 1);
  EXPECT_NEAR(val(r.m, "smoothness_ldlj", "anvil"), expected, 0.02 * std::fabs(expected)) << "expected " << expected;
  EXPECT_NEAR(val(r10.m, "smoothness_ldlj", "anvil"), expected, 0.02 * std::fabs(expected)) << "expected " << expected;
  EXPECT_EQ(val(r10.m, "movements", "anvil"), 1);
  EXPECT_NEAR(val(r.m, "peak_speed", "anvil"), vpeak, 0.01 * vpeak);
}

// The zero-phase filter passes a constant unchanged and does not shift a symmetric pulse.
TEST(ScoringConstructed, LowPassIsZeroPhase) {
  std::vector<double> c(500, 3.25);
  for (double y : lowpass_zero_phase(c, 1e-3, 10)) EXPECT_NEAR(y, 3.25, 1e-12);
  std::vector<double> p(2001, 0.0);
  for (int k = 900; k <= 1100; ++k) p[k] = 1;
  const std::vector<double> y = lowpass_zero_phase(p, 1e-3, 10);
  double m0 = 0, m1 = 0;
  for (size_t k = 0; k < y.size(); ++k) {
    m0 += y[k];
    m1 += y[k] * static_cast<double>(k);
  }
  EXPECT_NEAR(m1 / m0, 1000, 1e-6);  // the centroid of the pulse stays at step 1000
  EXPECT_NEAR(y[1000 - 60], y[1000 + 60], 1e-12);  // and it stays symmetric
}

// Force metrics of a constructed force history |f| = 0, 2, 2, 0.5 N at dt 1 ms: max 2 N at step 1,
// mean 4.5 / 4, RMS sqrt(8.25 / 4), integral 4.5 mN s, 3 ms above the default 0.25 N. Hand computed.
TEST(ScoringConstructed, ForceMetricsOfAKnownHistory) {
  ForceObserver f;
  f.dt = 1e-3;
  f.tools = {"forceps"};
  f.magnitude_N = {{0.f, 2.f, 2.f, 0.5f}};
  std::vector<Metric> m;
  force_metrics(f, cfg(), m);
  EXPECT_NEAR(val(m, "force_max", "forceps"), 2, 1e-12);
  EXPECT_EQ(*find_metric(m, "force_max", "forceps")->step, 1);
  EXPECT_NEAR(val(m, "force_mean", "forceps"), 1.125, 1e-12);
  EXPECT_NEAR(val(m, "force_rms", "forceps"), std::sqrt(8.25 / 4), 1e-12);
  EXPECT_NEAR(val(m, "force_integral", "forceps"), 4.5e-3, 1e-12);
  EXPECT_NEAR(val(m, "force_time_above", "forceps"), 3e-3, 1e-12);  // 3 steps above 0.25 N
}

namespace {
std::shared_ptr<const sim::Scene> default_scene() {
  static auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  return sc;
}
}  // namespace

// Tissue damage on a real World: one free particle of limb A (layer 5, j = 3) moved 50 mm away
// strains the stretch links (ring 1) to its neighbours far beyond 30 %: an interior particle has
// four of them, two in-layer and two cross-layer (paper 3.1.2). Everything else is at rest.
TEST(ScoringConstructed, StrainAboveTheLimitOnAStretchedParticle) {
  sim::World w(default_scene());
  StrainObserver so(0.3);
  so.begin(w);
  sim::StepResult none;
  so.after_step(w, {}, none);
  EXPECT_EQ(so.steps_over, 0);
  const uint32_t p = w.limbs()[0].particle(5, 3);
  sim::testing::edit_state(w).x[p] += Vec3{0, 0, 0.05};
  so.after_step(w, {}, none);
  so.after_step(w, {}, none);
  std::vector<Metric> m;
  strain_metrics(so, m);
  EXPECT_NEAR(val(m, "damage_time"), 2e-3, 1e-12);
  EXPECT_EQ(val(m, "damage_extent"), 4);
  EXPECT_GT(val(m, "max_link_strain"), 1.0);  // 50 mm against rest lengths of ~5-6 mm
}

// The antimesenteric particles against the cutting plane on a real World at its rest state: forks
// parallel to +x at the same height z0 = 7.5 mm (the plane is then horizontal, z = z0); the
// antimesenteric particles of the default limbs (A: j = 15, B: j = 5, the sides of the tubes
// facing each other) are at mid height of the tube, the limb centre z = 17.5 mm, so every one is
// 10 mm from the plane (scene geometry; tolerance 0.05 mm for the mesh-fitted rest circle).
TEST(ScoringConstructed, AntimesentericParticlesFromTheCuttingPlane) {
  sim::World w(default_scene());
  sim::State& st = sim::testing::edit_state(w);
  st.tools[1].position = {-0.008, 0.006, 0.0075};
  st.tools[2].position = {-0.008, -0.006, 0.0075};
  st.tools[1].orientation = st.tools[2].orientation = sim::Quat{};
  sim::StepResult r;
  r.events.push_back(ev(0, "fire", R"({"layers_cut":5,"limb_a":"A","limb_b":"B"})"));
  SeamObserver so;
  so.after_step(w, {}, r);
  ASSERT_TRUE(so.am_plane_rms_mm);
  double sq = 0;  // independent check from the particle heights
  for (int l = 0; l < 2; ++l)
    for (int i = 0; i < 5; ++i) {
      const double z = st.x[w.limbs()[l].particle(i, l == 0 ? 15 : 5)].z * 1e3;
      sq += (z - 7.5) * (z - 7.5);
    }
  EXPECT_NEAR(*so.am_plane_rms_mm, std::sqrt(sq / 10), 1e-9);
  EXPECT_NEAR(*so.am_plane_rms_mm, 10.0, 0.05);
}

// The leak-risk index grows monotonically with depth mismatch, antimesenteric offset and shorter
// compression, all else fixed (property test over sweeps); the components say which.
TEST(ScoringConstructed, LeakRiskMonotoneInMismatchOffsetAndCompression) {
  const ScoringConfig c = cfg();
  auto index = [&](double depth_b, int jc_a, int64_t lock, double* comp, const std::string& id) {
    SessionData s = session(100);
    s.events = {ev(30000, "fire", fire_payload(52, depth_b, jc_a, 4, lock)),
                ev(30000, "join", R"({"layers_cut":9,"seam_links_added":18})")};
    s.steps = 0;  // no samples: timing and motion are irrelevant here
    std::vector<Metric> m;
    std::vector<Kinematics> kin(3);
    timing_metrics(s, kin, c, m);
    alignment_metrics(s, m);
    handling_metrics(s, m);
    const LeakRisk lr = leak_risk(s, m, false, c);
    for (const LeakComponent& k : lr.components)
      if (k.id == id) *comp = k.score;
    return lr.index;
  };
  double prev = -1, first = 0, comp = 0, prev_comp = -1;
  for (double depth_b = 52; depth_b >= 20; depth_b -= 2) {  // mismatch 0 .. 32 mm
    const double x = index(depth_b, 14, 15000, &comp, "depth_mismatch");
    if (prev < 0) first = x;
    EXPECT_GE(x, prev) << "mismatch " << 52 - depth_b;
    EXPECT_GE(comp, prev_comp);
    prev = x;
    prev_comp = comp;
  }
  EXPECT_GT(prev, first);
  prev = -1;
  prev_comp = -1;
  for (int roll = 0; roll <= 10; ++roll) {  // j_c = 14 .. 4: 0.5 .. 10.5 links from am = 15
    const double x = index(52, 14 - roll, 15000, &comp, "antimesenteric_misalignment");
    if (prev < 0) first = x;
    EXPECT_GE(x, prev) << "roll " << roll;
    EXPECT_GE(comp, prev_comp);
    prev = x;
    prev_comp = comp;
  }
  EXPECT_GT(prev, first);
  prev = -1;
  prev_comp = -1;
  for (int64_t lock = 5000; lock <= 30000; lock += 1000) {  // compression 25 s .. 0 s
    const double x = index(52, 14, lock, &comp, "compression_time");
    if (prev < 0) first = x;
    EXPECT_GE(x, prev) << "compression " << (30000 - lock) * 1e-3;
    EXPECT_GE(comp, prev_comp);
    prev = x;
    prev_comp = comp;
  }
  EXPECT_GT(prev, first);
  EXPECT_NEAR(prev_comp, 1.0, 1e-12);  // fired at the lock: the whole weight
}

// Components from a constructed session: points = weight * score, index = 100 * sum(points) /
// sum(weights); the factors the simulator does not model are listed, never scored.
TEST(ScoringConstructed, LeakRiskArithmeticAndNotAssessed) {
  const ScoringConfig c = cfg();
  SessionData s = session(10);
  s.steps = 0;
  // Compression 7.5 s: (7.5 - 15) / (0 - 15) = 0.5 of weight 25. Depth mismatch 11.5 mm:
  // (11.5 - 3) / (20 - 3) = 0.5 of weight 10. Insertion ratio of the shallower fork 40.5 / 60 =
  // 0.675: (0.675 - 0.8) / (0.3 - 0.8) = 0.25 of weight 15. Everything else fine.
  s.events = {ev(22500, "fire", fire_payload(52, 40.5, 14, 4, 15000)),
              ev(22500, "join", R"({"layers_cut":7,"seam_links_added":14})")};
  std::vector<Metric> m;
  std::vector<Kinematics> kin(3);
  timing_metrics(s, kin, c, m);
  alignment_metrics(s, m);
  handling_metrics(s, m);
  const LeakRisk lr = leak_risk(s, m, false, c);
  double points = 0, weights = 0;
  for (const LeakComponent& k : lr.components) {
    EXPECT_NEAR(k.points, k.weight * k.score, 1e-12) << k.id;
    points += k.points;
    weights += k.weight;
    if (k.id == "compression_time") { EXPECT_NEAR(k.score, 0.5, 1e-12); }
    if (k.id == "depth_mismatch") { EXPECT_NEAR(k.score, 0.5, 1e-12); }
  }
  EXPECT_NEAR(weights, 90, 1e-12);  // staple_line_tension (10) needs the replay: not assessed
  EXPECT_NEAR(lr.index, 100 * (12.5 + 5 + 3.75) / 90, 1e-9);
  EXPECT_EQ(lr.band, "low");
  std::set<std::string> na;
  for (const NotAssessed& n : lr.not_assessed) na.insert(n.id);
  for (const char* id : {"staple_line_tension", "crossing_staple_lines", "multiple_firings", "enterotomy_closure",
                         "perfusion", "mesentery"})
    EXPECT_TRUE(na.count(id)) << id;
  // A join with fewer seam links than 2 L_c is a seam-integrity problem (weight 5, saturates at 1).
  s.events[1] = ev(s.events[1].step, "join", R"({"layers_cut":7,"seam_links_added":12})");
  const LeakRisk bad = leak_risk(s, m, false, c);
  EXPECT_NEAR(bad.index - lr.index, 100 * 5.0 / 90, 1e-9);
  // No fire at all: no anastomosis, every fire-dependent component scores 1 (high band).
  s.events.clear();
  m.clear();
  timing_metrics(s, kin, c, m);
  alignment_metrics(s, m);
  handling_metrics(s, m);
  EXPECT_EQ(leak_risk(s, m, false, c).band, "high");
}
