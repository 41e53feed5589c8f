// Size of a simulated minute of session (target: <= 10 MB per simulated minute): 60 000 steps, three
// tools sampled at 1 kHz (the default scene's), a hash every step, a ~204 KB state-like checkpoint
// every second. Synthetic rows straight through the SessionWriter (no simulation: fast).
#include <gtest/gtest.h>

#include <string>
#include <unistd.h>

#include <cstdio>

#include "record/session_bench.hpp"

namespace {

record::SizeBenchResult minute(bool noisy) {
  record::SizeBenchParams p;
  p.path = testing::TempDir() + std::to_string(getpid()) + (noisy ? "_size_minute_noisy.db" : "_size_minute.db");
  p.noisy_samples = noisy;
  const record::SizeBenchResult r = record::bench_session_size(p);
  std::printf("%s samples: file %llu bytes, %.2f MB/min, %.1f us/step, checkpoints %llu -> %llu bytes\n",
              noisy ? "noisy" : "shipped-like", (unsigned long long)r.file_bytes, r.bytes_per_simulated_minute / 1e6,
              r.microseconds_per_step, (unsigned long long)r.checkpoint_raw_bytes,
              (unsigned long long)r.checkpoint_stored_bytes);
  for (auto& [name, bytes] : r.bytes_per_table)
    if (bytes > 4096) std::printf("  %-40s %10llu\n", name.c_str(), (unsigned long long)bytes);
  EXPECT_EQ(r.counts.samples, 180000);
  EXPECT_EQ(r.counts.hashes, 60000);
  EXPECT_EQ(r.counts.checkpoints, 60);
  EXPECT_EQ(r.checkpoint_raw_bytes, 60u * 204000u);
  std::remove(p.path.c_str());
  return r;
}

TEST(SessionSize, MinuteOfThreeToolsIsUnderTenMegabytes) {
  const record::SizeBenchResult r = minute(false);
  // Target: 10 MB (decimal) per simulated minute. Measured 9.92 MB (page-quantised): samples 6.07 MB
  // (~34 B per row), hash_runs 0.50 MB, checkpoints 3.30 MB (every synthetic particle moves, more
  // than in the default scene). A format change that adds bytes per row or per step shows up here.
  EXPECT_LE(r.bytes_per_simulated_minute, 10.0e6);
  // Samples on the end of their input window cost no bytes for the time; no applied column.
  for (auto& [name, bytes] : r.bytes_per_table)
    if (name == "samples") EXPECT_LT(bytes, 180000u * 35u);
  EXPECT_LT(r.checkpoint_stored_bytes, r.checkpoint_raw_bytes * 30 / 100);
}

// Real devices fill every quaternion component and their clock is not aligned with the steps: the
// realistic figure (reported, bounded loosely so that it is tracked, not a target).
TEST(SessionSize, MinuteOfNoisyDeviceSamples) {
  const record::SizeBenchResult r = minute(true);
  EXPECT_LE(r.bytes_per_simulated_minute, 13.0e6);
}

}  // namespace
