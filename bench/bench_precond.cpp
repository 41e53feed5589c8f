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
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/precond_multigrid.hpp"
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
namespace P = bench::precond;

struct Config {
  double tol = 1e-4;
  int power_iterations = 10;
  size_t coarsest_dofs = 200;
};

struct Variant {
  enum Kind { BlockJacobi, Additive, Cycle } kind = Cycle;
  const char* name = "";
  int levels = 0;  // 2: two-level with an exact solve at N / 2; 0: the recursive hierarchy
  P::Smoother smoother;
  P::Cycle cycle = P::Cycle::V;
};

P::Smoother jac(int nu) {
  P::Smoother s;
  s.kind = P::Smoother::Jacobi;
  s.degree = nu;
  return s;
}
P::Smoother cheb(int k, double alpha = 10) {
  P::Smoother s;
  s.kind = P::Smoother::Chebyshev;
  s.degree = k;
  s.alpha = alpha;
  return s;
}

const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = {
      {Variant::BlockJacobi, "block Jacobi", 0, {}, P::Cycle::V},
      {Variant::Additive, "2L additive", 2, {}, P::Cycle::V},
      {Variant::Cycle, "2L V Jac(1)", 2, jac(1), P::Cycle::V},
      {Variant::Cycle, "2L V Jac(2)", 2, jac(2), P::Cycle::V},
      {Variant::Cycle, "2L V Cheb2", 2, cheb(2), P::Cycle::V},
      {Variant::Cycle, "2L V Cheb3", 2, cheb(3), P::Cycle::V},
      {Variant::Cycle, "2L V Cheb4", 2, cheb(4), P::Cycle::V},
      {Variant::Cycle, "ML V Jac(1)", 0, jac(1), P::Cycle::V},
      {Variant::Cycle, "ML V Cheb2", 0, cheb(2), P::Cycle::V},
      {Variant::Cycle, "ML V Cheb3", 0, cheb(3), P::Cycle::V},
      {Variant::Cycle, "ML V Cheb4", 0, cheb(4), P::Cycle::V},
      {Variant::Cycle, "ML K Jac(1)", 0, jac(1), P::Cycle::K},
      {Variant::Cycle, "ML K Jac(2)", 0, jac(2), P::Cycle::K},
      {Variant::Cycle, "ML K Cheb2", 0, cheb(2), P::Cycle::K},
      {Variant::Cycle, "ML K Cheb3", 0, cheb(3), P::Cycle::K},
      {Variant::Cycle, "ML K Cheb4", 0, cheb(4), P::Cycle::K},
  };
  return v;
}

// Chebyshev interval sensitivity: warm counts of these variants for each alpha.
struct Sweep {
  size_t variant;
};
const double kAlphas[] = {4, 8, 15, 30};
const std::vector<Sweep>& sweeps() {
  static const std::vector<Sweep> s = {{5}, {9}, {14}};
  return s;
}

struct Result {
  int it[2] = {};        // [zero start, warm start] at cfg.tol
  double work[2] = {};   // per solve, fine-product equivalents (cycle + outer CG)
  double setup = 0;      // per step (hierarchy), fine-product equivalents
  double factor = 0;     // of which the coarsest factorisation
};

struct Row {
  int n = 0;
  size_t dofs = 0, coarse = 0, coarsest = 0;
  int levels = 0;
  double rho = 0, nnz = 0;
  int solver = 0;  // the integrator's own CG iterations for this step
  std::vector<Result> res;
  std::vector<int> alpha;  // [sweep][alpha] warm counts
};

void block(std::vector<Trip>& t, const std::vector<char>& pin, uint32_t a, uint32_t b, const double B[9], double s) {
  if (pin[a] || pin[b]) return;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t.emplace_back(3 * a + r, 3 * b + c, s * B[3 * r + c]);
}

Row measure(const sim::Scene& base, int N, int settle, const Config& cfg) {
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

  // Level-0 grids: particle index per (layer, ring position) cell, -1 where pinned.
  std::vector<P::Grid> grids;
  for (const sim::LimbLayout& L : w.limbs()) {
    P::Grid g;
    g.rows = L.layers;
    g.cols = L.per_layer;
    for (int i = 0; i < L.layers; ++i)
      for (int j = 0; j < L.per_layer; ++j) {
        const uint32_t p = L.particle(i, j);
        g.node.push_back(pin[p] ? -1 : static_cast<int>(p));
      }
    grids.push_back(std::move(g));
  }
  {
    Vec v = Vec::Ones(dim);  // reference rho(D^-1 A): 40 power iterations
    for (int it = 0; it < 40; ++it) {
      const Vec u = Dinv * (A * v);
      row.rho = u.norm() / v.norm();
      v = u / u.norm();
    }
  }
  P::HierarchyOptions two;
  two.max_levels = 2;
  two.power_iterations = cfg.power_iterations;
  P::HierarchyOptions multi;
  multi.coarsest_dofs = cfg.coarsest_dofs;
  multi.power_iterations = cfg.power_iterations;
  P::Hierarchy h2(A, Dinv, grids, two), hm(A, Dinv, grids, multi);
  row.coarse = h2.coarsest_dofs();
  row.levels = static_cast<int>(hm.levels().size());
  row.coarsest = hm.coarsest_dofs();
  const double an = static_cast<double>(A.nonZeros());
  row.nnz = an;

  double floor2 = 0;
  for (size_t i = 0; i < n; ++i)
    if (!pin[i]) floor2 += (s.mass[i] * s.mass[i]) * sim::norm2(sc->gravity) * (sc->dt * sc->dt);
  const double lim = cfg.tol * cfg.tol * std::max(b.squaredNorm(), floor2);
  Vec xw(dim);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) xw[3 * i + k] = pin[i] ? 0.0 : s.warm_dv[i][k];
  const Vec x0 = Vec::Zero(dim);

  auto solve = [&](const Variant& v, P::Hierarchy* h, Result& out) {
    P::Prec prec;
    if (v.kind == Variant::BlockJacobi)
      prec = [&](const Vec& r, P::Work& wk) {
        wk.entries += static_cast<double>(Dinv.nonZeros());
        return Vec(Dinv * r);
      };
    else if (v.kind == Variant::Additive)
      prec = [h](const Vec& r, P::Work& wk) { return h->additive(r, wk); };
    else {
      h->set(v.smoother, v.cycle);
      prec = [h](const Vec& r, P::Work& wk) { return h->apply(r, wk); };
    }
    const bool flex = v.cycle == P::Cycle::K && v.kind == Variant::Cycle;
    for (int wm = 0; wm < 2; ++wm) {
      P::Work wk;
      out.it[wm] = P::pcg(A, b, wm ? xw : x0, prec, lim, flex, wk);
      out.work[wm] = wk.entries / an;
    }
    out.setup = v.kind == Variant::BlockJacobi ? 0 : h->setup_entries() / an;
    out.factor = v.kind == Variant::BlockJacobi ? 0 : h->factor_entries() / an;
  };
  for (const Variant& v : variants()) {
    Result res;
    solve(v, v.levels == 2 ? &h2 : &hm, res);
    row.res.push_back(res);
  }
  for (const Sweep& sw : sweeps())
    for (double alpha : kAlphas) {
      Variant v = variants()[sw.variant];
      v.smoother.alpha = alpha;
      Result res;
      solve(v, v.levels == 2 ? &h2 : &hm, res);
      row.alpha.push_back(res.it[1]);
    }
  return row;
}

std::vector<int> grid_sizes(bool quick) {
  // STAPLESIM_PRECOND_GRIDS="10,20,40" picks the sizes (the bench options have no per-suite flags).
  if (const char* e = std::getenv("STAPLESIM_PRECOND_GRIDS")) {
    std::vector<int> v;
    std::stringstream ss(e);
    std::string tok;
    while (std::getline(ss, tok, ','))
      if (const int x = std::atoi(tok.c_str()); x >= 4) v.push_back(x);
    if (!v.empty()) return v;
    std::fprintf(stderr, "  STAPLESIM_PRECOND_GRIDS=\"%s\" ignored (want e.g. 20,40,80)\n", e);
  }
  return quick ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 40, 60, 80};
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const sim::Scene base = bench::default_scene();
  const std::vector<int> ns = grid_sizes(opt.quick);
  const int settle = opt.quick ? 100 : 300;
  const Config cfg;
  std::vector<Row> rows;
  nlohmann::json arr = nlohmann::json::array();
  const auto& vs = variants();
  for (int n : ns) {
    rows.push_back(measure(base, n, settle, cfg));
    const Row& r = rows.back();
    std::fprintf(stderr, "  %2dx%-2d  warm 1e-4: block Jacobi %d (solver %d)", n, n, r.res[0].it[1], r.solver);
    for (size_t k = 1; k < vs.size(); ++k) std::fprintf(stderr, ", %s %d", vs[k].name, r.res[k].it[1]);
    std::fprintf(stderr, "\n");
    nlohmann::json jr = {{"n", n}, {"dofs", r.dofs}, {"nnz", r.nnz}, {"rho", r.rho}, {"solver_iterations", r.solver},
                         {"levels", r.levels}, {"coarsest_dofs", r.coarsest}, {"two_level_coarse_dofs", r.coarse}};
    for (size_t k = 0; k < vs.size(); ++k)
      jr["variants"][vs[k].name] = {{"zero", r.res[k].it[0]}, {"warm", r.res[k].it[1]}, {"work_zero", r.res[k].work[0]},
                                    {"work_warm", r.res[k].work[1]}, {"setup", r.res[k].setup},
                                    {"factor", r.res[k].factor}};
    jr["alpha_warm"] = r.alpha;
    arr.push_back(jr);
  }
  j["precond"] = arr;
  // Reference sizes for ratios and exponents: 20 and the largest grid (80 in the full run).
  size_t i20 = 0, ibig = rows.size() - 1;
  for (size_t i = 0; i < rows.size(); ++i)
    if (rows[i].n == 20) i20 = i;
  const Row& a = rows[i20];
  const Row& z = rows[ibig];
  const std::string pair = std::to_string(z.n) + "/" + std::to_string(a.n);
  std::ostringstream md;
  md << "Command: `staplesim bench precond" << (opt.quick ? " --quick" : "") << "`";
  if (std::getenv("STAPLESIM_PRECOND_GRIDS")) md << " with STAPLESIM_PRECOND_GRIDS=" << std::getenv("STAPLESIM_PRECOND_GRIDS");
  md << "  \n" << bench::machine_line(j) << "\n\n";
  md << "The implicit Euler system of one step of two N x N limbs (K = 2, the default scene otherwise, after " << settle
     << " settling steps), assembled as the integrator does, written into a sparse matrix and solved with the "
        "integrator's stop rule (tol " << bench::fmt("%.0e", cfg.tol) << ") from a zero start and from the "
        "integrator's warm start. Preconditioners: the integrator's block Jacobi (PCG); `2L`: two-level, 2 x 2 "
        "aggregates of each limb's (layer, ring position) grid, Galerkin coarse operator P^T A P (piecewise-constant "
        "P: each coarse block a sum of fine blocks), exact coarse solve at N / 2; `ML`: the aggregates aggregated "
        "2 x 2 per level down to at most " << cfg.coarsest_dofs << " coarse unknowns, solved exactly; `V`: symmetric "
        "V-cycle with the same smoother before and after (PCG); `K`: Notay's K-cycle, two fixed inner flexible-CG "
        "iterations on every coarse level but the coarsest (nonlinear, so the outer method is flexible CG, FCG(1)). "
        "Smoothers on D^-1 A (D the 3 x 3 diagonal blocks): `Jac(nu)` nu damped block-Jacobi sweeps, omega = 1 / rho; "
        "`Chebk` Chebyshev of degree k over [1.1 rho / alpha, 1.1 rho], alpha = 10 (k - 1 products); rho per level by "
        << cfg.power_iterations << " power iterations from a fixed start. `solver` is the integrator's own count for "
        "the same step (warm), which the block-Jacobi warm column reproduces. A measurement: the simulator uses "
        "none of the multilevel preconditioners.\n\n";
  md << "| grid | dofs | nnz(A) | rho(D^-1 A) | solver | 2L coarse dofs | ML levels | ML coarsest dofs |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows)
    md << "| " << r.n << " x " << r.n << " | " << r.dofs << " | " << static_cast<long>(r.nnz) << " | "
       << bench::fmt("%.2f", r.rho) << " | " << r.solver << " | " << r.coarse << " | " << r.levels << " | "
       << r.coarsest << " |\n";
  md << "\nIterations per solve, zero start / warm start:\n\n| preconditioner |";
  for (const Row& r : rows) md << " " << r.n << " x " << r.n << " |";
  md << " warm " << pair << " | zero " << pair << " |\n|---|";
  for (size_t i = 0; i < rows.size() + 2; ++i) md << "---|";
  md << "\n";
  for (size_t k = 0; k < vs.size(); ++k) {
    md << "| " << vs[k].name << " |";
    for (const Row& r : rows) md << " " << r.res[k].it[0] << " / " << r.res[k].it[1] << " |";
    auto ratio = [](int hi, int lo) { return bench::fmt("%.2f", static_cast<double>(hi) / std::max(lo, 1)); };
    md << " " << ratio(z.res[k].it[1], a.res[k].it[1]) << " | " << ratio(z.res[k].it[0], a.res[k].it[0]) << " |\n";
  }
  md << "\nWork per warm solve in fine-matrix-product equivalents (entries touched / nnz(A): outer CG products and "
        "vector operations, smoother products, D^-1, P, P^T, coarse products and the coarsest triangular solves), "
        "then `+ setup` per step (Galerkin products, coarse D^-1, the power iterations, the coarsest LDL^T "
        "factorisation). Exponent: log(total entries " << z.n << " / " << a.n << ") / log(dofs " << z.n << " / "
     << a.n << "), total = solve + setup; block Jacobi's equals its iteration growth plus one.\n\n| preconditioner |";
  for (const Row& r : rows) md << " " << r.n << " x " << r.n << " |";
  md << " exponent solve | exponent solve + setup |\n|---|";
  for (size_t i = 0; i < rows.size() + 2; ++i) md << "---|";
  md << "\n";
  for (size_t k = 0; k < vs.size(); ++k) {
    md << "| " << vs[k].name << " |";
    for (const Row& r : rows) md << " " << bench::fmt("%.1f", r.res[k].work[1]) << " + " << bench::fmt("%.1f", r.res[k].setup) << " |";
    const double ld = std::log(static_cast<double>(z.dofs) / static_cast<double>(a.dofs));
    const double es = std::log(z.res[k].work[1] * z.nnz / (a.res[k].work[1] * a.nnz)) / ld;
    const double et = std::log((z.res[k].work[1] + z.res[k].setup) * z.nnz / ((a.res[k].work[1] + a.res[k].setup) * a.nnz)) / ld;
    md << " " << bench::fmt("%.2f", es) << " | " << bench::fmt("%.2f", et) << " |\n";
  }
  md << "\nChebyshev interval sensitivity: warm iterations for alpha =";
  for (double al : kAlphas) md << " " << al;
  md << " (interval [1.1 rho / alpha, 1.1 rho]):\n\n| preconditioner | grid |";
  for (double al : kAlphas) md << " alpha " << al << " |";
  md << "\n|---|---|";
  for (double al : kAlphas) md << (al > 0 ? "---|" : "");
  md << "\n";
  const size_t na = std::size(kAlphas);
  for (size_t sidx = 0; sidx < sweeps().size(); ++sidx)
    for (const Row& r : rows) {
      md << "| " << vs[sweeps()[sidx].variant].name << " | " << r.n << " x " << r.n << " |";
      for (size_t q = 0; q < na; ++q) md << " " << r.alpha[sidx * na + q] << " |";
      md << "\n";
    }
  std::printf("%s", md.str().c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "precond: two-level preconditioner feasibility", md.str());
  return 0;
}

const bench::BenchRegistrar reg{{"precond",
                                 "CG iterations and work of the implicit system under block Jacobi and two-level / "
                                 "multilevel aggregation preconditioners (V- and K-cycles, Jacobi and Chebyshev "
                                 "smoothing), 10x10 ... 80x80 (feasibility, issue 16; grid sizes: "
                                 "STAPLESIM_PRECOND_GRIDS=20,40,80)",
                                 run}};

}  // namespace
