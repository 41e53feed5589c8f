#include "scoring/stats_cronbach.hpp"

#include <cmath>
#include <stdexcept>

#include "scoring/stats_descriptive.hpp"

namespace scoring::stats {

CronbachAlpha cronbach_alpha(const std::vector<std::vector<std::optional<int>>>& rows, const std::vector<int>& scale,
                             const std::vector<bool>& reverse) {
  const size_t k = scale.size();
  if (reverse.size() != k) throw std::invalid_argument("cronbach_alpha: scale and reverse differ in length");
  CronbachAlpha r;
  r.items = static_cast<int>(k);
  std::vector<std::vector<double>> cols(k);
  std::vector<double> total;
  for (const auto& row : rows) {
    if (row.size() != k) throw std::invalid_argument("cronbach_alpha: row length differs from the item count");
    bool complete = true;
    for (const auto& a : row) complete = complete && a.has_value();
    if (!complete) { ++r.excluded_rows; continue; }
    ++r.complete_rows;
    double t = 0;
    for (size_t i = 0; i < k; ++i) {
      const double v = reverse[i] ? scale[i] + 1 - *row[i] : *row[i];
      cols[i].push_back(v);
      t += v;
    }
    total.push_back(t);
  }
  if (k < 2 || r.complete_rows < 2) { r.alpha = std::nan(""); return r; }
  double sv = 0;
  for (const auto& c : cols) sv += sample_variance(c);
  const double vt = sample_variance(total);
  const double kk = static_cast<double>(k);
  r.alpha = vt > 0 ? kk / (kk - 1) * (1 - sv / vt) : std::nan("");
  return r;
}

}  // namespace scoring::stats
