// Aggregation multigrid for `staplesim bench precond` (a measurement, not a solver the simulator
// uses). A hierarchy of Galerkin coarse operators A_{l+1} = P_l^T A_l P_l with piecewise-constant
// prolongation onto 2 x 2 aggregates of each limb's (layer, ring position) grid, repeated ("the
// aggregates aggregated") until the coarse level has at most `coarsest_dofs` unknowns, which are
// solved exactly (Eigen's SimplicialLDLT here; a deterministic implementation would use a banded
// LDL^T in fixed order, + - * / only). Smoothers: damped block Jacobi (omega = 1 / rho) or Chebyshev
// on D^-1 A over [rho / alpha, rho] (rho by power iteration, times a safety factor). Cycles: V
// (symmetric: the same polynomial smoother before and after, so plain PCG may use it) and Notay's
// K-cycle (two fixed inner flexible-CG iterations on every coarse level but the coarsest; nonlinear,
// so the outer method must be flexible CG). All work is counted in matrix entries touched, which
// the caller divides by nnz(A_0) to get fine-matrix-product equivalents.
#pragma once
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <functional>
#include <memory>
#include <vector>

namespace bench::precond {

using SpMat = Eigen::SparseMatrix<double>;
using Vec = Eigen::VectorXd;

// One limb's grid of unknown nodes at one level: node[i * cols + j] (-1 = no unknown there). The
// ring direction (j) is periodic at level 0; aggregation pairs j = 2m, 2m + 1.
struct Grid {
  int rows = 0, cols = 0;
  std::vector<int> node;
};

struct Work {
  double entries = 0;  // matrix and vector entries touched (one multiply-add each)
};

struct Level {
  SpMat A, Dinv, P, Pt;  // P: this level -> next (empty on the coarsest)
  std::vector<Grid> grids;
  size_t dim = 0;
  int bs = 3;                 // unknowns per node: 3 (translations) or 6 (and rotations)
  std::vector<double> pos;    // node positions (3 per node): particles, then aggregate centroids
  std::vector<char> rot_live; // per node: rotation unknowns coupled (bs = 6)
  double rho = 0;  // power-iteration estimate of rho(D^-1 A)
};

struct Smoother {
  enum Kind { Jacobi, Chebyshev } kind = Jacobi;
  int degree = 1;        // Jacobi: sweeps; Chebyshev: polynomial degree (products = degree - 1)
  double alpha = 10;     // Chebyshev interval [rho_hi / alpha, rho_hi]
  double safety = 1.1;   // Chebyshev: rho_hi = safety * rho estimate
};

enum class Cycle { V, K };

struct HierarchyOptions {
  int max_levels = 20;        // 2 = the two-level method with an exact solve at N / 2
  size_t coarsest_dofs = 200;
  int power_iterations = 10;  // per level, for rho(D^-1 A); 0: the bound ||D^-1 A||_inf instead
  // Coarse nodes carry the 3 translations and 3 infinitesimal rotations about the aggregate
  // centroid (the rigid-body modes of smoothed-aggregation elasticity, unsmoothed): bending
  // modes are locally rotations, which piecewise-constant aggregates cannot represent.
  bool rotations = false;
  // Smoothed aggregation: P = (I - 4 / (3 rho) D^-1 A)^smooth_p P_tent on every level (0: plain).
  int smooth_p = 0;
  // Aggregate shape on every level: ai layers x aj ring positions (2 x 2 by default; 2 x 1 or 1 x 2
  // coarsen one direction only: a probe for anisotropy).
  int ai = 2, aj = 2;
  // A fourth coarse unknown per aggregate: the checkerboard (-1)^(i+j) normal displacement of its
  // particles (then piecewise constant on coarser levels); combines with rotations (7 unknowns, the checkerboard last). The slow error at
  // 80 x 80 was found to be half such a checkerboard (STAPLESIM_PRECOND_MODES).
  bool checker = false;
};

class Hierarchy {
 public:
  // A0: the fine matrix (pinned rows identity); D0inv: the integrator's block-Jacobi inverse (zero
  // on pinned rows); grids0: particle index per limb grid cell (-1 = pinned).
  // pos0: particle positions (3 per particle), for the rotation columns.
  Hierarchy(const SpMat& A0, const SpMat& D0inv, std::vector<Grid> grids0, std::vector<double> pos0,
            const HierarchyOptions& o);

  const std::vector<Level>& levels() const { return lv_; }
  double setup_entries() const { return setup_; }       // Galerkin products, D^-1, rho, factorisation
  double factor_entries() const { return factor_; }     // of which the coarsest factorisation
  double rho_entries() const { return rho_work_; }      // of which the power iterations
  size_t coarsest_dofs() const { return lv_.back().dim; }

  void set(const Smoother& s, Cycle c) { sm_ = s; cycle_ = c; }
  // A lagged hierarchy: a later step's fine matrix and block-Jacobi inverse on level 0, the coarse
  // levels, P and every rho kept from the step the hierarchy was built for.
  // rho_its > 0: the fine level's rho recomputed by that many power iterations.
  void replace_fine(const SpMat& A0, const SpMat& D0inv, int rho_its = 0);
  // Every level's rho taken from another hierarchy of the same shape (a lagged rho).
  void take_rho(const Hierarchy& o) {
    for (size_t l = 0; l < lv_.size() && l < o.lv_.size(); ++l) lv_[l].rho = o.lv_[l].rho;
  }
  Vec apply(const Vec& r, Work& w) const { return cycle(0, r, w); }
  // Additive two-level: D^-1 r + P A_1^-1 P^T r (only for max_levels = 2).
  Vec additive(const Vec& r, Work& w) const;

 private:
  Vec cycle(size_t l, const Vec& r, Work& w) const;
  Vec kinner(size_t l, const Vec& r, Work& w) const;
  Vec smooth(size_t l, const Vec& r, Work& w) const;
  Vec coarse_solve(const Vec& r, Work& w) const;

  std::vector<Level> lv_;
  std::unique_ptr<Eigen::SimplicialLDLT<SpMat>> ldlt_;
  double lnnz_ = 0, setup_ = 0, factor_ = 0, rho_work_ = 0;
  Smoother sm_;
  Cycle cycle_ = Cycle::V;
};

// PCG (fixed symmetric preconditioner) and flexible CG (FCG(1), Notay 2000: each new direction
// A-orthogonalised against the previous one, beta = -z.q / p.q) with the integrator's stop rule
// |r|^2 < lim, counted as the integrator counts (the iteration that meets the rule is not counted).
// Work includes the outer products and vector operations.
using Prec = std::function<Vec(const Vec&, Work&)>;
int pcg(const SpMat& A, const Vec& b, const Vec& x0, const Prec& prec, double lim, bool flexible, Work& w,
        int max_it = 1000, Vec* x_out = nullptr);

}  // namespace bench::precond
