// Kruskal-Wallis H test with tie correction (R's kruskal.test): H = (12 / (N (N + 1)) sum R_i^2 / n_i
// - 3 (N + 1)) / (1 - sum(t^3 - t) / (N^3 - N)), p = P(chi-square(k - 1) > H). All values equal:
// H and p are NaN (R: NaN). Followed by Dunn's (1964) test of every pair of groups:
// z_ij = (mean rank_i - mean rank_j) / sqrt((N (N + 1) / 12 - sum(t^3 - t) / (12 (N - 1))) (1 / n_i + 1 / n_j)),
// two-sided p = 2 P(Z > |z|), and Holm-adjusted within the pairs (as dunn.test / FSA::dunnTest with
// method "holm").
#pragma once
#include <vector>

namespace scoring::stats {

struct DunnPair {
  int a = 0, b = 0;  // group indices, a < b
  double z = 0;      // > 0: group a has the higher mean rank
  double p = 0, p_holm = 0;
};

struct KruskalWallis {
  int k = 0, n = 0;
  double h = 0, df = 0, p = 0;
  bool all_equal = false;
  std::vector<double> mean_rank;
  std::vector<DunnPair> dunn;  // (0,1), (0,2), ..., (1,2), ...
};

// Groups with no values are ignored (their mean_rank NaN, no Dunn pairs); needs two non-empty groups
// (else std::invalid_argument).
KruskalWallis kruskal_wallis(const std::vector<std::vector<double>>& groups);

}  // namespace scoring::stats
