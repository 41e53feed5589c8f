// The implicit integrator's pair arithmetic (sim/simd_pair.hpp: (x, y) of a block row in one SSE2
// register) must give the same bits as its scalar F2: this file compiles the implicit integrator's
// sources a second time with STAPLESIM_SCALAR (namespace sim::implicit_scalar, factory
// make_implicit_euler_scalar) and runs both on the same states.
#include "sim/integrator.hpp"
#define STAPLESIM_SCALAR 1
#include "sim/implicit_assembly.cpp"
#include "sim/implicit_cg.cpp"
#include "sim/implicit_preconditioner.cpp"
#include "sim/integrator_implicit.cpp"
#undef STAPLESIM_SCALAR

#include <gtest/gtest.h>

#include <cstring>

#include "sim/bending.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

bool same_bits(const std::vector<sim::Vec3>& a, const std::vector<sim::Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(sim::Vec3)) == 0;
}

TEST(ImplicitScalar, SameBitsAsTheSse2Code) {
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World w(sc);
  sim::State s1 = w.state();
  // A grasp-like anchor and a link to a pinned particle exercise every branch of the assembly.
  sim::AnchorSpring an;
  an.particle = 3;
  an.tool = 0;
  an.local = {0.001, -0.002, 0.0005};
  an.stiffness = 20;
  an.damping = 0.02;
  s1.anchors.push_back(an);
  s1.tools[0].position = s1.x[3] + sim::Vec3{0.004, 0.001, 0.01};
  s1.tools[0].velocity = {0.05, 0, 0.02};
  sim::State s2 = s1;
  auto simd = sim::make_implicit_euler(sc->integrator);
  auto scalar = sim::make_implicit_euler_scalar(sc->integrator);
  int iterations = 0;
  sim::TissueContact contact;
  for (int k = 0; k < 300; ++k) {
    sim::IntegratorStats a, b;
    // Hinges and contacts (the force-term stencils and the table penalty) from the same state.
    sim::ForceTerms t;
    sim::bending_terms(s1, t);
    contact.terms(*sc, s1, w.particle_radius(), w.particle_limb(), t, nullptr);
    simd->advance(*sc, s1, &a, &t);
    scalar->advance(*sc, s2, &b, &t);
    ASSERT_EQ(a.iterations, b.iterations) << "step " << k;
    ASSERT_EQ(std::memcmp(&a.residual, &b.residual, sizeof(double)), 0) << "step " << k;
    ASSERT_TRUE(same_bits(s1.x, s2.x)) << "step " << k;
    ASSERT_TRUE(same_bits(s1.v, s2.v)) << "step " << k;
    ASSERT_TRUE(same_bits(s1.warm_dv, s2.warm_dv)) << "step " << k;
    ASSERT_TRUE(same_bits(s1.warm_dv_prev, s2.warm_dv_prev)) << "step " << k;
    iterations += a.iterations;
  }
  EXPECT_GT(iterations, 300);  // the solver did work
}

}  // namespace
