// Cronbach's (1951) alpha of a Likert scale: alpha = k / (k - 1) (1 - sum var(item) / var(total)),
// sample variances (n - 1), over the complete rows only (a row with any missing answer is excluded
// and counted). Reverse-scored items are scored scale + 1 - answer before anything else (what
// psych::alpha does with keys = -1 and the item's min + max). NaN with fewer than two complete rows,
// fewer than two items, or zero total variance.
#pragma once
#include <optional>
#include <vector>

namespace scoring::stats {

struct CronbachAlpha {
  double alpha = 0;
  int items = 0;
  int complete_rows = 0;
  int excluded_rows = 0;  // rows with a missing answer
};

// rows[r][i]: answer of respondent r to item i (1..scale[i]) or none.
CronbachAlpha cronbach_alpha(const std::vector<std::vector<std::optional<int>>>& rows, const std::vector<int>& scale,
                             const std::vector<bool>& reverse);

}  // namespace scoring::stats
