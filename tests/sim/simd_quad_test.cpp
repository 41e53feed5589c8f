// The AVX2 path's kernels (sim/bending_quad.hpp: four hinges per hinge_psi4; sim/simd_quad.hpp)
// against the scalar sim::hinge_psi and the SSE2 loops (sim/bending_pair.hpp), bit for bit, in every
// lane, over random, extreme (1e+-300, subnormal, overflow), degenerate (zero edges, collapsed wings,
// NaN, inf) and near-fold hinges. Skipped (GTEST_SKIP) on a CPU without AVX2.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "sim/bending.hpp"
#include "sim/bending_pair.hpp"
#include "sim/bending_quad.hpp"
#include "sim/simd_path.hpp"
#include "sim/world.hpp"

#if defined(STAPLESIM_HAVE_AVX2_PATH)
namespace {

using sim::Vec3;
namespace bq = sim::bending_avx2;
namespace bp = sim::STAPLESIM_BENDING_PAIR_NS;

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same(const std::array<Vec3, 6>& a, const std::array<Vec3, 6>& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

STAPLESIM_AVX2 int psi4(const std::vector<Vec3>& x, const sim::Hinge* const h[4], double psi[4],
                         std::array<Vec3, 6>* const g[4]) {
  sim::simd::avx2::F4 p = sim::simd::avx2::splat(-7.0);
  const int m = g ? bq::hinge_psi4<true>(x.data(), h, &p, g) : bq::hinge_psi4<false>(x.data(), h, &p, nullptr);
  _mm256_storeu_pd(psi, p.v);
  return m;
}

#define SKIP_WITHOUT_AVX2()                                                              \
  if (!sim::simd::path_available(sim::simd::Path::avx2)) {                              \
    GTEST_SKIP() << "this CPU has no AVX2: path avx2 not tested";                       \
  }

// Lane k = hinge hs[k]: validity, psi and gradient against hinge_psi; psi alone too. Returns the
// number of valid lanes.
int check_quad(const std::vector<Vec3>& x, const std::array<sim::Hinge, 4>& hs, const char* what) {
  const sim::Hinge* h[4] = {&hs[0], &hs[1], &hs[2], &hs[3]};
  std::array<Vec3, 6> g[4]{};
  std::array<Vec3, 6>* gp[4] = {&g[0], &g[1], &g[2], &g[3]};
  double psi[4], psi0[4];
  const int m = psi4(x, h, psi, gp);
  const int m0 = psi4(x, h, psi0, nullptr);
  EXPECT_EQ(m0, m) << what;
  int valid = 0;
  for (int k = 0; k < 4; ++k) {
    double ps = 0;
    std::array<Vec3, 6> gs{};
    const bool v = sim::hinge_psi(x, hs[k], &ps, &gs);
    EXPECT_EQ((m >> k) & 1, v ? 1 : 0) << what << " lane " << k;
    if (!v) continue;
    ++valid;
    EXPECT_TRUE(same(psi[k], ps)) << what << " lane " << k << ": " << psi[k] << " vs " << ps;
    EXPECT_TRUE(same(psi0[k], ps)) << what << " lane " << k;
    EXPECT_TRUE(same(g[k], gs)) << what << " lane " << k;
  }
  return valid;
}

// Every rotation of the four hinges over the lanes.
int check_rotations(const std::vector<Vec3>& x, const std::array<sim::Hinge, 4>& hs, const char* what) {
  int valid = 0;
  for (int r = 0; r < 4; ++r) valid += check_quad(x, {hs[r % 4], hs[(r + 1) % 4], hs[(r + 2) % 4], hs[(r + 3) % 4]}, what);
  return valid;
}

sim::Hinge hinge(uint32_t o) {
  sim::Hinge h;
  h.p = {o, o + 1, o + 2, o + 3, o + 4, o + 5};
  return h;
}

void bent(std::vector<Vec3>& x, size_t o, double angle, double scale = 1.0) {
  const double cy = -std::cos(angle), cz = std::sin(angle);
  x[o + 0] = Vec3{0, 0, 0} * scale;
  x[o + 1] = Vec3{1, 0, 0} * scale;
  x[o + 2] = Vec3{1.05, 1, 0.02} * scale;
  x[o + 3] = Vec3{-0.03, 0.95, -0.01} * scale;
  x[o + 4] = Vec3{-0.02, cy, cz} * scale;
  x[o + 5] = Vec3{1.01, 1.02 * cy, 1.02 * cz} * scale;
}

const std::array<sim::Hinge, 4> kFour = {hinge(0), hinge(6), hinge(12), hinge(18)};

TEST(SimdQuad, RandomHingesSameBitsAsHingePsi) {
  SKIP_WITHOUT_AVX2();
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> pick(0, 23);
  int valid = 0, checked = 0;
  for (int t = 0; t < 2000; ++t) {
    std::vector<Vec3> x(24);
    const double scale = std::pow(10.0, -6 + 6 * (u(rng) + 1) / 2);
    for (auto& p : x) p = Vec3{u(rng), u(rng), u(rng)} * scale;
    for (int q = 0; q < 4; ++q)
      if ((t + q) % 3 == 0) {
        bent(x, 6 * q, 3.2 * u(rng), scale);
        for (int i = 0; i < 6; ++i) x[6 * q + i] += Vec3{u(rng), u(rng), u(rng)} * (0.2 * scale);
      }
    std::array<sim::Hinge, 4> hs = kFour;
    if (t % 5 == 1)
      for (auto& p : hs[t % 4].p) p = static_cast<uint32_t>(pick(rng));
    valid += check_rotations(x, hs, "random");
    checked += 16;
  }
  EXPECT_GT(valid, checked / 2);
  EXPECT_LT(valid, checked);
}

TEST(SimdQuad, ExtremeScalesSameBitsAsHingePsi) {
  SKIP_WITHOUT_AVX2();
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int t = 0; t < 1500; ++t) {
    std::vector<Vec3> x(24);
    const double scale = std::pow(10.0, 320 * u(rng));
    for (int q = 0; q < 4; ++q) bent(x, 6 * q, 3.2 * u(rng), (t + q) % 2 ? scale : 1.0);
    for (auto& p : x) p += Vec3{u(rng), u(rng), u(rng)} * (0.3 * scale);
    check_rotations(x, kFour, "extreme scale");
  }
  // Subnormal coordinates.
  for (int t = 0; t < 200; ++t) {
    std::vector<Vec3> x(24);
    for (int q = 0; q < 4; ++q) bent(x, 6 * q, 3.2 * u(rng), 1e-310 * (1 + q));
    for (auto& p : x) p += Vec3{u(rng), u(rng), u(rng)} * 4e-320;
    check_rotations(x, kFour, "subnormal");
  }
}

TEST(SimdQuad, DegenerateHingesAsHingePsi) {
  SKIP_WITHOUT_AVX2();
  std::vector<Vec3> x(24);
  bent(x, 0, 0.4);
  bent(x, 6, -0.7);
  bent(x, 12, 1.9);
  bent(x, 18, -2.6);
  const std::vector<Vec3> x0 = x;
  int valid = 0;
  for (int c = 0; c < 6; ++c) {
    x = x0;
    if (c == 0) x[7] = x[6];
    if (c == 1) x[8] = x[9] = x[6];
    if (c == 2) x[10] = x[11] = x[7];
    if (c == 3) x[8] = x[9] = (x[6] + x[7]) * 0.5;
    if (c == 4) x[8] = x[6] + (x[7] - x[6]) * 3.0, x[9] = x[8];
    if (c == 5) x[6] = x[7] = x[8] = x[9] = x[10] = x[11] = Vec3{0.3, 0.2, 0.1};
    valid += check_rotations(x, kFour, "degenerate");
  }
  EXPECT_GE(valid, 6 * 4 * 3);  // the three good hinges in every rotation
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(), 1e300, -1e-300, 4.9e-324};
  for (double v : bad)
    for (int i = 6; i < 12; ++i)
      for (int k = 0; k < 3; ++k) {
        x = x0;
        x[i][k] = v;
        check_rotations(x, kFour, "nan/inf");
      }
  // All four invalid.
  x = x0;
  for (int q = 0; q < 4; ++q) x[6 * q + 1] = x[6 * q];
  EXPECT_EQ(check_rotations(x, kFour, "all invalid"), 0);
}

TEST(SimdQuad, NearFoldLimitAsHingePsi) {
  SKIP_WITHOUT_AVX2();
  std::vector<Vec3> x(24);
  bent(x, 6, 0.3);
  bent(x, 12, -1.0);
  bent(x, 18, 2.0);
  auto valid_at = [&](double angle) {
    bent(x, 0, angle);
    double psi = 0;
    return sim::hinge_psi(x, hinge(0), &psi, nullptr);
  };
  for (double sign : {1.0, -1.0}) {
    double lo = sign * 2.5, hi = sign * 3.1;
    ASSERT_TRUE(valid_at(lo));
    ASSERT_FALSE(valid_at(hi));
    while (true) {
      const double mid = 0.5 * (lo + hi);
      if (mid == lo || mid == hi) break;
      (valid_at(mid) ? lo : hi) = mid;
    }
    int valid = 0;
    double a = lo;
    for (int i = 0; i < 8; ++i) a = std::nextafter(a, -hi);
    for (int i = 0; i < 24; ++i, a = std::nextafter(a, hi)) {
      bent(x, 0, a);
      valid += check_rotations(x, kFour, "near fold");
    }
    EXPECT_GT(valid, 24 * 4 * 3);  // the three partners and some of the angles
    EXPECT_LT(valid, 24 * 4 * 4);  // not all of the angles
  }
}

// The loops (sim/bending.cpp's two paths) on the default scene's state with defects, for every
// range near the edges and the middle: the same stencils and energies as the SSE2 loops.
TEST(SimdQuad, LoopsSameAsTheSse2Loops) {
  SKIP_WITHOUT_AVX2();
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World w(sc);
  sim::State s = w.state();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (auto& p : s.x) p += Vec3{u(rng), u(rng), u(rng)} * 3e-4;
  const size_t nh = s.hinges.size();
  ASSERT_GT(nh, 100u);
  for (size_t i = 0; i < nh; i += 37) s.hinges[i].alive = false;
  for (size_t i = 5; i < nh; i += 53) s.hinges[i].stiffness = 0, s.hinges[i].damping = 0;
  for (size_t i = 11; i < nh; i += 71) s.hinges[i].damping = 0;
  for (size_t i = 13; i < nh; i += 97) s.hinges[i].stiffness = 0;
  for (size_t i : {size_t{3}, size_t{4}, size_t{9}, nh / 2 - 1, nh / 2, nh / 2 + 7, nh - 1}) {
    const sim::Hinge& h = s.hinges[i];
    s.x[h.p[2]] = s.x[h.p[0]];
    s.x[h.p[3]] = s.x[h.p[1]];
  }
  int compared = 0;
  for (size_t lo : {size_t{0}, size_t{1}, size_t{2}, size_t{3}, nh / 2 - 1, nh / 2})
    for (size_t hi : {lo, lo + 1, lo + 2, lo + 3, lo + 4, lo + 5, lo + 7, lo + 9, lo + 36, lo + 38, nh / 2 + 1, nh - 1, nh}) {
      if (hi > nh || hi < lo) continue;
      for (int energy = 0; energy < 2; ++energy) {
        std::vector<sim::Stencil> ref(hi - lo), got(hi - lo);
        double e_ref = -1, e_got = -2;
        const size_t nr = energy ? bp::emit_range<true>(s, lo, hi, ref.data(), &e_ref)
                                 : bp::emit_range<false>(s, lo, hi, ref.data(), nullptr);
        const size_t ng = energy ? bq::emit_range4<true>(s, lo, hi, got.data(), &e_got)
                                 : bq::emit_range4<false>(s, lo, hi, got.data(), nullptr);
        ASSERT_EQ(ng, nr) << lo << " " << hi;
        for (size_t i = 0; i < nr; ++i) {
          ASSERT_EQ(got[i].p, ref[i].p) << i;
          ASSERT_TRUE(same(got[i].g, ref[i].g)) << lo << " " << hi << " " << i;
          ASSERT_EQ(got[i].n, ref[i].n);
          ASSERT_TRUE(same(got[i].phi, ref[i].phi));
          ASSERT_TRUE(same(got[i].k, ref[i].k));
          ASSERT_TRUE(same(got[i].c, ref[i].c));
        }
        if (energy) {
          EXPECT_TRUE(same(e_got, e_ref)) << lo << " " << hi;
        }
        compared += static_cast<int>(nr);
      }
      EXPECT_TRUE(same(bq::energy_range4(s, lo, hi), bp::energy_range(s, lo, hi))) << lo << " " << hi;
    }
  EXPECT_GT(compared, 1000);
}

}  // namespace
#endif
