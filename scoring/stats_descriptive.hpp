// Descriptive statistics of a sample (issue 14). Not in the state path: libm is allowed here.
#pragma once
#include <vector>

namespace scoring::stats {

// Quantile of `x` (any order) at probability p in [0, 1], R's default type 7 (Hyndman & Fan 1996):
// with the sorted values x(1) <= ... <= x(n), h = (n - 1) p + 1, Q = x(floor h) + (h - floor h)
// (x(floor h + 1) - x(floor h)). NaN for an empty sample.
double quantile7(std::vector<double> x, double p);
double median(const std::vector<double>& x);  // quantile7(x, 0.5)

struct Summary {
  int n = 0;
  double median = 0, q1 = 0, q3 = 0, iqr = 0;  // quartiles by type 7; iqr = q3 - q1
  double mean = 0, sd = 0;                       // sd with n - 1 (NaN for n < 2)
  double min = 0, max = 0;
};
Summary summarize(const std::vector<double>& x);  // n = 0: every value NaN

double mean(const std::vector<double>& x);
double sample_variance(const std::vector<double>& x);  // n - 1 denominator; NaN for n < 2

}  // namespace scoring::stats
