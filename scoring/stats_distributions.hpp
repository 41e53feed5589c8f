// Tail probabilities the tests need: standard normal and chi-square. Statistics never feed the
// simulation, so libm (erfc, lgamma, exp, log) is fine here; results are deterministic on one build.
#pragma once

namespace scoring::stats {

double normal_cdf(double z);    // P(Z <= z) = erfc(-z / sqrt 2) / 2
double normal_upper(double z);  // P(Z > z), accurate far in the tail
// P(X > x) for X ~ chi-square(df): the regularized upper incomplete gamma Q(df / 2, x / 2)
// (series for x < a + 1, Lentz continued fraction otherwise; relative error ~1e-15).
double chisq_upper(double x, double df);

}  // namespace scoring::stats
