// The recorded input frames of a session, read through a window of the samples table (a session
// can hold millions of rows), dequantised once per window; a frame reuses its buffers. Header-only:
// the second determinism build (tests/determinism_peer) compiles the replay sources without GL (compatibility, replayer, session_verify).
#pragma once
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "record/session_reader.hpp"
#include "sim/input.hpp"
#include "sim/input_source.hpp"

namespace replay {

class SampleFeed {
 public:
  static constexpr int64_t kWindowSteps = 20000;
  explicit SampleFeed(const record::SessionReader& reader) : reader_(&reader) {}

  // Loads the samples of steps [from, to) into the window (replacing it).
  void load(int64_t from, int64_t to);
  // The recorded frame of step k: every sample of the step in arrival order (World::step applies
  // the last valid one per tool). Outside the window, loads [k, k + kWindowSteps). The reference
  // is valid until the next call.
  const sim::InputFrame& frame(int64_t k);

 private:
  const record::SessionReader* reader_;
  int64_t from_ = 0, to_ = 0;              // the window's steps
  std::vector<sim::HapticSample> samples_;  // ordered by (step, seq)
  std::vector<uint32_t> begin_;             // first sample of step from_ + i; to_ - from_ + 1 entries
  sim::InputFrame frame_;
};

inline void SampleFeed::load(int64_t from, int64_t to) {
  if (to < from) to = from;
  samples_.clear();
  begin_.assign(static_cast<size_t>(to - from) + 1, 0);
  from_ = from;
  to_ = to;
  // begin_[i + 1] counts the samples of step from + i first, then becomes a prefix sum.
  int64_t last = from;
  reader_->for_each_sample(from, to, [&](const record::SampleRow& r) {
    if (r.step < last || r.step >= to_)  // the prefix sums below need rows in step order
      throw std::logic_error("SampleFeed: samples not in step order or outside the requested steps");
    last = r.step;
    samples_.push_back(sim::dequantize(r.q, r.tool));
    ++begin_[static_cast<size_t>(r.step - from_) + 1];
  });
  for (size_t i = 1; i < begin_.size(); ++i) begin_[i] += begin_[i - 1];
}

inline const sim::InputFrame& SampleFeed::frame(int64_t k) {
  if (k < from_ || k >= to_) load(k, k + kWindowSteps);
  const size_t i = static_cast<size_t>(k - from_);
  // assign() copies into the existing elements: no allocation once the frame has grown.
  frame_.samples.assign(samples_.begin() + begin_[i], samples_.begin() + begin_[i + 1]);
  return frame_;
}

// A session's recorded frames as the input source of sim::run_steps: step k gets frame(k) for
// k < end_step, and the source has ended after that.
class RecordedInput : public sim::InputSource {
 public:
  RecordedInput(SampleFeed& feed, int64_t end_step) : feed_(&feed), end_(end_step) {}
  bool next(int64_t k, sim::InputFrame& out) override {
    if (k >= end_) return false;
    out.samples = feed_->frame(k).samples;  // copy-assign reuses out's buffer
    return true;
  }
  int64_t end_time_us() const override { return -1; }

 private:
  SampleFeed* feed_;
  int64_t end_;
};

}  // namespace replay
