// staplesim bench precond: a feasibility measurement for issue 16's preconditioner, not a solver
// the simulator uses. The implicit Euler system of one step (sim/implicit_system.hpp, assembled
// exactly as the integrator does) is written out as an Eigen sparse matrix and solved by
// preconditioned CG with the integrator's stop rule (|r| < tol max(|b|, |dt M g|)) under the
// integrator's block Jacobi and a family of aggregation multigrid preconditioners
// (bench/precond_multigrid.hpp): two-level (exact solve at N / 2) and recursive (2 x 2 aggregates
// per level down to <= 200 unknowns), V- and K-cycles (the K-cycle with flexible CG), damped
// block-Jacobi and Chebyshev smoothing, piecewise-constant, rotation-enriched and smoothed
// prolongation, all with Galerkin coarse operators. Counts from a zero start and from the
// integrator's warm start; work in fine-matrix-product equivalents (precond_report.cpp).
// What it answers: whether a hierarchy keeps the CG count within 2x from 20 x 20 to 80 x 80 and at
// what work per solve. Grid sizes: STAPLESIM_PRECOND_GRIDS=20,40,60,80 (default 10,20,40,80;
// --quick 10,20). Diagnostics: STAPLESIM_PRECOND_ONLY=<variant indices>, STAPLESIM_PRECOND_NOCONTACT=1
// (the system without the tissue-contact stencils), STAPLESIM_PRECOND_DEBUG=1 (levels, rho).
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <tuple>
#include <cstdio>
#include <sstream>

#include "bench/bench.hpp"
#include "bench/precond_bench.hpp"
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
using P::Config;
using P::Result;
using P::Row;
using P::Variant;
using P::variants;
using P::sweeps;
using P::Sweep;
using P::kAlphas;
using P::kPowerIts;
using P::kPowerVariants;
using P::kLags;
using P::kLagVariants;


// The hierarchy a variant asks for (levels 2: two-level; 0: recursive to cfg.coarsest_dofs).
P::HierarchyOptions hierarchy_options(const Variant& v, const Config& cfg) {
  P::HierarchyOptions o;
  if (v.levels == 2) o.max_levels = 2;
  o.coarsest_dofs = cfg.coarsest_dofs;
  o.power_iterations = cfg.power_iterations;
  o.rotations = v.rot;
  o.smooth_p = v.sa;
  o.checker = v.checker;
  o.ai = v.ai;
  o.aj = v.aj;
  return o;
}

void block(std::vector<Trip>& t, const std::vector<char>& pin, uint32_t a, uint32_t b, const double B[9], double s) {
  if (pin[a] || pin[b]) return;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t.emplace_back(3 * a + r, 3 * b + c, s * B[3 * r + c]);
}

// The system of the world's next step, assembled as the integrator does, as sparse matrices.
struct Extracted {
  sim::State s;
  SpMat A, Dinv;
  Vec b;
  std::vector<char> pin;
};

Extracted extract(const sim::World& w, const std::shared_ptr<const sim::Scene>& sc) {
  sim::State s = w.state();
  sim::ForceTerms terms;
  sim::bending_terms(s, terms);
  // STAPLESIM_PRECOND_NOCONTACT=1 (diagnostic): the measured system without the tissue-contact
  // stencils (the world still steps with them).
  const char* nocontact = std::getenv("STAPLESIM_PRECOND_NOCONTACT");
  if (sc->contact.present && !(nocontact && *nocontact && *nocontact != '0')) {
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

  const size_t n = s.x.size(), dim = 3 * n;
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

  if (std::getenv("STAPLESIM_PRECOND_DEBUG")) {
    size_t nh = 0, ng = 0;
    for (const I::Part& part : sys.part) nh += part.nh, ng += part.ng;
    std::fprintf(stderr, "    %zu particles: %zu hinge rows, %zu general (contact) rows\n", s.x.size(), nh, ng);
  }
  Extracted e;
  e.s = std::move(s);
  e.A = std::move(A);
  e.Dinv = std::move(Dinv);
  e.b = b;
  e.pin = std::move(pin);
  return e;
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
  // Lagged hierarchies: the systems kLags steps before the measured one.
  std::vector<Extracted> old;
  int done = 0;
  for (int lag : kLags) {
    const int at = std::max(0, settle - lag);
    bench::step_n(w, at - done);
    done = at;
    old.push_back(extract(w, sc));
  }
  bench::step_n(w, settle - done);
  Extracted cur = extract(w, sc);
  const sim::State& s = cur.s;
  const SpMat& A = cur.A;
  const SpMat& Dinv = cur.Dinv;
  const Vec& b = cur.b;
  const std::vector<char>& pin = cur.pin;
  const size_t n = s.x.size(), dim = 3 * n;
  row.dofs = dim;
  bool stable = !w.stopped();
  std::string reason = "stopped in the settling steps";
  bench::step_n(w, 1, [&](const sim::World&, const sim::InputFrame&, const sim::StepResult& r) {
    row.solver = r.integrator.iterations;
    stable = stable && r.stable;
    if (!r.stable) reason = r.stability.reason;
  });
  if (!stable) std::fprintf(stderr, "  %dx%d: world unstable (%s)\n", N, N, reason.c_str());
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
  std::vector<double> pos(3 * n);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) pos[3 * i + k] = s.x[i][k];
  std::map<std::tuple<int, bool, int, bool, int, int>, std::unique_ptr<P::Hierarchy>> hs;
  auto pick = [&](const Variant& v) {
    auto& h = hs[{v.levels, v.rot, v.sa, v.checker, v.ai, v.aj}];
    if (!h) {
      h = std::make_unique<P::Hierarchy>(A, Dinv, grids, pos, hierarchy_options(v, cfg));
    }
    return h.get();
  };
  {
    const P::Hierarchy* h2 = pick(variants()[2]);
    const P::Hierarchy* hm = pick(variants()[7]);
    row.coarse = h2->coarsest_dofs();
    row.levels = static_cast<int>(hm->levels().size());
    row.coarsest = hm->coarsest_dofs();
  }
  const double an = static_cast<double>(A.nonZeros());
  row.nnz = an;

  double floor2 = 0;
  for (size_t i = 0; i < n; ++i)
    if (!pin[i]) floor2 += (s.mass[i] * s.mass[i]) * sim::norm2(sc->gravity) * (sc->dt * sc->dt);
  const double lim = cfg.tol * cfg.tol * std::max(b.squaredNorm(), floor2);
  Vec xw(dim);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k)  // the integrator's warm start: 2 warm_dv - warm_dv_prev
      xw[3 * i + k] = pin[i] ? 0.0 : s.warm_dv[i][k] * 2.0 - (s.warm_dv_prev.size() == n ? s.warm_dv_prev[i][k] : s.warm_dv[i][k]);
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
    out.rho = v.kind == Variant::BlockJacobi ? 0 : h->rho_entries() / an;
  };
  // STAPLESIM_PRECOND_ONLY="0,5,9" (diagnostic): measure only these variants (others report 0).
  std::vector<char> only(variants().size(), 1);
  if (const char* e = std::getenv("STAPLESIM_PRECOND_ONLY")) {
    std::fill(only.begin(), only.end(), 0);
    std::stringstream ss(e);
    std::string tok;
    while (std::getline(ss, tok, ','))
      if (const size_t k = static_cast<size_t>(std::atoi(tok.c_str())); k < only.size()) only[k] = 1;
  }
  // STAPLESIM_PRECOND_MODES=<variant index> (diagnostic): where the error sits after 4 iterations of
  // that variant from a zero start (exact solution by a sparse LDL^T of A): energy fractions of the
  // error field per limb grid under the sign modulations 1, (-1)^i, (-1)^j, (-1)^(i+j), each after a
  // 2 x 2 average (a large fraction = the error is smooth after that modulation), split into the
  // component along the local surface normal and the tangential rest.
  if (const char* e = std::getenv("STAPLESIM_PRECOND_MODES")) {
    const Variant& v = variants()[static_cast<size_t>(std::atoi(e))];
    P::Hierarchy* h = pick(v);
    h->set(v.smoother, v.cycle);
    Eigen::SimplicialLDLT<SpMat> full(A);
    const Vec xs = full.solve(b);
    for (int k : {2, 4, 8}) {
      Vec xk;
      P::Work wk;
      P::pcg(A, b, x0, [h](const Vec& r, P::Work& w2) { return h->apply(r, w2); }, 0.0, v.cycle == P::Cycle::K, wk, k, &xk);
      const Vec err = xs - xk;
      double tot[2] = {0, 0}, sm[2][4] = {};
      for (const sim::LimbLayout& L : w.limbs()) {
        auto at = [&](int i, int j) { return L.particle(i, j); };
        for (int i = 0; i + 1 < L.layers; i += 2)
          for (int j = 0; j + 1 < L.per_layer; j += 2) {
            // normal of the 2 x 2 cell
            const sim::Vec3 a = s.x[at(i + 1, j)] - s.x[at(i, j)], c = s.x[at(i, j + 1)] - s.x[at(i, j)];
            sim::Vec3 nrm{a[1] * c[2] - a[2] * c[1], a[2] * c[0] - a[0] * c[2], a[0] * c[1] - a[1] * c[0]};
            const double nn = std::sqrt(sim::norm2(nrm));
            for (int q = 0; q < 3; ++q) nrm[q] /= nn;
            for (int mo = 0; mo < 4; ++mo) {
              double avg[2][3] = {};
              for (int di = 0; di < 2; ++di)
                for (int dj = 0; dj < 2; ++dj) {
                  const uint32_t p = at(i + di, j + dj);
                  const double sg = ((mo & 1) && di ? -1 : 1) * ((mo & 2) && dj ? -1 : 1);
                  double en = 0;
                  for (int q = 0; q < 3; ++q) en += err[3 * p + q] * nrm[q];
                  for (int q = 0; q < 3; ++q) {
                    avg[0][q] += 0.25 * sg * en * nrm[q];
                    avg[1][q] += 0.25 * sg * (err[3 * p + q] - en * nrm[q]);
                  }
                  if (mo == 0) {
                    tot[0] += en * en;
                    tot[1] += err.segment<3>(3 * p).squaredNorm() - en * en;
                  }
                }
              for (int tt = 0; tt < 2; ++tt)
                for (int q = 0; q < 3; ++q) sm[tt][mo] += 4 * avg[tt][q] * avg[tt][q];
            }
          }
      }
      std::fprintf(stderr, "    %dx%d %s after %d it: |e|^2 normal %.3e tangential %.3e; smooth fraction after "
                   "modulation 1 / (-1)^i / (-1)^j / (-1)^(i+j): normal %.2f %.2f %.2f %.2f, tangential %.2f %.2f %.2f %.2f\n",
                   N, N, v.name, k, tot[0], tot[1], sm[0][0] / tot[0], sm[0][1] / tot[0], sm[0][2] / tot[0], sm[0][3] / tot[0],
                   sm[1][0] / tot[1], sm[1][1] / tot[1], sm[1][2] / tot[1], sm[1][3] / tot[1]);
    }
  }
  for (size_t vi = 0; vi < variants().size(); ++vi) {
    const Variant& v = variants()[vi];
    Result res;
    if (!only[vi]) {
      row.res.push_back(res);
      continue;
    }
    solve(v, pick(v), res);
    row.res.push_back(res);
  }
  for (size_t lv : kLagVariants)
    for (size_t li = 0; li < std::size(kLags); ++li) {
      if (!only[lv]) {
        row.lagged.insert(row.lagged.end(), {0, 0, 0});
        continue;
      }
      const Variant& v = variants()[lv];
      const P::HierarchyOptions o = hierarchy_options(v, cfg);
      std::vector<double> opos(3 * n);
      for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) opos[3 * i + k] = old[li].s.x[i][k];
      if (std::getenv("STAPLESIM_PRECOND_DEBUG") && lv == kLagVariants[0])
        std::fprintf(stderr, "    %dx%d lag %d: |A - A_old|_F / |A|_F = %.3e, nnz %ld / %ld\n", N, N, kLags[li],
                     SpMat(A - old[li].A).norm() / A.norm(), static_cast<long>(A.nonZeros()),
                     static_cast<long>(old[li].A.nonZeros()));
      for (int refresh = 0; refresh < 2; ++refresh) {
        P::Hierarchy h(old[li].A, old[li].Dinv, grids, opos, o);
        h.replace_fine(A, Dinv, refresh ? cfg.power_iterations : 0);
        Result res;
        solve(v, &h, res);
        row.lagged.push_back(res.it[1]);
      }
      {  // the coarse levels rebuilt from the current matrix, only rho lagged
        P::Hierarchy ho(old[li].A, old[li].Dinv, grids, opos, o);
        P::Hierarchy h(A, Dinv, grids, pos, o);
        h.take_rho(ho);
        Result res;
        solve(v, &h, res);
        row.lagged.push_back(res.it[1]);
      }
    }
  for (size_t pv : kPowerVariants)
    for (int its : kPowerIts) {
      Result res;
      if (only[pv]) {
        const Variant& v = variants()[pv];
        P::HierarchyOptions o;
        o.coarsest_dofs = cfg.coarsest_dofs;
        o.power_iterations = its;
        o.rotations = v.rot;
        o.smooth_p = v.sa;
        o.checker = v.checker;
        o.ai = v.ai;
        o.aj = v.aj;
        P::Hierarchy h(A, Dinv, grids, pos, o);
        solve(v, &h, res);
      }
      row.power.push_back(res);
    }
  for (const Sweep& sw : sweeps())
    for (double alpha : kAlphas) {
      if (!only[sw.variant]) {
        row.alpha.push_back(0);
        continue;
      }
      Variant v = variants()[sw.variant];
      v.smoother.alpha = alpha;
      Result res;
      solve(v, pick(v), res);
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
  return quick ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 40, 80};  // ~3 min; 60 by the variable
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
                                    {"factor", r.res[k].factor}, {"rho_setup", r.res[k].rho}};
    jr["alpha_warm"] = r.alpha;
    for (const Result& q : r.power) jr["power_warm"].push_back({{"warm", q.it[1]}, {"setup", q.setup}});
    jr["lagged_warm"] = r.lagged;
    arr.push_back(jr);
  }
  j["precond"] = arr;
  const std::string md = report(rows, cfg, settle, opt, j);
  std::printf("%s", md.c_str());
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "precond: two-level preconditioner feasibility", md);
  return 0;
}

const bench::BenchRegistrar reg{{"precond",
                                 "CG iterations and work of the implicit system under block Jacobi and two-level / "
                                 "multilevel aggregation preconditioners (V- and K-cycles, Jacobi and Chebyshev "
                                 "smoothing), 10x10 ... 80x80 (feasibility, issue 16; grid sizes: "
                                 "STAPLESIM_PRECOND_GRIDS=20,40,80)",
                                 run}};

}  // namespace
