// Live NDJSON sample streams (schemas/sample.schema.json, one object per line): read as they arrive,
// assigned to steps in arrival order (the rule at the top of sim/trajectory.cpp).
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

// ---- Live NDJSON streams ------------------------------------------------------------------------
class StreamSource final : public InputSource {
 public:
  StreamSource(std::istream& in, std::unique_ptr<std::istream> owned, const Scene& sc, std::string name)
      : in_(in), owned_(std::move(owned)), name_(std::move(name)) {
    as_.dt = sc.dt;
    dt_ = sc.dt;
  }
  bool next(int64_t k, InputFrame& out) override {
    out.samples.clear();
    const int64_t end = step_end_time_us(dt_, k);
    while (!eof_ && !(seen_any_ && as_.max_t > end)) read_line(k);
    while (!queue_.empty() && queue_.front().second <= k) {
      out.samples.push_back(std::move(queue_.front().first));
      queue_.pop_front();
    }
    return !out.samples.empty() || !eof_ || !queue_.empty();
  }
  int64_t end_time_us() const override { return -1; }
  std::vector<MalformedLine> take_malformed() override {
    std::vector<MalformedLine> m;
    m.swap(malformed_);
    return m;
  }

 private:
  void read_line(int64_t k) {
    // At most budget::kMaxStreamLineBytes of a line are kept (the rest is skipped): a stream
    // without newlines cannot grow memory without bound.
    std::string line;
    bool too_long = false, got = false;
    std::streambuf* sb = in_.rdbuf();
    for (;;) {
      const int c = sb ? sb->sbumpc() : std::char_traits<char>::eof();
      if (c == std::char_traits<char>::eof()) break;
      got = true;
      if (c == '\n') break;
      if (static_cast<int64_t>(line.size()) < budget::kMaxStreamLineBytes) line += static_cast<char>(c);
      else too_long = true;
    }
    if (!got) {
      eof_ = true;
      return;
    }
    ++line_no_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!too_long && line.find_first_not_of(" \t") == std::string::npos) return;  // blank lines are allowed
    std::string why;
    HapticSample s;
    if (too_long) {
      why = "line longer than " + std::to_string(budget::kMaxStreamLineBytes) + " bytes";
    } else {
      try {
        json j;
        try {
          j = json::parse(line);
        } catch (const json::out_of_range&) {
          j = json::parse(tame_overflow(line));
        }
        if (const std::string dup = jr::duplicate_key_path(line); !dup.empty())
          why = dup + ": duplicate key (the member is given twice)";
        Problem pr;
        if (why.empty() && !read_sample(j, &s, &pr)) why = (pr.path.empty() ? std::string() : pr.path + ": ") + pr.what;
      } catch (const json::exception& e) {
        why = std::string("not valid JSON (") + e.what() + ")";
      }
    }
    int64_t step = 0;
    if (why.empty()) why = as_.assign(s.device_time_us, k, &step);
    if (!why.empty()) {
      std::fprintf(stderr, "%s:%lld: malformed sample line skipped: %s\n", name_.c_str(),
                   static_cast<long long>(line_no_), why.c_str());
      malformed_.push_back({k, line, why});
      return;
    }
    seen_any_ = true;
    queue_.emplace_back(std::move(s), step);
  }

  std::istream& in_;
  std::unique_ptr<std::istream> owned_;
  std::string name_;
  double dt_ = 1e-3;
  Assigner as_;
  bool eof_ = false, seen_any_ = false;
  int64_t line_no_ = 0;
  std::deque<std::pair<HapticSample, int64_t>> queue_;
  std::vector<MalformedLine> malformed_;
};

}  // namespace

std::unique_ptr<InputSource> make_stream_source(std::istream& in, std::unique_ptr<std::istream> owned, const Scene& sc,
                                                const std::string& name) {
  return std::make_unique<StreamSource>(in, std::move(owned), sc, name);
}


}  // namespace sim::input_detail
