// libFuzzer target (tests/fuzz/fuzz_entries.hpp: fuzz::scene).
#include "tests/fuzz/fuzz_entries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::scene(data, size);
  return 0;
}
