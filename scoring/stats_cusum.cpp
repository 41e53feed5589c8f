#include "scoring/stats_cusum.hpp"

#include <cmath>
#include <stdexcept>

namespace scoring::stats {

Cusum cusum(const std::vector<bool>& failures, const CusumParams& p) {
  if (!(p.p0 > 0 && p.p0 < p.p1 && p.p1 < 1 && p.alpha > 0 && p.alpha < 1 && p.beta > 0 && p.beta < 1))
    throw std::invalid_argument("cusum: need 0 < p0 < p1 < 1 and alpha, beta in (0, 1)");
  const double P = std::log(p.p1 / p.p0), Q = std::log((1 - p.p0) / (1 - p.p1));
  Cusum c;
  c.s = Q / (P + Q);
  c.h1 = std::log((1 - p.beta) / p.alpha) / (P + Q);
  c.h0 = std::log((1 - p.alpha) / p.beta) / (P + Q);
  double S = 0;
  for (size_t i = 0; i < failures.size(); ++i) {
    S += failures[i] ? 1 - c.s : -c.s;
    c.path.push_back(S);
    const int t = static_cast<int>(i) + 1;
    if (c.first_below < 0 && S <= -c.h0) c.first_below = t;
    if (c.first_above < 0 && S >= c.h1) c.first_above = t;
  }
  return c;
}

}  // namespace scoring::stats
