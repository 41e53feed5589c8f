#include "scoring/stats_descriptive.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace scoring::stats {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

double quantile7(std::vector<double> x, double p) {
  if (x.empty()) return kNaN;
  std::sort(x.begin(), x.end());
  const double h = static_cast<double>(x.size() - 1) * p;  // 0-based: (n - 1) p
  const double lo = std::floor(h);
  const size_t i = static_cast<size_t>(lo);
  if (i + 1 >= x.size()) return x.back();
  return x[i] + (h - lo) * (x[i + 1] - x[i]);
}

double median(const std::vector<double>& x) { return quantile7(x, 0.5); }

double mean(const std::vector<double>& x) {
  if (x.empty()) return kNaN;
  double s = 0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}

double sample_variance(const std::vector<double>& x) {
  if (x.size() < 2) return kNaN;
  const double m = mean(x);
  double s = 0;
  for (double v : x) s += (v - m) * (v - m);
  return s / static_cast<double>(x.size() - 1);
}

Summary summarize(const std::vector<double>& x) {
  Summary s;
  s.n = static_cast<int>(x.size());
  if (x.empty()) {
    s.median = s.q1 = s.q3 = s.iqr = s.mean = s.sd = s.min = s.max = kNaN;
    return s;
  }
  s.median = quantile7(x, 0.5);
  s.q1 = quantile7(x, 0.25);
  s.q3 = quantile7(x, 0.75);
  s.iqr = s.q3 - s.q1;
  s.mean = mean(x);
  s.sd = std::sqrt(sample_variance(x));
  s.min = *std::min_element(x.begin(), x.end());
  s.max = *std::max_element(x.begin(), x.end());
  return s;
}

}  // namespace scoring::stats
