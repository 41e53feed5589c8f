// Every checked-in fuzz corpus file (tests/fuzz/corpus/<target>/) and every crasher the fuzzers
// found (tests/fuzz/crashers/<target>/, kept as regression inputs) goes through its target's code
// in the ordinary (and the sanitizer) test build: none may crash or throw anything but InputError.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/fuzz/fuzz_entries.hpp"

namespace {

namespace fs = std::filesystem;

void replay_dir(const std::string& target, void (*fn)(const uint8_t*, size_t), int* count) {
  for (const char* kind : {"corpus", "crashers"}) {
    const fs::path dir = fs::path(STAPLESIM_SOURCE_DIR) / "tests/fuzz" / kind / target;
    if (!fs::exists(dir)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      std::ifstream in(f, std::ios::binary);
      std::stringstream ss;
      ss << in.rdbuf();
      const std::string b = ss.str();
      SCOPED_TRACE(f.string());
      EXPECT_NO_THROW(fn(reinterpret_cast<const uint8_t*>(b.data()), b.size()));
      ++*count;
    }
  }
}

TEST(FuzzCorpus, EveryCorpusFileAndCrasherIsHandled) {
  int n = 0;
  replay_dir("scene", fuzz::scene, &n);
  replay_dir("trajectory", fuzz::trajectory, &n);
  replay_dir("ndjson", fuzz::ndjson, &n);
  replay_dir("mesh", fuzz::mesh, &n);
  replay_dir("session", fuzz::session, &n);
  EXPECT_GE(n, 15) << "the checked-in corpus went missing";
}

}  // namespace
