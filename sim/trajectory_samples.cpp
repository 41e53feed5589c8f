// Dense sample lists (schemas/trajectory.schema.json "samples"): samples as given, assigned to steps
// in arrival order (the rule at the top of sim/trajectory.cpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>

#include "sim/budget.hpp"
#include "sim/error.hpp"
#include "sim/input_file.hpp"
#include "sim/input_parsing.hpp"
#include "sim/world.hpp"

namespace sim::input_detail {

namespace {

// ---- Dense sample lists -------------------------------------------------------------------------
class SampleListSource final : public InputSource {
 public:
  SampleListSource(std::vector<HapticSample> samples, std::vector<int64_t> steps)
      : samples_(std::move(samples)), steps_(std::move(steps)) {
    for (const HapticSample& s : samples_) end_ = std::max(end_, s.device_time_us);
  }
  bool next(int64_t k, InputFrame& out) override {
    out.samples.clear();
    while (next_ < samples_.size() && steps_[next_] <= k) out.samples.push_back(samples_[next_++]);
    return !out.samples.empty() || next_ < samples_.size();
  }
  int64_t end_time_us() const override { return end_; }

 private:
  std::vector<HapticSample> samples_;
  std::vector<int64_t> steps_;
  size_t next_ = 0;
  int64_t end_ = -1;
};

}  // namespace

std::unique_ptr<InputSource> parse_sample_list(const jr::Node& list, const Scene& sc) {
  std::vector<HapticSample> samples;
  std::vector<int64_t> steps;
  Assigner as;
  as.dt = sc.dt;
  for (size_t i = 0; i < list.size(); ++i) {
    const jr::Node n = list.at(i);
    HapticSample s;
    Problem pr;
    if (!read_sample(*n.j, &s, &pr)) throw InputError(*list.file, n.path + pr.path, pr.what);
    int64_t k;
    const std::string why = as.assign(s.device_time_us, 0, &k);
    if (!why.empty()) throw InputError(*list.file, n.path + "/t_us", why);
    samples.push_back(std::move(s));
    steps.push_back(k);
  }
  return std::make_unique<SampleListSource>(std::move(samples), std::move(steps));
}

}  // namespace sim::input_detail
