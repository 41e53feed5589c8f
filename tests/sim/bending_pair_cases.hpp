// Shared cases of tests/sim/bending_pair_test.cpp (SSE2 F2) and bending_scalar_test.cpp (the
// scalar F2, STAPLESIM_SCALAR): sim/bending_pair.hpp's paired hinge kernel and its loops against
// the scalar sim::hinge_psi and a scalar reference loop, bit for bit. The including file defines
// BENDING_PAIR_SUITE (the test suite name) and includes sim/bending_pair.hpp first.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "sim/bending.hpp"
#include "sim/world.hpp"

namespace {

namespace bp = sim::STAPLESIM_BENDING_PAIR_NS;
using sim::Vec3;

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same(const std::array<Vec3, 6>& a, const std::array<Vec3, 6>& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Lane lo = hinge a, lane hi = hinge b, against hinge_psi of each (validity, psi, gradient; psi
// alone without the gradient too). Returns the number of valid lanes.
int check_pair(const std::vector<Vec3>& x, const sim::Hinge& a, const sim::Hinge& b, const char* what) {
  double pa = 0, pb = 0;
  std::array<Vec3, 6> ga{}, gb{};
  const bool va = sim::hinge_psi(x, a, &pa, &ga), vb = sim::hinge_psi(x, b, &pb, &gb);
  double qa = 0, qb = 0;
  EXPECT_EQ(sim::hinge_psi(x, a, &qa, nullptr), va);
  EXPECT_EQ(sim::hinge_psi(x, b, &qb, nullptr), vb);
  sim::simd::F2 psi = sim::simd::zero();
  std::array<Vec3, 6> g2a{}, g2b{};
  const int m = bp::hinge_psi2<true>(x.data(), a, b, &psi, &g2a, &g2b);
  EXPECT_EQ(m & 1, va ? 1 : 0) << what;
  EXPECT_EQ(m & 2, vb ? 2 : 0) << what;
  if (va) {
    EXPECT_TRUE(same(sim::simd::lo(psi), pa)) << what << ": " << sim::simd::lo(psi) << " vs " << pa;
    EXPECT_TRUE(same(g2a, ga)) << what;
  }
  if (vb) {
    EXPECT_TRUE(same(sim::simd::hi(psi), pb)) << what << ": " << sim::simd::hi(psi) << " vs " << pb;
    EXPECT_TRUE(same(g2b, gb)) << what;
  }
  sim::simd::F2 psi0 = sim::simd::zero();
  const int m0 = bp::hinge_psi2<false>(x.data(), a, b, &psi0, nullptr, nullptr);
  EXPECT_EQ(m0, m) << what;
  if (va) {
    EXPECT_TRUE(same(sim::simd::lo(psi0), pa)) << what;
  }
  if (vb) {
    EXPECT_TRUE(same(sim::simd::hi(psi0), pb)) << what;
  }
  return (va ? 1 : 0) + (vb ? 1 : 0);
}

// Both lane positions.
int check_both_orders(const std::vector<Vec3>& x, const sim::Hinge& a, const sim::Hinge& b, const char* what) {
  return check_pair(x, a, b, what) + check_pair(x, b, a, what);
}

sim::Hinge hinge(uint32_t o) {
  sim::Hinge h;
  h.p = {o, o + 1, o + 2, o + 3, o + 4, o + 5};
  return h;
}

// A bent hinge: edge along x, wing A at +y, wing B rotated by `angle` about the edge from -y
// (angle 0: flat; towards pi: folded onto wing A).
void bent(std::vector<Vec3>& x, size_t o, double angle, double scale = 1.0) {
  const double cy = -std::cos(angle), cz = std::sin(angle);
  x[o + 0] = Vec3{0, 0, 0} * scale;
  x[o + 1] = Vec3{1, 0, 0} * scale;
  x[o + 2] = Vec3{1.05, 1, 0.02} * scale;
  x[o + 3] = Vec3{-0.03, 0.95, -0.01} * scale;
  x[o + 4] = Vec3{-0.02, cy, cz} * scale;
  x[o + 5] = Vec3{1.01, 1.02 * cy, 1.02 * cz} * scale;
}

TEST(BENDING_PAIR_SUITE, RandomHingesSameBitsAsHingePsi) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> pick(0, 11);
  int valid = 0, checked = 0;
  for (int t = 0; t < 4000; ++t) {
    std::vector<Vec3> x(12);
    const double scale = std::pow(10.0, -6 + 6 * (u(rng) + 1) / 2);  // 1e-6 .. 1
    for (auto& p : x) p = Vec3{u(rng), u(rng), u(rng)} * scale;
    if (t % 3 == 0) {  // mostly a plausible hinge: bent at a random angle, jittered
      bent(x, 0, 3.2 * u(rng), scale);
      for (int i = 0; i < 6; ++i) x[i] += Vec3{u(rng), u(rng), u(rng)} * (0.2 * scale);
    }
    sim::Hinge a = hinge(0), b = hinge(6);
    if (t % 5 == 1)  // random (possibly repeated: degenerate) particles
      for (auto& p : b.p) p = static_cast<uint32_t>(pick(rng));
    valid += check_both_orders(x, a, b, "random");
    checked += 4;
  }
  EXPECT_GT(valid, checked / 2);  // most are valid hinges
  EXPECT_LT(valid, checked);      // some are not
}

TEST(BENDING_PAIR_SUITE, ExtremeScalesSameBitsAsHingePsi) {
  // Subnormal products, overflow to infinity in the squares (le2, a1, a2) and in between.
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int t = 0; t < 3000; ++t) {
    std::vector<Vec3> x(12);
    const double scale = std::pow(10.0, 320 * u(rng));
    bent(x, 0, 3.2 * u(rng), scale);
    bent(x, 6, 3.2 * u(rng), t % 2 ? scale : 1.0);
    for (auto& p : x) p += Vec3{u(rng), u(rng), u(rng)} * (0.3 * scale);
    check_both_orders(x, hinge(0), hinge(6), "extreme scale");
  }
}

TEST(BENDING_PAIR_SUITE, DegenerateHingesAsHingePsi) {
  std::vector<Vec3> x(12);
  bent(x, 0, 0.4);
  bent(x, 6, -0.7);
  const sim::Hinge ok = hinge(0);
  const std::vector<Vec3> x0 = x;
  int valid = 0;
  // Zero-length edge, collapsed quads (a wing on the edge line), a wing's pair on one point.
  for (int c = 0; c < 6; ++c) {
    x = x0;
    if (c == 0) x[7] = x[6];                       // e1 = e0
    if (c == 1) x[8] = x[9] = x[6];                // wing A's midpoint on e0
    if (c == 2) x[10] = x[11] = x[7];              // wing B's midpoint on e1
    if (c == 3) x[8] = x[9] = (x[6] + x[7]) * 0.5;  // on the edge's middle
    if (c == 4) x[8] = x[6] + (x[7] - x[6]) * 3.0, x[9] = x[8];  // on the edge line, outside
    if (c == 5) x[6] = x[7] = x[8] = x[9] = x[10] = x[11] = Vec3{0.3, 0.2, 0.1};  // all one point
    valid += check_both_orders(x, ok, hinge(6), "degenerate");
  }
  EXPECT_GE(valid, 12);  // the good lane (a collinear wing may round to a tiny area)
  // NaN and infinite coordinates in every particle of the second hinge.
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(), 1e200, -1e-300};
  for (double v : bad)
    for (int i = 6; i < 12; ++i)
      for (int k = 0; k < 3; ++k) {
        x = x0;
        x[i][k] = v;
        check_both_orders(x, ok, hinge(6), "nan/inf");
      }
}

TEST(BENDING_PAIR_SUITE, NearFoldLimitAsHingePsi) {
  // Bisect the folding angle to the last representable step across 1 + cos(theta) = kFoldLimit,
  // then check the angles around it (both sides) in both lanes, with a valid and an invalid partner.
  std::vector<Vec3> x(12);
  bent(x, 6, 0.3);
  auto valid_at = [&](double angle) {
    bent(x, 0, angle);
    double psi = 0;
    return sim::hinge_psi(x, hinge(0), &psi, nullptr);
  };
  for (double sign : {1.0, -1.0}) {
    double lo = sign * 2.5, hi = sign * 3.1;  // valid at lo, folded at hi
    ASSERT_TRUE(valid_at(lo));
    ASSERT_FALSE(valid_at(hi));
    while (true) {
      const double mid = 0.5 * (lo + hi);
      if (mid == lo || mid == hi) break;
      (valid_at(mid) ? lo : hi) = mid;
    }
    int valid = 0;
    double a = lo;
    for (int i = 0; i < 8; ++i) a = std::nextafter(a, -hi);  // a few ulps inside
    for (int i = 0; i < 24; ++i, a = std::nextafter(a, hi)) {
      bent(x, 0, a);
      valid += check_both_orders(x, hinge(0), hinge(6), "near fold");
      x[6 + 4] = x[6 + 5] = x[6];  // an invalid partner
      valid += check_both_orders(x, hinge(0), hinge(6), "near fold, invalid partner");
      bent(x, 6, 0.3);
    }
    EXPECT_GT(valid, 24 * 2);  // the partner and some of the angles
    EXPECT_LT(valid, 24 * 6);  // not all of the angles
  }
}

// The default scene's state, bent and jittered, with a few hinges dead, without stiffness and
// damping, folded or collapsed, so that every branch of the loops runs.
sim::State test_state(bool defects = true) {
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World w(sc);
  sim::State s = w.state();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (auto& p : s.x) p += Vec3{u(rng), u(rng), u(rng)} * 3e-4;
  const size_t nh = s.hinges.size();
  if (!defects) return s;
  for (size_t i = 0; i < nh; i += 37) s.hinges[i].alive = false;
  for (size_t i = 5; i < nh; i += 53) s.hinges[i].stiffness = 0, s.hinges[i].damping = 0;
  for (size_t i = 11; i < nh; i += 71) s.hinges[i].damping = 0;
  for (size_t i = 13; i < nh; i += 97) s.hinges[i].stiffness = 0;
  // Collapse a few hinges' wings onto their edge (invalid psi); both halves of the hinges.
  for (size_t i : {size_t{3}, size_t{4}, nh / 2 - 1, nh / 2, nh / 2 + 7, nh - 1}) {
    const sim::Hinge& h = s.hinges[i];
    s.x[h.p[2]] = s.x[h.p[0]];
    s.x[h.p[3]] = s.x[h.p[1]];
  }
  return s;
}

// bending_terms' scalar loop before the pairs (and bending_energy's), the reference.
void reference_terms(const sim::State& s, size_t lo, size_t hi, std::vector<sim::Stencil>& o) {
  for (size_t i = lo; i < hi; ++i) {
    const sim::Hinge& h = s.hinges[i];
    if (!h.alive || !(h.stiffness > 0 || h.damping > 0)) continue;
    sim::Stencil st;
    double psi = 0;
    if (!sim::hinge_psi(s.x, h, &psi, &st.g)) continue;
    st.p = h.p;
    st.n = 6;
    st.phi = psi - h.rest;
    st.k = h.stiffness;
    st.c = h.damping;
    o.push_back(st);
  }
}
double reference_energy(const sim::State& s, size_t lo, size_t hi) {
  double sum = 0;
  for (size_t i = lo; i < hi; ++i) {
    const sim::Hinge& h = s.hinges[i];
    if (!h.alive) continue;
    double psi = 0;
    if (!sim::hinge_psi(s.x, h, &psi, nullptr)) continue;
    sum += 0.5 * h.stiffness * (psi - h.rest) * (psi - h.rest);
  }
  return sum;
}

void expect_same_stencils(const std::vector<sim::Stencil>& a, const std::vector<sim::Stencil>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].p, b[i].p) << i;
    ASSERT_TRUE(same(a[i].g, b[i].g)) << i;
    ASSERT_EQ(a[i].n, b[i].n) << i;
    ASSERT_TRUE(same(a[i].phi, b[i].phi)) << i;
    ASSERT_TRUE(same(a[i].k, b[i].k)) << i;
    ASSERT_TRUE(same(a[i].c, b[i].c)) << i;
  }
}

TEST(BENDING_PAIR_SUITE, LoopsSameAsTheScalarLoop) {
  const sim::State s = test_state();
  const size_t nh = s.hinges.size();
  ASSERT_GT(nh, 100u);
  // Every range start and end near the edges and the middle (odd and even counts, pairs across
  // dead hinges).
  for (size_t lo : {size_t{0}, size_t{1}, size_t{2}, size_t{3}, nh / 2 - 1, nh / 2})
    for (size_t hi : {lo, lo + 1, lo + 2, lo + 3, lo + 4, lo + 5, lo + 36, lo + 38, nh / 2 + 1, nh - 1, nh}) {
      if (hi > nh || hi < lo) continue;
      std::vector<sim::Stencil> ref, got, got_e;
      reference_terms(s, lo, hi, ref);
      bp::emit_range<false>(s, lo, hi, got, nullptr);
      expect_same_stencils(got, ref);
      double e = -1;
      bp::emit_range<true>(s, lo, hi, got_e, &e);
      expect_same_stencils(got_e, ref);
      EXPECT_TRUE(same(e, reference_energy(s, lo, hi))) << lo << " " << hi;
      EXPECT_TRUE(same(bp::energy_range(s, lo, hi), reference_energy(s, lo, hi))) << lo << " " << hi;
    }
}

}  // namespace
