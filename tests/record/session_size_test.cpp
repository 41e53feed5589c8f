// Size of a simulated minute of session (target: <= 10 MB per simulated minute): 60 000 steps, two
// tools sampled at 1 kHz, a hash every step, a ~204 KB state-like checkpoint every second.
#include <gtest/gtest.h>

#include <cstdio>

#include "record/session_bench.hpp"

namespace {

TEST(SessionSize, MinuteOfTwoToolsIsUnderTenMegabytes) {
  record::SizeBenchParams p;
  p.path = testing::TempDir() + "size_minute.db";
  const record::SizeBenchResult r = record::bench_session_size(p);
  std::printf("file %llu bytes, %.2f MB/min, %.1f us/step, checkpoints %llu -> %llu bytes\n",
              (unsigned long long)r.file_bytes, r.bytes_per_simulated_minute / 1e6, r.microseconds_per_step,
              (unsigned long long)r.checkpoint_raw_bytes, (unsigned long long)r.checkpoint_stored_bytes);
  std::printf("write %.3f s: checkpoints %.3f s, finish (VACUUM) %.3f s, the rest %.2f us/step\n", r.write_seconds,
              r.checkpoint_seconds, r.finish_seconds,
              (r.write_seconds - r.checkpoint_seconds - r.finish_seconds) * 1e6 / static_cast<double>(p.steps));
  for (auto& [name, bytes] : r.bytes_per_table) std::printf("  %-40s %10llu\n", name.c_str(), (unsigned long long)bytes);
  EXPECT_EQ(r.counts.samples, 120000);
  EXPECT_EQ(r.counts.hashes, 60000);
  EXPECT_EQ(r.counts.checkpoints, 60);
  // Target: 10 MB (decimal) per simulated minute. Measured 9 994 240 bytes (page-quantised; stable
  // under changes of the synthetic data); a format change that adds bytes per row or per step
  // shows up here.
  EXPECT_LE(r.bytes_per_simulated_minute, 10.0e6);
  EXPECT_EQ(r.checkpoint_raw_bytes, 60u * 204000u);
  EXPECT_LT(r.checkpoint_stored_bytes, r.checkpoint_raw_bytes * 30 / 100);
  std::remove(p.path.c_str());
}

}  // namespace
