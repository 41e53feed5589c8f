// The runtime-selected SIMD path (sim/simd_path.hpp): STAPLESIM_SIMD parsing, the test override, and
// the same session on every path the machine has, World::hash() compared after every step (the path
// is not state: every path does the same IEEE operations in the same order on each lane).
//
// Why the session test can fail: an AVX2 kernel that fused a multiply-add, summed in another order,
// took a lane from the wrong hinge, emitted a stencil for an invalid lane or dropped a valid one
// changes a force's last bits within a step; the implicit solve amplifies it into x and v, which
// World::hash() covers to the bit. The compared span has the limbs on the table (contact), the hinges
// and the fire with the split and join of the expert trajectory.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <random>
#include <memory>
#include <string>
#include <vector>

#include "record/fingerprint.hpp"
#include "sim/bending.hpp"
#include "sim/input_source.hpp"
#include "sim/integrator.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/simd_path.hpp"
#include "sim/step_loop.hpp"
#include "sim/world.hpp"

namespace {

namespace simd = sim::simd;
const std::string kSrc = STAPLESIM_SOURCE_DIR;

TEST(SimdPath, EnvironmentParsing) {
  std::string_view w;
  const simd::Path best = simd::best_path();
  EXPECT_EQ(simd::resolve_path(nullptr, &w), best);
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(simd::resolve_path("", &w), best);
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(simd::resolve_path("auto", &w), best);
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(simd::resolve_path(simd::path_name(simd::Path::portable), &w), simd::Path::portable);
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(simd::resolve_path("avx512", &w), best);
  EXPECT_NE(w.find("STAPLESIM_SIMD=avx512"), std::string_view::npos) << w;
  EXPECT_NE(w.find(std::string("using ") + simd::path_name(best)), std::string_view::npos) << w;
  EXPECT_EQ(simd::resolve_path("AVX2", &w), best);  // names are lower case
  EXPECT_FALSE(w.empty());
  if (simd::path_available(simd::Path::avx2)) {
    EXPECT_EQ(best, simd::Path::avx2);
    EXPECT_EQ(simd::resolve_path("avx2", &w), simd::Path::avx2);
    EXPECT_TRUE(w.empty());
  } else {
    EXPECT_EQ(best, simd::Path::portable);
    EXPECT_EQ(simd::resolve_path("avx2", &w), simd::Path::portable);
    EXPECT_NE(w.find("no AVX2"), std::string_view::npos) << w;
  }
#if defined(__x86_64__)
  EXPECT_STREQ(simd::path_name(simd::Path::portable), "sse2");
#endif
  EXPECT_STREQ(simd::path_name(simd::Path::avx2), "avx2");
  EXPECT_TRUE(simd::path_available(simd::Path::portable));
}

TEST(SimdPath, OverrideForTests) {
  simd::set_path_override(simd::Path::portable);
  EXPECT_EQ(simd::active_path(), simd::Path::portable);
  EXPECT_STREQ(simd::active_path_name(), simd::path_name(simd::Path::portable));
  if (simd::path_available(simd::Path::avx2)) {
    simd::set_path_override(simd::Path::avx2);
    EXPECT_EQ(simd::active_path(), simd::Path::avx2);
    EXPECT_STREQ(simd::active_path_name(), "avx2");
  }
  simd::clear_path_override();
  // Without the override: STAPLESIM_SIMD (CI may set it) or the CPU's best.
  EXPECT_EQ(simd::active_path(), simd::resolve_path(std::getenv("STAPLESIM_SIMD")));
}

// The path a session was recorded on is in its build fingerprint (meta build_simd_path).
TEST(SimdPath, RecordedInTheFingerprint) {
  EXPECT_EQ(record::current_build().simd_path, std::string(simd::active_path_name()));
  simd::set_path_override(simd::Path::portable);
  EXPECT_EQ(record::current_build().simd_path, std::string(simd::path_name(simd::Path::portable)));
  if (simd::path_available(simd::Path::avx2)) {
    simd::set_path_override(simd::Path::avx2);
    EXPECT_EQ(record::current_build().simd_path, "avx2");
  }
  simd::clear_path_override();
}

// The implicit integrator's AVX2 kernels (the CG product's hinge rows, the x/r update, the link
// lengths) and the hinge kernel on the same states as the SSE2 path, one step at a time from states
// perturbed by random jitters (most steps: hinges, table and limb contacts act): the same x, v,
// warm starts, iterations and residual to the bit.
TEST(SimdPath, ImplicitStepSameBitsOnEveryPath) {
  if (!simd::path_available(simd::Path::avx2)) GTEST_SKIP() << "this CPU has no AVX2: path avx2 not tested";
  auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  sim::World w(sc);
  sim::IntegratorParams ip = sc->integrator;
  ip.threads = 1;
  auto one = sim::make_implicit_euler(ip), two = sim::make_implicit_euler(ip);
  sim::State s1 = w.state();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  sim::TissueContact contact;
  int iterations = 0;
  for (int k = 0; k < 300; ++k) {
    if (k % 50 == 25)  // a kick: the solve works harder
      for (auto& p : s1.x) p += sim::Vec3{u(rng), u(rng), u(rng)} * 2e-4;
    sim::State s2 = s1;
    sim::IntegratorStats a, b;
    sim::ForceTerms t1, t2;
    simd::set_path_override(simd::Path::portable);
    sim::bending_terms(s1, t1, nullptr);
    contact.terms(*sc, s1, w.particle_radius(), w.particle_limb(), t1, nullptr);
    one->advance(*sc, s1, &a, &t1);
    simd::set_path_override(simd::Path::avx2);
    sim::bending_terms(s2, t2, nullptr);
    contact.terms(*sc, s2, w.particle_radius(), w.particle_limb(), t2, nullptr);
    two->advance(*sc, s2, &b, &t2);
    simd::clear_path_override();
    ASSERT_EQ(t1.stencils.size(), t2.stencils.size()) << "step " << k;
    ASSERT_EQ(a.iterations, b.iterations) << "step " << k;
    ASSERT_EQ(std::memcmp(&a.residual, &b.residual, sizeof(double)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.x.data(), s2.x.data(), s1.x.size() * sizeof(sim::Vec3)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.v.data(), s2.v.data(), s1.v.size() * sizeof(sim::Vec3)), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(s1.warm_dv.data(), s2.warm_dv.data(), s1.x.size() * sizeof(sim::Vec3)), 0) << "step " << k;
    iterations += a.iterations;
  }
  EXPECT_GT(iterations, 300);  // CG ran (several iterations a step on average)
}

void step_one(sim::World& w, sim::InputSource& src) {
  sim::RunLimits lim;
  lim.end_step = w.step_count() + 1;
  sim::run_steps(w, &src, {}, lim);
}

// One world per path in lock step (the override switched before each world's step), hashes
// compared after every step: the first 1.5 s from the initial state (the limbs fall onto the table:
// contact, hinges), then from 47.5 s (reached once, on the default path) through the fire and the
// join to 0.5 s after it.
TEST(SimdPath, ExpertSessionSameHashEveryStepOnEveryPath) {
  std::vector<simd::Path> paths = {simd::Path::portable};
  if (simd::path_available(simd::Path::avx2)) paths.push_back(simd::Path::avx2);
  else std::printf("path avx2 not available on this CPU: only %s compared\n", simd::path_name(simd::Path::portable));
  if (paths.size() < 2) GTEST_SKIP() << "this CPU has no AVX2: path avx2 not tested (only one path here)";
  auto sc = std::make_shared<const sim::Scene>(sim::load_scene(kSrc + "/sessions/side_to_side.json"));
  auto model = sim::Model::compile(sc);
  const std::string traj = kSrc + "/sessions/expert.trajectory.json";
  int64_t compared = 0;
  auto lock_step = [&](std::vector<std::unique_ptr<sim::World>>& ws,
                       std::vector<std::unique_ptr<sim::InputSource>>& srcs, int64_t end, int64_t after_join) {
    const uint64_t topo0 = ws[0]->state().topology_version;
    int64_t joined = -1;
    while (ws[0]->step_count() < end) {
      for (size_t i = 0; i < paths.size(); ++i) {
        simd::set_path_override(paths[i]);
        step_one(*ws[i], *srcs[i]);
      }
      simd::clear_path_override();
      for (size_t i = 1; i < paths.size(); ++i)
        if (ws[i]->hash() != ws[0]->hash()) {
          ADD_FAILURE() << "path " << simd::path_name(paths[i]) << " differs from " << simd::path_name(paths[0])
                        << " after step " << ws[0]->step_count();
          return joined;
        }
      EXPECT_FALSE(ws[0]->stopped());
      ++compared;
      if (joined < 0 && ws[0]->state().topology_version != topo0) joined = ws[0]->step_count();
      if (after_join > 0 && joined >= 0 && ws[0]->step_count() >= joined + after_join) break;
    }
    return joined;
  };
  {
    std::vector<std::unique_ptr<sim::World>> ws;
    std::vector<std::unique_ptr<sim::InputSource>> srcs;
    for (size_t i = 0; i < paths.size(); ++i) {
      ws.push_back(std::make_unique<sim::World>(model));
      srcs.push_back(sim::open_trajectory(traj, *sc));
    }
    lock_step(ws, srcs, 1500, 0);
  }
  ASSERT_EQ(compared, 1500);
  const int64_t t0 = 47500;
  sim::World pre(model);
  {
    auto src = sim::open_trajectory(traj, *sc);
    sim::RunLimits lim;
    lim.end_step = t0;
    sim::run_steps(pre, src.get(), {}, lim);
  }
  ASSERT_EQ(pre.step_count(), t0);
  std::vector<std::unique_ptr<sim::World>> ws;
  std::vector<std::unique_ptr<sim::InputSource>> srcs;
  for (size_t i = 0; i < paths.size(); ++i) {
    ws.push_back(std::make_unique<sim::World>(model, pre.state()));
    srcs.push_back(sim::open_trajectory(traj, *sc));
    for (int64_t k = 0; k < t0; ++k) {  // the source to step t0
      sim::InputFrame f;
      srcs.back()->next(k, f);
    }
  }
  const int64_t joined = lock_step(ws, srcs, 55000, 500);
  ASSERT_GE(joined, 0) << "the expert trajectory fired no staple before 55 s";
  EXPECT_FALSE(ws[0]->state().cubes.empty());
  std::printf("compared %lld steps on %zu paths; joined at step %lld; hash %016llx\n",
              static_cast<long long>(compared), paths.size(), static_cast<long long>(joined),
              static_cast<unsigned long long>(ws[0]->hash()));
}

}  // namespace
