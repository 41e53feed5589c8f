// Two-sided Mann-Whitney U (Wilcoxon rank-sum) test with the rule of R's wilcox.test (stats
// package, R 4.x, exact = NULL, correct = TRUE):
//  - exact null distribution of W when both samples have fewer than 50 values and there are no
//    ties: p = min(1, 2 P(W <= w)) for w <= nx ny / 2, else min(1, 2 P(W >= w));
//  - otherwise the normal approximation with tie correction and continuity correction:
//    z = (W - nx ny / 2 - sign(W - nx ny / 2) / 2) / sigma,
//    sigma^2 = nx ny / 12 (nx + ny + 1 - sum(t^3 - t) / ((nx + ny)(nx + ny - 1))), p = 2 min(Phi(z), 1 - Phi(z)).
// W = U of x = sum of x's mid-ranks - nx (nx + 1) / 2. When every value is equal sigma = 0 and R
// gives p = NA: here p is NaN and `all_equal` is set (reported as not computable).
// Effect sizes: rank-biserial r_rb = 2 W / (nx ny) - 1 (> 0: x tends to be larger; Cureton 1956,
// Kerby 2014) and r = |z0| / sqrt(nx + ny) with z0 the tie-corrected normal z without continuity
// correction (Fritz, Morris & Richler 2012).
#pragma once
#include <vector>

namespace scoring::stats {

struct MannWhitney {
  int nx = 0, ny = 0;
  double w = 0;          // U statistic of x (R's W)
  double p = 0;          // two-sided
  bool exact = false;    // exact distribution used
  bool ties = false;
  bool all_equal = false;
  double z = 0;          // normal z with tie + continuity correction (0 when exact ... still computed)
  double rank_biserial = 0;
  double r = 0;          // |z0| / sqrt(N)
};

// Both samples need at least one value (else std::invalid_argument).
MannWhitney mann_whitney(const std::vector<double>& x, const std::vector<double>& y);

// P(W <= w) under H0 without ties (R's pwilcox), by counting rank arrangements.
double pwilcox(double w, int m, int n);

}  // namespace scoring::stats
