// Mid-ranks of pooled samples and their tie groups (for Mann-Whitney, Kruskal-Wallis, Dunn).
#pragma once
#include <vector>

namespace scoring::stats {

struct Ranking {
  std::vector<double> rank;   // mid-rank of each value (1-based, ties get the mean of their ranks)
  std::vector<int> ties;      // size of every tie group with more than one value
  double tie_sum() const;     // sum of t^3 - t over the tie groups
};

// Values compared exactly (==); NaN is not allowed (callers drop missing values first).
Ranking midranks(const std::vector<double>& x);

}  // namespace scoring::stats
