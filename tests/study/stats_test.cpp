// Study statistics against R 4.2.2 (Debian bookworm r-base-core 4.2.2.20221110-2): wilcox.test
// (exact = NULL, correct = TRUE), kruskal.test, p.adjust(method = "holm"), quantile(type = 7),
// sd, pchisq(lower.tail = FALSE), and psych::alpha 2.2.9 (r-cran-psych) for Cronbach's alpha.
// Dunn's z has no package in Debian: its reference values are R evaluating the formula of Dunn
// (1964) on R's own rank() and pnorm(). The script that printed every expected value is
// tests/study/reference_values.R. The exact Mann-Whitney distribution is also checked against a
// brute-force enumeration of all rank assignments. Tolerance: 1e-9 relative on p-values, 1e-12
// on statistics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "scoring/stats_cronbach.hpp"
#include "scoring/stats_cusum.hpp"
#include "scoring/stats_descriptive.hpp"
#include "scoring/stats_distributions.hpp"
#include "scoring/stats_holm.hpp"
#include "scoring/stats_kruskal_wallis.hpp"
#include "scoring/stats_mann_whitney.hpp"

using namespace scoring::stats;

namespace {
void expect_rel(double got, double want, double rel = 1e-9) {
  EXPECT_NEAR(got, want, rel * std::fabs(want)) << "got " << got << " want " << want;
}

struct MwCase {
  const char* name;
  std::vector<double> x, y;
  double w, p;
  bool exact;
};
}  // namespace

TEST(StudyStats, MannWhitneyMatchesR) {
  const std::vector<MwCase> cases = {
      {"a: 3 vs 4, exact", {1.1, 2.5, 3.7}, {4.2, 5.0, 0.3, 6.1}, 3, 0.40000000000000002, true},
      {"b: 1 vs 2, exact", {5}, {1, 2}, 2, 0.66666666666666674, true},
      {"c: ties, normal", {1, 2, 2, 3}, {2, 3, 3, 4, 5}, 3, 0.099342247853465279, false},
      {"d: 8 vs 12, exact", {3.1, 4.7, 1.2, 8.8, 6.5, 2.2, 9.9, 7.3},
       {10.5, 11.2, 5.5, 12.8, 13.1, 14.4, 6.6, 15.0, 16.2, 17.7, 18.1, 4.1}, 12, 0.0040962133841390804, true},
      {"f: 2 vs 3 ties", {1, 1}, {1, 2, 2}, 1, 0.31731050786291409, false},
      {"g: 1 vs 2 tie", {7}, {7, 8}, 0.5, 1.0, false},
      {"i: 10 vs 10 separated, exact", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, {11, 12, 13, 14, 15, 16, 17, 18, 19, 20}, 0,
       1.082508822446903e-05, true},
  };
  for (const MwCase& c : cases) {
    SCOPED_TRACE(c.name);
    const MannWhitney r = mann_whitney(c.x, c.y);
    EXPECT_DOUBLE_EQ(r.w, c.w);
    expect_rel(r.p, c.p);
    EXPECT_EQ(r.exact, c.exact);
  }
}

TEST(StudyStats, MannWhitneyLargeSamplesNormalApproximation) {
  // R: set.seed(1); x <- round(rnorm(60, 10, 2), 1); y <- round(rnorm(55, 11, 2), 1)
  const std::vector<double> x = {8.7, 10.4, 8.3, 13.2, 10.7, 8.4, 11, 11.5, 11.2, 9.4, 13, 10.8, 8.8, 5.6, 12.2,
                                 9.9, 10, 11.9, 11.6, 11.2, 11.8, 11.6, 10.1, 6, 11.2, 9.9, 9.7, 7.1, 9, 10.8,
                                 12.7, 9.8, 10.8, 9.9, 7.2, 9.2, 9.2, 9.9, 12.2, 11.5, 9.7, 9.5, 11.4, 11.1, 8.6,
                                 8.6, 10.7, 11.5, 9.8, 11.8, 10.8, 8.8, 10.7, 7.7, 12.9, 14, 9.3, 7.9, 11.1, 9.7};
  const std::vector<double> y = {15.8, 10.9, 12.4, 11.1, 9.5, 11.4, 7.4, 13.9, 11.3, 15.3, 12, 9.6, 12.2, 9.1,
                                 8.5, 11.6, 10.1, 11, 11.1, 9.8, 9.9, 10.7, 13.4, 8, 12.2, 11.7, 13.1, 10.4, 11.7,
                                 11.5, 9.9, 13.4, 13.3, 12.4, 14.2, 12.1, 8.4, 9.9, 8.6, 10.1, 9.8, 11.1, 9.2,
                                 11.3, 9.7, 14.5, 12.4, 12.8, 11.8, 14.4, 9.7, 10.1, 13.9, 9.7, 10.6};
  ASSERT_EQ(x.size(), 60u);
  ASSERT_EQ(y.size(), 55u);
  const MannWhitney r = mann_whitney(x, y);
  EXPECT_DOUBLE_EQ(r.w, 1167.5);
  expect_rel(r.p, 0.0069386609639384041);
  EXPECT_FALSE(r.exact);
  EXPECT_NEAR(r.rank_biserial, 2 * 1167.5 / (60.0 * 55) - 1, 1e-15);
  EXPECT_GT(r.r, 0.2);
  EXPECT_LT(r.r, 0.3);  // |z0| / sqrt(115) with |z0| ~ 2.7
}

TEST(StudyStats, MannWhitneyAllEqualIsNotComputable) {
  // R: wilcox.test(c(2,2), c(2,2,2)) gives W = 3 and p-value NaN.
  const MannWhitney r = mann_whitney({2, 2}, {2, 2, 2});
  EXPECT_DOUBLE_EQ(r.w, 3);
  EXPECT_TRUE(r.all_equal);
  EXPECT_TRUE(std::isnan(r.p));
  EXPECT_DOUBLE_EQ(r.rank_biserial, 0);
}

TEST(StudyStats, ExactDistributionEqualsBruteForceEnumeration) {
  // Every way of choosing which m of the m + n ranks belong to x, counted by U.
  for (int m = 1; m <= 5; ++m)
    for (int n = 1; n <= 6; ++n) {
      const int N = m + n;
      std::vector<double> count(static_cast<size_t>(m * n) + 1, 0);
      double total = 0;
      for (int mask = 0; mask < (1 << N); ++mask) {
        if (__builtin_popcount(static_cast<unsigned>(mask)) != m) continue;
        int rank_sum = 0;
        for (int b = 0; b < N; ++b)
          if (mask & (1 << b)) rank_sum += b + 1;
        count[static_cast<size_t>(rank_sum - m * (m + 1) / 2)] += 1;
        total += 1;
      }
      double cum = 0;
      for (int u = 0; u <= m * n; ++u) {
        cum += count[static_cast<size_t>(u)];
        EXPECT_NEAR(pwilcox(u, m, n), cum / total, 1e-14) << "m " << m << " n " << n << " u " << u;
      }
    }
}

TEST(StudyStats, KruskalWallisMatchesR) {
  struct Case { const char* name; std::vector<std::vector<double>> g; double h, p; };
  const std::vector<Case> cases = {
      {"k1: no ties, 5/4/5", {{2.9, 3.0, 2.5, 2.6, 3.2}, {3.8, 2.7, 4.0, 2.4}, {2.8, 3.4, 3.7, 2.2, 2.0}},
       0.77142857142857224, 0.67996477357889362},
      {"k2: ties, 3/2/3", {{1, 2, 2}, {2, 3}, {3, 3, 4}}, 5.1885964912280684, 0.074698277529690146},
      {"k3: n = 1, 2, 3", {{5}, {1, 2}, {7, 8, 9}}, 4.2857142857142847, 0.11731916609425083},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const KruskalWallis r = kruskal_wallis(c.g);
    EXPECT_NEAR(r.h, c.h, 1e-12 * c.h);
    expect_rel(r.p, c.p);
    EXPECT_EQ(r.df, 2);
  }
  // R: kruskal.test(list(c(1,1), c(1,1,1), c(1))) gives H = NaN, p = NaN.
  const KruskalWallis eq = kruskal_wallis({{1, 1}, {1, 1, 1}, {1}});
  EXPECT_TRUE(eq.all_equal);
  EXPECT_TRUE(std::isnan(eq.h));
  EXPECT_TRUE(std::isnan(eq.p));
}

TEST(StudyStats, DunnMatchesRFormula) {
  const KruskalWallis d1 = kruskal_wallis({{2.9, 3.0, 2.5, 2.6, 3.2}, {3.8, 2.7, 4.0, 2.4}, {2.8, 3.4, 3.7, 2.2, 2.0}});
  ASSERT_EQ(d1.dunn.size(), 3u);
  expect_rel(d1.dunn[0].z, -0.6414269805898184, 1e-12);
  expect_rel(d1.dunn[1].z, 0.22677868380553654, 1e-12);
  expect_rel(d1.dunn[2].z, 0.85523597411975816, 1e-12);
  expect_rel(d1.dunn[0].p, 0.52124530811481495);
  expect_rel(d1.dunn[1].p, 0.82059583975544081);
  expect_rel(d1.dunn[2].p, 0.39242052447658171);
  for (const DunnPair& d : d1.dunn) EXPECT_DOUBLE_EQ(d.p_holm, 1.0);
  const KruskalWallis d2 = kruskal_wallis({{1, 2, 2}, {2, 3}, {3, 3, 4}});  // with ties
  expect_rel(d2.dunn[0].z, -1.0186850829601923, 1e-12);
  expect_rel(d2.dunn[1].z, -2.277849093164003, 1e-12);
  expect_rel(d2.dunn[1].p, 0.022735570191144285);
  expect_rel(d2.dunn[0].p_holm, 0.61670499328843165);
  expect_rel(d2.dunn[1].p_holm, 0.06820671057343286);
  expect_rel(d2.dunn[2].p_holm, 0.61670499328843165);
}

TEST(StudyStats, HolmMatchesR) {
  const std::vector<double> adj = holm({0.01, 0.04, 0.03, 0.005, 0.5, std::nan("")});
  const double want[] = {0.04, 0.09, 0.09, 0.025, 0.5};
  for (int i = 0; i < 5; ++i) expect_rel(adj[static_cast<size_t>(i)], want[i]);
  EXPECT_TRUE(std::isnan(adj[5]));  // not counted in m (R's p.adjust also leaves NA out of n)
}

TEST(StudyStats, QuantileType7AndSdMatchR) {
  const std::vector<double> x = {7, 1, 3, 10, 4, 4};
  EXPECT_DOUBLE_EQ(quantile7(x, 0.25), 3.25);
  EXPECT_DOUBLE_EQ(quantile7(x, 0.5), 4);
  EXPECT_DOUBLE_EQ(quantile7(x, 0.75), 6.25);
  const Summary s = summarize(x);
  EXPECT_DOUBLE_EQ(s.iqr, 3.0);
  EXPECT_NEAR(s.sd, 3.1885210782848317, 1e-14);
  EXPECT_NEAR(s.mean, 29.0 / 6, 1e-15);
  const Summary one = summarize({2.5});  // n = 1: quartiles equal the value, sd not defined (R: NA)
  EXPECT_DOUBLE_EQ(one.q1, 2.5);
  EXPECT_DOUBLE_EQ(one.q3, 2.5);
  EXPECT_TRUE(std::isnan(one.sd));
  EXPECT_DOUBLE_EQ(quantile7({1, 9}, 0.25), 3);
  EXPECT_DOUBLE_EQ(quantile7({1, 9}, 0.75), 7);
  EXPECT_TRUE(std::isnan(summarize({}).median));
}

TEST(StudyStats, ChiSquareUpperTailMatchesR) {
  expect_rel(chisq_upper(5.99, 2), 0.05003662708658628);
  expect_rel(chisq_upper(0.3, 1), 0.58388242077036523);
  expect_rel(chisq_upper(40, 3), 1.0655090334255863e-08);
  expect_rel(chisq_upper(7.5, 5), 0.18602983360286701);
  expect_rel(chisq_upper(100, 4), 9.8366242246159821e-21);
}

TEST(StudyStats, CronbachAlphaMatchesPsych) {
  using R = std::vector<std::optional<int>>;
  const std::vector<R> rows = {{4, 5, 4, 2, 5}, {3, 4, 3, 3, 4}, {5, 5, 4, 1, 5}, {2, 3, 2, 4, 3},
                               {4, 4, 5, 2, 4}, {3, 3, 3, 3, 2}, {std::nullopt, 4, 4, 2, 5}, {5, 4, 5, 1, 4}};
  const CronbachAlpha a = cronbach_alpha(rows, {5, 5, 5, 5, 5}, {false, false, false, true, false});
  EXPECT_EQ(a.complete_rows, 7);
  EXPECT_EQ(a.excluded_rows, 1);
  EXPECT_NEAR(a.alpha, 0.93614718614718617, 1e-12);
  // Without the reverse-scored item (psych::alpha on columns 1, 2, 3, 5).
  std::vector<R> four;
  for (const R& r : rows) four.push_back({r[0], r[1], r[2], r[4]});
  EXPECT_NEAR(cronbach_alpha(four, {5, 5, 5, 5}, {false, false, false, false}).alpha, 0.90167865707434047, 1e-12);
  // All answers equal: total variance 0, alpha not defined.
  EXPECT_TRUE(std::isnan(cronbach_alpha({{3, 3}, {3, 3}}, {5, 5}, {false, false}).alpha));
}

TEST(StudyStats, CusumLimitsAndPath) {
  // The defaults p0 = 0.1, p1 = 0.3, alpha 0.05, beta 0.2, worked by hand: P = ln 3,
  // Q = ln(0.9 / 0.7), s = Q / (P + Q) = 0.186169, h1 = ln(0.8 / 0.05) / (P + Q) = 2.05388,
  // h0 = ln(0.95 / 0.2) / (P + Q) = 1.15424.
  const double P = std::log(3.0), Q = std::log(0.9 / 0.7);
  const Cusum c = cusum({true, false, false, false, false, false, false, false, false, false});
  EXPECT_NEAR(c.s, Q / (P + Q), 1e-15);
  EXPECT_NEAR(c.h1, std::log(0.8 / 0.05) / (P + Q), 1e-15);
  EXPECT_NEAR(c.h0, std::log(0.95 / 0.2) / (P + Q), 1e-15);
  EXPECT_NEAR(c.s, 0.186169, 1e-6);
  EXPECT_NEAR(c.h1, 2.05388, 1e-5);
  EXPECT_NEAR(c.h0, 1.15424, 1e-5);
  EXPECT_NEAR(c.path[0], 1 - c.s, 1e-15);
  EXPECT_NEAR(c.path[9], 1 - 10 * c.s, 1e-14);
  EXPECT_EQ(c.first_above, -1);
  // S_t = 1 - t s reaches -h0 = -1.1542 first at t = 12 (1 - 11 s = -1.048, 1 - 12 s = -1.234).
  std::vector<bool> f(15, false);
  f[0] = true;
  EXPECT_EQ(cusum(f).first_below, 12);
  EXPECT_EQ(cusum(std::vector<bool>(5, true)).first_above, 3);  // 2 (1 - s) = 1.63 < h1 <= 3 (1 - s) = 2.44
}
