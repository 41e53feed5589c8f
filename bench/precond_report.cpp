// The Markdown section of `staplesim bench precond` (see bench_precond.cpp).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <sstream>

#include "bench/precond_bench.hpp"
#include "bench/scenarios.hpp"

namespace bench::precond {

std::string report(const std::vector<Row>& rows, const Config& cfg, int settle, const Options& opt, const nlohmann::json& j) {
  const auto& vs = variants();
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
        "`+rot`: coarse nodes carry 3 translations and 3 infinitesimal rotations about the aggregate centroid "
        "(6 unknowns per aggregate, the rigid-body modes of elasticity aggregation; an aggregate of fewer than 3 "
        "particles keeps translations only); `SA`: smoothed aggregation, P = (I - 4 / (3 rho) D^-1 A) P_tent on every "
        "level; `+cb`: one more coarse unknown per aggregate, the checkerboard (-1)^(i+j) displacement of its "
        "particles along their surface normals (piecewise constant on coarser levels; with +rot 7 unknowns per "
        "aggregate): STAPLESIM_PRECOND_MODES showed the slow error of the plain hierarchies at 80 x 80 to be about "
        "half such a checkerboard, half smooth normal displacement; `agg a x b`: aggregates of a layers x b ring "
        "positions (an anisotropy probe). Smoothers on D^-1 A (D the diagonal blocks, the integrator's on the fine level): `Jac(nu)` nu damped "
        "block-Jacobi sweeps, omega = 1 / rho; `Chebk` Chebyshev of degree k over [1.1 rho / alpha, 1.1 rho], "
        "alpha = 10 (k - 1 products, the same polynomial before and after); rho per level by "
        << cfg.power_iterations << " power iterations from a fixed pseudo-random start. `solver` is the integrator's "
        "own count for the same step (warm), which the block-Jacobi warm column reproduces. Coarsest solve: Eigen's "
        "SimplicialLDLT here; a deterministic implementation would use a banded LDL^T of the <= 200 unknowns in fixed "
        "order (+ - * / only). A measurement: the simulator uses "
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
        "factorisation), in parentheses the power iterations' part of the setup (rho can be lagged by 100 steps at no "
        "cost in iterations, the coarse operators cannot: see the lag table). Exponent: log(total entries " << z.n << " / " << a.n << ") / log(dofs " << z.n << " / "
     << a.n << "), total = solve + setup; block Jacobi's equals its iteration growth plus one.\n\n| preconditioner |";
  for (const Row& r : rows) md << " " << r.n << " x " << r.n << " |";
  md << " exponent solve | exponent solve + setup | exponent, rho lagged |\n|---|";
  for (size_t i = 0; i < rows.size() + 3; ++i) md << "---|";
  md << "\n";
  for (size_t k = 0; k < vs.size(); ++k) {
    md << "| " << vs[k].name << " |";
    for (const Row& r : rows)
      md << " " << bench::fmt("%.1f", r.res[k].work[1]) << " + " << bench::fmt("%.1f", r.res[k].setup) << " ("
         << bench::fmt("%.1f", r.res[k].rho) << ") |";
    const double ld = std::log(static_cast<double>(z.dofs) / static_cast<double>(a.dofs));
    const double es = std::log(z.res[k].work[1] * z.nnz / (a.res[k].work[1] * a.nnz)) / ld;
    const double et = std::log((z.res[k].work[1] + z.res[k].setup) * z.nnz / ((a.res[k].work[1] + a.res[k].setup) * a.nnz)) / ld;
    const double el = std::log((z.res[k].work[1] + z.res[k].setup - z.res[k].rho) * z.nnz /
                               ((a.res[k].work[1] + a.res[k].setup - a.res[k].rho) * a.nnz)) / ld;
    if (std::isfinite(es) && std::isfinite(et) && std::isfinite(el) && z.dofs != a.dofs)
      md << " " << bench::fmt("%.2f", es) << " | " << bench::fmt("%.2f", et) << " | " << bench::fmt("%.2f", el) << " |\n";
    else
      md << " - | - | - |\n";  // one grid only, or the variant not measured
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
  md << "\nPower iterations per level for rho (the Chebyshev interval and omega): warm iterations, and setup per "
        "step in fine-product equivalents (of which the power iterations are most):\n\n| preconditioner | grid |";
  for (int its : kPowerIts) md << " " << (its ? std::to_string(its) + " its" : std::string("inf-norm bound")) << " |";
  md << "\n|---|---|";
  for (size_t q = 0; q < std::size(kPowerIts); ++q) md << "---|";
  md << "\n";
  const size_t np = std::size(kPowerIts);
  for (size_t pv = 0; pv < std::size(kPowerVariants); ++pv)
    for (const Row& r : rows) {
      md << "| " << vs[kPowerVariants[pv]].name << " | " << r.n << " x " << r.n << " |";
      for (size_t q = 0; q < np; ++q)
        md << " " << r.power[pv * np + q].it[1] << " (" << bench::fmt("%.1f", r.power[pv * np + q].setup) << ") |";
      md << "\n";
    }
  md << "\nLagged hierarchy: warm iterations when the coarse levels, P and rho come from the system k steps "
        "earlier (the fine level is the current matrix and block Jacobi), against a fresh hierarchy. Each cell: "
        "stale / the fine level's rho recomputed (" << cfg.power_iterations << " power iterations) / coarse levels "
        "rebuilt from the current matrix with only every rho k steps old:\n\n"
        "| preconditioner | grid | fresh |";
  for (int lag : kLags) md << " " << lag << " steps old |";
  md << "\n|---|---|---|";
  for (size_t q = 0; q < std::size(kLags); ++q) md << "---|";
  md << "\n";
  const size_t nl = std::size(kLags);
  for (size_t lv = 0; lv < std::size(kLagVariants); ++lv)
    for (const Row& r : rows) {
      md << "| " << vs[kLagVariants[lv]].name << " | " << r.n << " x " << r.n << " | " << r.res[kLagVariants[lv]].it[1] << " |";
      for (size_t q = 0; q < nl; ++q)
        md << " " << r.lagged[3 * (lv * nl + q)] << " / " << r.lagged[3 * (lv * nl + q) + 1] << " / "
           << r.lagged[3 * (lv * nl + q) + 2] << " |";
      md << "\n";
    }
  return md.str();
}

}  // namespace bench::precond
