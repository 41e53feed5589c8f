// The XPBD integrator's paired projections (sim/simd_pair.hpp's F2: two links per SSE2 register)
// must give the same bits as the scalar F2: this file compiles sim/integrator_xpbd.cpp a second
// time with STAPLESIM_SCALAR (factory renamed) and runs both on the same states.
#include "sim/integrator.hpp"  // first, so that the rename below only touches the second definition
namespace sim {
std::unique_ptr<Integrator> make_xpbd_scalar(const IntegratorParams& p);
}
#define STAPLESIM_SCALAR 1
#define make_xpbd make_xpbd_scalar
#include "sim/integrator_xpbd.cpp"
#undef make_xpbd
#undef STAPLESIM_SCALAR

#include <gtest/gtest.h>

#include <cstring>

#include "sim/bending.hpp"
#include "sim/world.hpp"

namespace {

bool same_bits(const std::vector<sim::Vec3>& a, const std::vector<sim::Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(sim::Vec3)) == 0;
}

TEST(XpbdScalar, SameBitsAsTheSse2Code) {
  sim::Scene scene = sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json");
  scene.integrator.kind = sim::IntegratorKind::Xpbd;
  auto sc = std::make_shared<const sim::Scene>(std::move(scene));
  sim::World w(sc);
  sim::State s1 = w.state();
  // A grasp-like anchor exercises the anchor path beside the links.
  sim::AnchorSpring an;
  an.particle = 3;
  an.tool = 0;
  an.local = {0.001, -0.002, 0.0005};
  an.stiffness = 20;
  an.damping = 0.02;
  s1.anchors.push_back(an);
  s1.tools[0].position = s1.x[3] + sim::Vec3{0.004, 0.001, 0.01};
  s1.tools[0].velocity = {0.05, 0, 0.02};
  // Two coincident particles: a zero-length link takes the one-by-one branch of a pair.
  s1.x[41] = s1.x[40];
  sim::State s2 = s1;
  auto paired = sim::make_xpbd(sc->integrator);
  auto scalar = sim::make_xpbd_scalar(sc->integrator);
  double moved = 0;
  for (int k = 0; k < 300; ++k) {
    sim::IntegratorStats a, b;
    sim::ForceTerms t;
    sim::bending_terms(s1, t);
    const sim::Vec3 before = s1.x[100];
    paired->advance(*sc, s1, &a, &t);
    scalar->advance(*sc, s2, &b, &t);
    ASSERT_EQ(a.iterations, b.iterations) << "step " << k;
    ASSERT_TRUE(same_bits(s1.x, s2.x)) << "step " << k;
    ASSERT_TRUE(same_bits(s1.v, s2.v)) << "step " << k;
    moved += sim::norm(s1.x[100] - before);
  }
  EXPECT_GT(moved, 1e-4);  // the limb moved (m): the comparison is not of two resting states
}

}  // namespace
