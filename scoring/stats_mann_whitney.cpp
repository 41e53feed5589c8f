#include "scoring/stats_mann_whitney.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "scoring/stats_distributions.hpp"
#include "scoring/stats_ranks.hpp"

namespace scoring::stats {

double pwilcox(double w, int m, int n) {
  const int um = m * n;
  if (w < 0) return 0;
  if (w >= um) return 1;
  // c(u; k, c): arrangements of k x-values and c y-values with U = u. The largest value is an x
  // (above all c y-values: adds c) or a y: c(u; k, c) = c(u - c; k - 1, c) + c(u; k, c - 1).
  std::vector<std::vector<double>> prev(static_cast<size_t>(m) + 1), cur;
  for (int k = 0; k <= m; ++k) prev[static_cast<size_t>(k)].assign(1, 1.0);  // c = 0: only u = 0, one way
  for (int c = 1; c <= n; ++c) {
    cur.assign(static_cast<size_t>(m) + 1, {});
    cur[0].assign(1, 1.0);
    for (int k = 1; k <= m; ++k) {
      std::vector<double>& v = cur[static_cast<size_t>(k)];
      v.assign(static_cast<size_t>(k * c) + 1, 0.0);
      const std::vector<double>& left = prev[static_cast<size_t>(k)];        // (k, c - 1)
      const std::vector<double>& down = cur[static_cast<size_t>(k - 1)];     // (k - 1, c), shifted by c
      for (size_t u = 0; u < left.size(); ++u) v[u] += left[u];
      for (size_t u = 0; u < down.size(); ++u) v[u + static_cast<size_t>(c)] += down[u];
    }
    prev.swap(cur);
  }
  const std::vector<double>& f = prev[static_cast<size_t>(m)];
  double total = 0, below = 0;
  const int wi = static_cast<int>(std::floor(w + 1e-7));
  for (size_t u = 0; u < f.size(); ++u) {
    total += f[u];
    if (static_cast<int>(u) <= wi) below += f[u];
  }
  return below / total;
}

MannWhitney mann_whitney(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.empty() || y.empty()) throw std::invalid_argument("mann_whitney: empty sample");
  MannWhitney r;
  r.nx = static_cast<int>(x.size());
  r.ny = static_cast<int>(y.size());
  std::vector<double> pooled = x;
  pooled.insert(pooled.end(), y.begin(), y.end());
  const Ranking rk = midranks(pooled);
  double rx = 0;
  for (size_t i = 0; i < x.size(); ++i) rx += rk.rank[i];
  const double nx = r.nx, ny = r.ny, N = nx + ny;
  r.w = rx - nx * (nx + 1) / 2;
  r.ties = !rk.ties.empty();
  r.rank_biserial = 2 * r.w / (nx * ny) - 1;
  const double mu = nx * ny / 2;
  const double sigma = std::sqrt((nx * ny / 12) * ((N + 1) - rk.tie_sum() / (N * (N - 1))));
  r.all_equal = !(sigma > 0);
  if (!r.all_equal) {
    const double d = r.w - mu;
    const double corr = d > 0 ? 0.5 : (d < 0 ? -0.5 : 0.0);
    r.z = (d - corr) / sigma;
    r.r = std::fabs(d / sigma) / std::sqrt(N);
  } else {
    r.z = std::numeric_limits<double>::quiet_NaN();
    r.r = std::numeric_limits<double>::quiet_NaN();
  }
  r.exact = r.nx < 50 && r.ny < 50 && !r.ties;
  if (r.exact) {
    // Upper tail by symmetry, P(W >= w) = P(W <= nx ny - w): no cancellation for small p.
    const double p = r.w > mu ? pwilcox(nx * ny - r.w, r.nx, r.ny) : pwilcox(r.w, r.nx, r.ny);
    r.p = std::min(1.0, 2 * p);
  } else if (r.all_equal) {
    r.p = std::numeric_limits<double>::quiet_NaN();
  } else {
    r.p = 2 * std::min(normal_cdf(r.z), normal_upper(r.z));
  }
  return r;
}

}  // namespace scoring::stats
