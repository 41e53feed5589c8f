// Hinge bending (sim/bending.hpp): psi = 2 tan(theta/2) and its gradient against finite
// differences; hinges built on every shared quad edge of the default grid; rest shape has no force.
#include <gtest/gtest.h>

#include "sim/bending.hpp"
#include "sim/world.hpp"

namespace {

using sim::Vec3;

TEST(Bending, GradientMatchesFiniteDifferences) {
  // Two bent quads: edge (0, 1) along x, wings at +-y, lifted to various angles.
  for (double lift : {-0.8, -0.2, 0.0, 0.3, 1.1}) {
    std::vector<Vec3> x = {{0, 0, 0}, {1, 0, 0}, {1.1, 1, 0.1}, {-0.05, 0.9, -0.1},
                           {-0.1, -1, lift}, {0.9, -1.1, lift + 0.2}};
    sim::Hinge h;
    h.p = {0, 1, 2, 3, 4, 5};
    double psi = 0;
    std::array<Vec3, 6> g;
    ASSERT_TRUE(sim::hinge_psi(x, h, &psi, &g));
    const double eps = 1e-6;
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 3; ++k) {
        std::vector<Vec3> xp = x, xm = x;
        xp[i][k] += eps;
        xm[i][k] -= eps;
        double pp = 0, pm = 0;
        ASSERT_TRUE(sim::hinge_psi(xp, h, &pp, nullptr));
        ASSERT_TRUE(sim::hinge_psi(xm, h, &pm, nullptr));
        EXPECT_NEAR(g[i][k], (pp - pm) / (2 * eps), 1e-6) << "lift " << lift << " particle " << i << " axis " << k;
      }
  }
}

TEST(Bending, FlatHingeHasZeroAngleAndFirstOrderStiffness) {
  std::vector<Vec3> x = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, -1, 0}, {1, -1, 0}};
  sim::Hinge h;
  h.p = {0, 1, 2, 3, 4, 5};
  double psi = 1;
  std::array<Vec3, 6> g;
  ASSERT_TRUE(sim::hinge_psi(x, h, &psi, &g));
  EXPECT_EQ(psi, 0.0);
  // A flat wall bends at first order: the wing gradients are normal to the plane, |.| = 1/(2 h).
  EXPECT_NEAR(std::fabs(g[2].z), 0.5, 1e-12);
  EXPECT_NEAR(std::fabs(g[4].z), 0.5, 1e-12);
}

TEST(Bending, DefaultSceneHasAHingeOnEverySharedEdgeAndNoForceAtRest) {
  auto sc = std::make_shared<sim::Scene>(sim::load_scene(std::string(STAPLESIM_SOURCE_DIR) + "/sessions/side_to_side.json"));
  sim::World w(sc);
  const auto& lay = w.limbs()[0];
  const size_t L = lay.layers, C = lay.per_layer;
  // Shared edges per limb: (L - 2) C across in-layer edges, (L - 1) C across cross-layer edges.
  EXPECT_EQ(w.state().hinges.size(), 2 * ((L - 2) * C + (L - 1) * C));
  sim::ForceTerms t;
  sim::bending_terms(w.state(), t);
  ASSERT_EQ(t.stencils.size(), w.state().hinges.size());
  for (const sim::Stencil& s : t.stencils) EXPECT_NEAR(s.phi, 0.0, 1e-12);
  // Stiffness from D = E t^3 / (12 (1 - nu^2)) times |e| / h_e (sim/bending.hpp).
  const auto& m = sc->limbs[0].wall;
  const double D = m.youngs_modulus * m.thickness * m.thickness * m.thickness / (12 * (1 - m.poisson * m.poisson));
  for (const sim::Hinge& h : w.state().hinges) {
    EXPECT_GT(h.stiffness, 0.3 * D);
    EXPECT_LT(h.stiffness, 3 * D);
    EXPECT_NEAR(h.damping, m.beta * h.stiffness, 1e-18);
  }
  // Shear links: both diagonals of every quad.
  size_t shear = 0;
  for (const sim::Link& l : w.state().links) shear += l.kind == sim::LinkKind::Shear;
  EXPECT_EQ(shear, 2 * 2 * (L - 1) * C);
}

}  // namespace
