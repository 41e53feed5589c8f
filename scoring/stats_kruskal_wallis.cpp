#include "scoring/stats_kruskal_wallis.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "scoring/stats_distributions.hpp"
#include "scoring/stats_holm.hpp"
#include "scoring/stats_ranks.hpp"

namespace scoring::stats {

KruskalWallis kruskal_wallis(const std::vector<std::vector<double>>& groups) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  KruskalWallis r;
  std::vector<double> pooled;
  std::vector<size_t> owner;
  for (size_t g = 0; g < groups.size(); ++g) {
    if (!groups[g].empty()) ++r.k;
    for (double v : groups[g]) {
      pooled.push_back(v);
      owner.push_back(g);
    }
  }
  if (r.k < 2) throw std::invalid_argument("kruskal_wallis: fewer than two non-empty groups");
  r.n = static_cast<int>(pooled.size());
  const Ranking rk = midranks(pooled);
  std::vector<double> rsum(groups.size(), 0.0);
  for (size_t i = 0; i < pooled.size(); ++i) rsum[owner[i]] += rk.rank[i];
  const double N = r.n;
  double s = 0;
  r.mean_rank.assign(groups.size(), kNaN);
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].empty()) continue;
    const double ng = static_cast<double>(groups[g].size());
    s += rsum[g] * rsum[g] / ng;
    r.mean_rank[g] = rsum[g] / ng;
  }
  const double ties = rk.tie_sum();
  const double corr = 1 - ties / (N * N * N - N);
  r.df = r.k - 1;
  r.all_equal = !(corr > 0);
  if (r.all_equal) {
    r.h = r.p = kNaN;
  } else {
    r.h = (12 / (N * (N + 1)) * s - 3 * (N + 1)) / corr;
    r.p = chisq_upper(r.h, r.df);
  }
  const double var = N * (N + 1) / 12 - ties / (12 * (N - 1));
  std::vector<double> ps;
  for (size_t a = 0; a < groups.size(); ++a)
    for (size_t b = a + 1; b < groups.size(); ++b) {
      if (groups[a].empty() || groups[b].empty()) continue;
      DunnPair d;
      d.a = static_cast<int>(a);
      d.b = static_cast<int>(b);
      const double se = std::sqrt(var * (1 / static_cast<double>(groups[a].size()) + 1 / static_cast<double>(groups[b].size())));
      if (se > 0) {
        d.z = (r.mean_rank[a] - r.mean_rank[b]) / se;
        d.p = 2 * normal_upper(std::fabs(d.z));
      } else {
        d.z = d.p = kNaN;
      }
      r.dunn.push_back(d);
      ps.push_back(d.p);
    }
  const std::vector<double> adj = holm(ps);
  for (size_t i = 0; i < r.dunn.size(); ++i) r.dunn[i].p_holm = adj[i];
  return r;
}

}  // namespace scoring::stats
