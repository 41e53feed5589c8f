// Shared declarations of `staplesim bench precond` (bench_precond.cpp measures, precond_report.cpp
// writes the Markdown section): the preconditioner variants and the measured rows.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/bench.hpp"
#include "bench/precond_multigrid.hpp"

namespace bench::precond {

struct Config {
  double tol = 1e-4;
  int power_iterations = 10;
  size_t coarsest_dofs = 200;
};

struct Variant {
  enum Kind { BlockJacobi, Additive, Cycle } kind = Cycle;
  const char* name = "";
  int levels = 0;  // 2: two-level with an exact solve at N / 2; 0: the recursive hierarchy
  Smoother smoother;
  precond::Cycle cycle = precond::Cycle::V;
  bool rot = false;  // coarse nodes with rotation unknowns (HierarchyOptions::rotations)
  int sa = 0;        // prolongator smoothing steps (HierarchyOptions::smooth_p)
  bool checker = false;  // checkerboard-normal coarse unknown (HierarchyOptions::checker)
  int ai = 2, aj = 2;  // aggregate shape: layers x ring positions (HierarchyOptions::ai, aj)
};

inline Smoother jac(int nu) {
  Smoother s;
  s.kind = Smoother::Jacobi;
  s.degree = nu;
  return s;
}
inline Smoother cheb(int k, double alpha = 10) {
  Smoother s;
  s.kind = Smoother::Chebyshev;
  s.degree = k;
  s.alpha = alpha;
  return s;
}

inline const std::vector<Variant>& variants() {
  static const std::vector<Variant> v = {
      {Variant::BlockJacobi, "block Jacobi", 0, {}, Cycle::V},
      {Variant::Additive, "2L additive", 2, {}, Cycle::V},
      {Variant::Cycle, "2L V Jac(1)", 2, jac(1), Cycle::V},
      {Variant::Cycle, "2L V Jac(2)", 2, jac(2), Cycle::V},
      {Variant::Cycle, "2L V Cheb2", 2, cheb(2), Cycle::V},
      {Variant::Cycle, "2L V Cheb3", 2, cheb(3), Cycle::V},
      {Variant::Cycle, "2L V Cheb4", 2, cheb(4), Cycle::V},
      {Variant::Cycle, "ML V Jac(1)", 0, jac(1), Cycle::V},
      {Variant::Cycle, "ML V Cheb2", 0, cheb(2), Cycle::V},
      {Variant::Cycle, "ML V Cheb3", 0, cheb(3), Cycle::V},
      {Variant::Cycle, "ML V Cheb4", 0, cheb(4), Cycle::V},
      {Variant::Cycle, "ML K Jac(1)", 0, jac(1), Cycle::K},
      {Variant::Cycle, "ML K Jac(2)", 0, jac(2), Cycle::K},
      {Variant::Cycle, "ML K Cheb2", 0, cheb(2), Cycle::K},
      {Variant::Cycle, "ML K Cheb3", 0, cheb(3), Cycle::K},
      {Variant::Cycle, "ML K Cheb4", 0, cheb(4), Cycle::K},
      {Variant::Cycle, "2L+rot V Jac(1)", 2, jac(1), Cycle::V, true},
      {Variant::Cycle, "2L+rot V Cheb2", 2, cheb(2), Cycle::V, true},
      {Variant::Cycle, "2L+rot V Cheb3", 2, cheb(3), Cycle::V, true},
      {Variant::Cycle, "ML+rot V Jac(1)", 0, jac(1), Cycle::V, true},
      {Variant::Cycle, "ML+rot V Cheb2", 0, cheb(2), Cycle::V, true},
      {Variant::Cycle, "ML+rot V Cheb3", 0, cheb(3), Cycle::V, true},
      {Variant::Cycle, "ML+rot K Cheb2", 0, cheb(2), Cycle::K, true},
      {Variant::Cycle, "ML+rot K Cheb3", 0, cheb(3), Cycle::K, true},
      {Variant::Cycle, "ML SA V Jac(1)", 0, jac(1), Cycle::V, false, 1},
      {Variant::Cycle, "ML SA V Cheb2", 0, cheb(2), Cycle::V, false, 1},
      {Variant::Cycle, "ML SA V Cheb3", 0, cheb(3), Cycle::V, false, 1},
      {Variant::Cycle, "ML SA+rot V Jac(1)", 0, jac(1), Cycle::V, true, 1},
      {Variant::Cycle, "ML SA+rot V Cheb2", 0, cheb(2), Cycle::V, true, 1},
      {Variant::Cycle, "ML SA+rot V Cheb3", 0, cheb(3), Cycle::V, true, 1},
      // Is it the smoother or the coarse space? A degree-8 smoother with the exact coarse solve.
      {Variant::Cycle, "2L V Cheb8", 2, cheb(8), Cycle::V},
      {Variant::Cycle, "2L+rot V Cheb8", 2, cheb(8), Cycle::V, true},
      // Anisotropy probe: aggregates of 2 layers x 1 ring position, 1 x 2, and 4 x 1 / 1 x 4.
      {Variant::Cycle, "2L V Cheb3 agg 2x1", 2, cheb(3), Cycle::V, false, 0, false, 2, 1},
      {Variant::Cycle, "2L V Cheb3 agg 1x2", 2, cheb(3), Cycle::V, false, 0, false, 1, 2},
      {Variant::Cycle, "2L V Cheb3 agg 4x1", 2, cheb(3), Cycle::V, false, 0, false, 4, 1},
      {Variant::Cycle, "2L V Cheb3 agg 1x4", 2, cheb(3), Cycle::V, false, 0, false, 1, 4},
      {Variant::Cycle, "2L+cb V Cheb2", 2, cheb(2), Cycle::V, false, 0, true},
      {Variant::Cycle, "2L+cb V Cheb3", 2, cheb(3), Cycle::V, false, 0, true},
      {Variant::Cycle, "ML+cb V Jac(1)", 0, jac(1), Cycle::V, false, 0, true},
      {Variant::Cycle, "ML+cb V Cheb2", 0, cheb(2), Cycle::V, false, 0, true},
      {Variant::Cycle, "ML+cb V Cheb3", 0, cheb(3), Cycle::V, false, 0, true},
      {Variant::Cycle, "ML+rot+cb V Jac(1)", 0, jac(1), Cycle::V, true, 0, true},
      {Variant::Cycle, "ML+rot+cb V Cheb2", 0, cheb(2), Cycle::V, true, 0, true},
      {Variant::Cycle, "ML+rot+cb V Cheb3", 0, cheb(3), Cycle::V, true, 0, true},
      {Variant::Cycle, "ML+rot+cb V Cheb4", 0, cheb(4), Cycle::V, true, 0, true},
      {Variant::Cycle, "ML+rot+cb K Cheb2", 0, cheb(2), Cycle::K, true, 0, true},
      {Variant::Cycle, "2L+rot+cb V Cheb2", 2, cheb(2), Cycle::V, true, 0, true},
  };
  return v;
}

// Chebyshev interval sensitivity: warm counts of these variants for each alpha.
struct Sweep {
  size_t variant;
};
inline constexpr double kAlphas[] = {4, 8, 15, 30};
inline const std::vector<Sweep>& sweeps() {
  static const std::vector<Sweep> s = {{5}, {9}, {14}, {42}};
  return s;
}

// rho(D^-1 A) by fewer or more power iterations per level: warm counts and setup of these variants.
inline constexpr int kPowerIts[] = {3, 5, 10, 40, 0};  // 0: the bound ||D^-1 A||_inf
inline constexpr size_t kPowerVariants[] = {9, 21, 42};

// Lagged hierarchies: built from the system this many steps before the measured one (descending).
inline constexpr int kLags[] = {100, 10, 1};
inline constexpr size_t kLagVariants[] = {8, 42};

struct Result {
  int it[2] = {};        // [zero start, warm start] at cfg.tol
  double work[2] = {};   // per solve, fine-product equivalents (cycle + outer CG)
  double setup = 0;      // per step (hierarchy), fine-product equivalents
  double factor = 0;     // of which the coarsest factorisation
  double rho = 0;        // of which the power iterations (rho may be lagged: see the lag table)
};

struct Row {
  int n = 0;
  size_t dofs = 0, coarse = 0, coarsest = 0;
  int levels = 0;
  double rho = 0, nnz = 0;
  int solver = 0;  // the integrator's own CG iterations for this step
  std::vector<Result> res;
  std::vector<int> alpha;  // [sweep][alpha] warm counts
  std::vector<Result> power;  // [kPowerVariants][kPowerIts]
  std::vector<int> lagged;    // [kLagVariants][kLags][stale, fine rho refreshed, only rho lagged] warm counts
};

// The Markdown section (tables of counts, work, alpha and power-iteration sensitivity).
std::string report(const std::vector<Row>& rows, const Config& cfg, int settle, const Options& opt, const nlohmann::json& j);

}  // namespace bench::precond
