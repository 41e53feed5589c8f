#include "scoring/reference.hpp"

#include <algorithm>
#include <cmath>

namespace scoring {

void Reference::add(const ScoreResult& r) {
  ++n_;
  for (const Metric& m : r.metrics)
    if (m.value) {
      auto& v = values_[{m.id, m.tool}];
      v.insert(std::upper_bound(v.begin(), v.end(), *m.value), *m.value);
    }
}

const std::vector<double>* Reference::values(const std::string& id, const std::string& tool) const {
  const auto it = values_.find({id, tool});
  return it == values_.end() || it->second.empty() ? nullptr : &it->second;
}

double Reference::percentile(const Metric& m) const {
  const std::vector<double>* v = values(m.id, m.tool);
  if (!v || !m.value) return NAN;
  double worse = 0, equal = 0;
  for (double x : *v) {
    if (x == *m.value) ++equal;
    else if (m.lower_is_better ? x > *m.value : x < *m.value) ++worse;
  }
  return 100 * (worse + 0.5 * equal) / static_cast<double>(v->size());
}

double Reference::median(const Metric& m) const {
  const std::vector<double>* v = values(m.id, m.tool);
  if (!v) return NAN;
  const size_t n = v->size();
  return n % 2 ? (*v)[n / 2] : 0.5 * ((*v)[n / 2 - 1] + (*v)[n / 2]);
}

}  // namespace scoring
