// libFuzzer target: a live NDJSON sample stream (record --stdin) for the shipped scene, read out
// frame by frame (at most 3000 steps); malformed lines are skipped and kept, never thrown.
#include <cstdio>
#include <sstream>

#include "fuzz_common.hpp"
#include "sim/input_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = [] { return std::freopen("/dev/null", "w", stderr) != nullptr; }();  // line reports
  (void)quiet;
  const sim::Scene& sc = fuzz::shipped_scene();
  std::istringstream in(fuzz::bytes(data, size));
  auto src = sim::open_sample_stream(in, sc, "<fuzz>");
  sim::InputFrame f;
  for (int64_t k = 0; k < 3000 && src->next(k, f); ++k) src->take_malformed();
  return 0;
}
