#include "scoring/stats_ranks.hpp"

#include <algorithm>
#include <numeric>

namespace scoring::stats {

double Ranking::tie_sum() const {
  double s = 0;
  for (int t : ties) s += static_cast<double>(t) * t * t - t;
  return s;
}

Ranking midranks(const std::vector<double>& x) {
  std::vector<size_t> idx(x.size());
  std::iota(idx.begin(), idx.end(), size_t{0});
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  Ranking r;
  r.rank.assign(x.size(), 0);
  for (size_t i = 0; i < idx.size();) {
    size_t j = i;
    while (j + 1 < idx.size() && x[idx[j + 1]] == x[idx[i]]) ++j;
    const double mid = (static_cast<double>(i + 1) + static_cast<double>(j + 1)) / 2;  // mean of ranks i+1..j+1
    for (size_t k = i; k <= j; ++k) r.rank[idx[k]] = mid;
    if (j > i) r.ties.push_back(static_cast<int>(j - i + 1));
    i = j + 1;
  }
  return r;
}

}  // namespace scoring::stats
