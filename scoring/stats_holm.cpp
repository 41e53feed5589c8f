#include "scoring/stats_holm.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace scoring::stats {

std::vector<double> holm(const std::vector<double>& p) {
  std::vector<double> out(p.size(), std::nan(""));
  std::vector<size_t> idx;
  for (size_t i = 0; i < p.size(); ++i)
    if (!std::isnan(p[i])) idx.push_back(i);
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  const double m = static_cast<double>(idx.size());
  double run = 0;
  for (size_t j = 0; j < idx.size(); ++j) {
    run = std::max(run, std::min(1.0, (m - static_cast<double>(j)) * p[idx[j]]));
    out[idx[j]] = run;
  }
  return out;
}

}  // namespace scoring::stats
