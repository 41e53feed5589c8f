// Learning-curve CUSUM for a sequence of attempts (Bolsin & Colson 2000; Williams et al. 1992, the
// sequential probability ratio form used in surgical-skill studies). An attempt fails when its score
// is worse than the proficiency level. With acceptable and unacceptable failure rates p0 < p1 and
// error rates alpha (false alarm) and beta (missed alarm):
//   P = ln(p1 / p0), Q = ln((1 - p0) / (1 - p1)), s = Q / (P + Q),
//   h1 = ln((1 - beta) / alpha) / (P + Q) (upper decision limit: failure rate p1, unacceptable),
//   h0 = ln((1 - alpha) / beta) / (P + Q) (lower limit at -h0: failure rate p0, proficient);
//   S_0 = 0, S_t = S_{t-1} + (1 - s) after a failure and S_{t-1} - s after a success.
#pragma once
#include <vector>

namespace scoring::stats {

struct CusumParams {
  double p0 = 0.1, p1 = 0.3, alpha = 0.05, beta = 0.2;
};

struct Cusum {
  double s = 0, h0 = 0, h1 = 0;  // decrement per success, lower (-h0) and upper (h1) limits
  std::vector<double> path;      // S_1 .. S_n
  int first_below = -1;          // 1-based attempt at which S first reached -h0 (proficient), -1 never
  int first_above = -1;          // 1-based attempt at which S first reached h1 (unacceptable), -1 never
};

Cusum cusum(const std::vector<bool>& failures, const CusumParams& p = {});

}  // namespace scoring::stats
