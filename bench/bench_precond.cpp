// staplesim bench precond: a feasibility measurement for issue 16's preconditioner, not a solver
// the simulator uses. The implicit Euler system of one step (sim/implicit_system.hpp, assembled
// exactly as the integrator does) is written out as an Eigen sparse matrix and solved by
// preconditioned CG with the integrator's stop rule (|r| < tol max(|b|, |dt M g|)) under three
// preconditioners:
//   block Jacobi        the integrator's own (inverse 3 x 3 diagonal blocks, sys.pre);
//   additive two-level  z = D^-1 r + P A_c^-1 P^T r;
//   two-level V(nu,nu)  nu damped block-Jacobi sweeps (omega = 1 / rho(D^-1 A)), coarse correction,
//                       nu sweeps again (symmetric, so CG may use it), nu = 1 and 2,
// with P the piecewise-constant prolongation onto 2 x 2 aggregates of each limb's (layer, ring
// position) grid and A_c = P^T A P solved exactly (Eigen's SimplicialLDLT). Counts are taken from a
// zero start and from the integrator's warm start (the previous step's dv); the block-Jacobi warm
// count is shown beside the integrator's own count for the same step.
// What it answers: whether an aggregation hierarchy keeps the iteration count flat as the grid grows
// (block Jacobi grows like N); what it does not: the cost of a per-step coarse factorisation (an
// exact coarse solve at N / 2 is far too dear, which is why a real implementation needs more levels).
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "bench/stepping.hpp"
#include "sim/bending.hpp"
#include "sim/implicit_system.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

using SpMat = Eigen::SparseMatrix<double>;
using Vec = Eigen::VectorXd;
using Trip = Eigen::Triplet<double>;
namespace I = sim::implicit;

struct Row {
  int n = 0;
  size_t dofs = 0, coarse = 0;
  double rho = 0;
  int solver = 0;          // the integrator's own CG iterations for this step
  int it[2][2][4] = {};    // [warm][tol 1e-4, 1e-6][block Jacobi, additive, V(1,1), V(2,2)]
};

void block(std::vector<Trip>& t, const std::vector<char>& pin, uint32_t a, uint32_t b, const double B[9], double s) {
  if (pin[a] || pin[b]) return;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t.emplace_back(3 * a + r, 3 * b + c, s * B[3 * r + c]);
}

Row measure(const sim::Scene& base, int N, int settle) {
  Row row;
  row.n = N;
  sim::Scene sc0 = bench::resized(base, N, N);
  for (auto& l : sc0.limbs) l.rings = 2;
  sc0.integrator.kind = sim::IntegratorKind::ImplicitEuler;
  // The default cap (100) stops the 80 x 80 grid in its first step (capped CG, energy check).
  sc0.integrator.cg_max_iterations = 1000;
  auto sc = std::make_shared<const sim::Scene>(std::move(sc0));
  sim::World w(sc);
  bench::step_n(w, settle);
  sim::State s = w.state();
  sim::ForceTerms terms;
  sim::bending_terms(s, terms);
  if (sc->contact.present) {
    sim::TissueContact tc;
    tc.terms(*sc, s, w.particle_radius(), w.particle_limb(), terms, nullptr, &w.model().initial_state().x);
  }
  I::AssemblyParams ap;
  ap.dt = sc->dt;
  ap.compensate = sc->damping_model == sim::DampingModel::CompensateNumerical;
  // The integrator's one-thread sequence (sim/integrator_implicit.cpp): part 0 = the first limb.
  I::System sys;
  const uint32_t split = w.limbs().size() > 1 ? w.limbs()[1].first_particle : static_cast<uint32_t>(s.x.size());
  I::assemble_prepare(s, split, sys);
  for (int p = 0; p < 2; ++p) I::assemble_scan(p, s, &terms, sys);
  for (int p = 0; p < 2; ++p) I::assemble_part(p, *sc, s, &terms, ap, sys);
  I::assemble_cross(*sc, s, &terms, ap, sys);
  for (int p = 0; p < 2; ++p) I::precondition_part(p, s, sys);
  I::precondition_cross(s, sys);
  for (int p = 0; p < 2; ++p) I::invert_part(p, sys);
  bool stable = !w.stopped();
  std::string reason = "stopped in the settling steps";
  bench::step_n(w, 1, [&](const sim::World&, const sim::InputFrame&, const sim::StepResult& r) {
    row.solver = r.integrator.iterations;
    stable = stable && r.stable;
    if (!r.stable) reason = r.stability.reason;
  });
  if (!stable) std::fprintf(stderr, "  %dx%d: world unstable (%s)\n", N, N, reason.c_str());

  const size_t n = s.x.size(), dim = 3 * n;
  row.dofs = dim;
  std::vector<char> pin(n, 0);
  for (size_t i = 0; i < n; ++i) pin[i] = !(s.inv_mass[i] > 0);
  std::vector<Trip> t;
  for (size_t i = 0; i < n; ++i) {
    if (pin[i]) {
      for (int k = 0; k < 3; ++k) t.emplace_back(3 * i + k, 3 * i + k, 1.0);
      continue;
    }
    const I::Sym3& d = sys.diag[i];
    const double B[9] = {d.xx, d.xy, d.xz, d.xy, d.yy, d.yz, d.xz, d.yz, d.zz};
    block(t, pin, i, i, B, 1);
  }
  for (const I::Part& part : sys.part)
    for (size_t k = 0; k < part.nc; ++k) {
      const I::CoupledLink& c = part.coupled[k];
      const double B[9] = {c.xx, c.xy, c.xz, c.xy, c.yy, c.yz, c.xz, c.yz, c.zz};
      block(t, pin, c.a, c.a, B, 1);
      block(t, pin, c.b, c.b, B, 1);
      block(t, pin, c.a, c.b, B, -1);
      block(t, pin, c.b, c.a, B, -1);
    }
  auto rank1 = [&](int m, const uint32_t* p, const double* const* g, double wgt) {
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) {
        double B[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) B[3 * r + c] = wgt * g[i][r] * g[j][c];
        block(t, pin, p[i], p[j], B, 1);
      }
  };
  for (const I::Part& part : sys.part) {
    for (size_t k = 0; k < part.nh; ++k) {
      const I::HingeRow& h = part.hinge[k];
      const double* g[6] = {h.g, h.g + 3, h.g + 6, h.g + 6, h.g + 9, h.g + 9};
      rank1(6, h.p, g, h.w);
    }
    for (size_t k = 0; k < part.ng; ++k) {
      const I::StencilRow& st = part.general[k];
      const double* g[6] = {};
      for (int i = 0; i < st.n; ++i) g[i] = st.g + 3 * i;
      rank1(st.n, st.p, g, st.w);
    }
  }
  SpMat A(dim, dim);
  A.setFromTriplets(t.begin(), t.end());
  const Vec b = Eigen::Map<const Vec>(sys.b.data(), dim);

  std::vector<Trip> dt;
  for (size_t i = 0; i < n; ++i) {
    if (pin[i]) continue;
    const I::Sym3& p = sys.pre[i];
    const double B[9] = {p.xx, p.xy, p.xz, p.xy, p.yy, p.yz, p.xz, p.yz, p.zz};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) dt.emplace_back(3 * i + r, 3 * i + c, B[3 * r + c]);
  }
  SpMat Dinv(dim, dim);
  Dinv.setFromTriplets(dt.begin(), dt.end());

  // 2 x 2 aggregates of free particles on each limb's grid.
  std::vector<int> agg(n, -1);
  int na = 0;
  for (const sim::LimbLayout& L : w.limbs()) {
    const int aj = (L.per_layer + 1) / 2;
    for (int i = 0; i < L.layers; ++i)
      for (int j = 0; j < L.per_layer; ++j) {
        const uint32_t p = L.particle(i, j);
        if (!pin[p]) agg[p] = na + (i / 2) * aj + j / 2;
      }
    na += ((L.layers + 1) / 2) * aj;
  }
  std::vector<Trip> pt;
  for (size_t i = 0; i < n; ++i)
    if (agg[i] >= 0)
      for (int k = 0; k < 3; ++k) pt.emplace_back(3 * i + k, 3 * agg[i] + k, 1.0);
  SpMat P(dim, 3 * na);
  P.setFromTriplets(pt.begin(), pt.end());
  row.coarse = 3 * static_cast<size_t>(na);
  // Empty aggregates (all pinned) get an identity row so A_c stays definite.
  SpMat Ac = SpMat(P.transpose()) * A * P;
  for (int a = 0; a < 3 * na; ++a)
    if (Ac.coeff(a, a) == 0) Ac.coeffRef(a, a) = 1;
  Eigen::SimplicialLDLT<SpMat> coarse(Ac);

  double rho = 0;  // power iteration on D^-1 A from a fixed start
  {
    Vec v = Vec::Ones(dim);
    for (int it = 0; it < 40; ++it) {
      const Vec u = Dinv * (A * v);
      rho = u.norm() / v.norm();
      v = u / u.norm();
    }
  }
  row.rho = rho;
  const double om = std::min(1.0, 1.0 / rho);
  auto bj = [&](const Vec& r) { return Vec(Dinv * r); };
  auto cc = [&](const Vec& r) { return Vec(P * coarse.solve(Vec(P.transpose() * r))); };
  auto additive = [&](const Vec& r) { return Vec(bj(r) + cc(r)); };
  // nu block-Jacobi sweeps, the coarse correction, nu sweeps again (symmetric).
  auto vcycle = [&](const Vec& r, int nu) {
    Vec x = Vec::Zero(dim);
    for (int k = 0; k < nu; ++k) x += om * bj(Vec(r - A * x));
    x += cc(Vec(r - A * x));
    for (int k = 0; k < nu; ++k) x += om * bj(Vec(r - A * x));
    return x;
  };

  double floor2 = 0;
  for (size_t i = 0; i < n; ++i)
    if (!pin[i]) floor2 += (s.mass[i] * s.mass[i]) * sim::norm2(sc->gravity) * (sc->dt * sc->dt);
  Vec xw(dim);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) xw[3 * i + k] = pin[i] ? 0.0 : s.warm_dv[i][k];
  auto pcg = [&](auto&& prec, bool warm, double tol) {
    Vec x = warm ? xw : Vec::Zero(dim);
    Vec r = b - A * x;
    Vec z = prec(r);
    Vec p = z;
    double rz = r.dot(z);
    const double lim = tol * tol * std::max(b.squaredNorm(), floor2);
    // Counted as Eigen's conjugate_gradient and the integrator count: the iteration that reaches
    // the stop rule is not counted.
    int it = 0;
    if (!(r.squaredNorm() < lim)) {
      while (it < 1000) {
        const Vec q = A * p;
        const double al = rz / p.dot(q);
        x += al * p;
        r -= al * q;
        if (r.squaredNorm() < lim) break;
        z = prec(r);
        const double rz1 = r.dot(z);
        p = z + (rz1 / rz) * p;
        rz = rz1;
        ++it;
      }
    }
    return it;
  };
  const double tols[2] = {1e-4, 1e-6};
  for (int wm = 0; wm < 2; ++wm)
    for (int ti = 0; ti < 2; ++ti) {
      row.it[wm][ti][0] = pcg(bj, wm, tols[ti]);
      row.it[wm][ti][1] = pcg(additive, wm, tols[ti]);
      row.it[wm][ti][2] = pcg([&](const Vec& r) { return vcycle(r, 1); }, wm, tols[ti]);
      row.it[wm][ti][3] = pcg([&](const Vec& r) { return vcycle(r, 2); }, wm, tols[ti]);
    }
  return row;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const sim::Scene base = bench::default_scene();
  const std::vector<int> ns = opt.quick ? std::vector<int>{10, 20} : std::vector<int>{20, 40, 80};
  const int settle = opt.quick ? 100 : 300;
  std::vector<Row> rows;
  nlohmann::json arr = nlohmann::json::array();
  for (int n : ns) {
    rows.push_back(measure(base, n, settle));
    const Row& r = rows.back();
    std::fprintf(stderr, "  %2dx%-2d  zero start 1e-4: block Jacobi %d, additive %d, V(1,1) %d; solver %d\n", n, n,
                 r.it[0][0][0], r.it[0][0][1], r.it[0][0][2], r.solver);
    arr.push_back({{"n", n}, {"dofs", r.dofs}, {"coarse_dofs", r.coarse}, {"rho", r.rho}, {"solver_iterations", r.solver},
                   {"zero_1e-4", r.it[0][0]}, {"zero_1e-6", r.it[0][1]}, {"warm_1e-4", r.it[1][0]},
                   {"warm_1e-6", r.it[1][1]}});
  }
  j["precond"] = arr;
  std::ostringstream md;
  md << "Command: `staplesim bench precond" << (opt.quick ? " --quick" : "") << "`  \n" << bench::machine_line(j) << "\n\n";
  md << "The implicit Euler system of one step of two N x N limbs (K = 2, the default scene otherwise, after " << settle
     << " settling steps), assembled as the integrator does and solved by PCG with its stop rule under three "
        "preconditioners: the integrator's block Jacobi, an additive two-level one (2 x 2 aggregates per limb grid, "
        "exact coarse solve) and a symmetric two-level V(nu,nu) (nu block-Jacobi sweeps with omega = 1 / rho(D^-1 A), nu = 1, 2). "
        "Iterations to the stop rule; `solver` is the integrator's own count for the same step (warm start, 1e-4), "
        "which the block-Jacobi warm 1e-4 column reproduces (the same algorithm on the same matrix in other bits). A feasibility measurement: the simulator does not use "
        "the two-level preconditioners.\n\n";
  md << "| grid | dofs | coarse dofs | rho(D^-1 A) | solver | start | tol | block Jacobi | additive two-level | "
        "two-level V(1,1) | two-level V(2,2) |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows)
    for (int wm = 0; wm < 2; ++wm)
      for (int ti = 0; ti < 2; ++ti)
        md << "| " << r.n << " x " << r.n << " | " << r.dofs << " | " << r.coarse << " | " << bench::fmt("%.2f", r.rho)
           << " | " << r.solver << " | " << (wm ? "warm" : "zero") << " | " << (ti ? "1e-6" : "1e-4") << " | "
           << r.it[wm][ti][0] << " | " << r.it[wm][ti][1] << " | " << r.it[wm][ti][2] << " | " << r.it[wm][ti][3]
           << " |\n";
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "precond: two-level preconditioner feasibility", md.str());
  return 0;
}

const bench::BenchRegistrar reg{{"precond",
                                 "CG iterations of the implicit system under block Jacobi and two-level aggregation "
                                 "preconditioners, 20x20 ... 80x80 (feasibility, issue 16)",
                                 run}};

}  // namespace
