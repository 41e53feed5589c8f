// libFuzzer target (tests/fuzz/fuzz_entries.hpp: fuzz::ndjson).
#include "tests/fuzz/fuzz_entries.hpp"

// The stream reports every malformed line on stderr: scripts/ci_stages/30-fuzz.sh runs this target
// with -close_fd_mask=2, which sends the target's stderr to /dev/null and keeps libFuzzer's own
// output (its final stats) on a duplicate of it.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::ndjson(data, size);
  return 0;
}
