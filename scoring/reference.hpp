// Reference (expert) sessions: each metric of a scored session placed as a percentile of theirs.
#pragma once
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "scoring/score.hpp"

namespace scoring {

class Reference {
 public:
  void add(const ScoreResult& r);
  size_t sessions() const { return n_; }
  // Values of metric (id, tool) over the reference sessions (sorted), empty if none.
  const std::vector<double>* values(const std::string& id, const std::string& tool) const;
  // Mid-rank percentile of value v among the reference values: 100 * (worse + equal / 2) / n, where
  // "worse" follows the metric's direction (100 = better than every reference session). NaN if none.
  double percentile(const Metric& m) const;
  double median(const Metric& m) const;

 private:
  std::map<std::pair<std::string, std::string>, std::vector<double>> values_;
  size_t n_ = 0;
};

}  // namespace scoring
