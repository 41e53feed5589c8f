// libFuzzer target (tests/fuzz/fuzz_entries.hpp: fuzz::ndjson).
#include "tests/fuzz/fuzz_entries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The stream reports every malformed line on stderr: quiet while fuzzing.
  static const bool quiet = std::freopen("/dev/null", "w", stderr) != nullptr;
  (void)quiet;
  fuzz::ndjson(data, size);
  return 0;
}
