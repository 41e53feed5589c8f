// Checkpoint encodings: exact round trips, sizes on realistic blobs, clear errors on bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "record/checkpoint_codec.hpp"
#include "record/session_bench.hpp"
#include "sim/error.hpp"

namespace {

using namespace record;

TEST(CheckpointCodec, Shuffle8GroupsBytesByLaneAndInverts) {
  EXPECT_EQ(shuffle8("ABCDEFGHabcdefgh"), "AaBbCcDdEeFfGgHh");
  EXPECT_EQ(shuffle8("ABCDEFGHabcdefghXYZ"), "AaBbCcDdEeFfGgHhXYZ");  // partial word stays last
  EXPECT_EQ(unshuffle8("AaBbCcDdEeFfGgHhXYZ"), "ABCDEFGHabcdefghXYZ");
  for (size_t n = 0; n < 70; ++n) {
    std::string s(n, '\0');
    for (size_t i = 0; i < n; ++i) s[i] = static_cast<char>(i * 37 + 11);
    EXPECT_EQ(unshuffle8(shuffle8(s)), s) << n;
  }
}

TEST(CheckpointCodec, EveryEncodingRoundTripsExactly) {
  const std::string base = synthetic_state_blob(800, 3300, 1000);
  const std::string next = synthetic_state_blob(800, 3300, 2000);
  ASSERT_EQ(base.size(), next.size());
  ASSERT_NE(base, next);
  for (std::string_view enc : {kEncRaw, kEncZlib, kEncShuffleZlib, kEncXorShuffleZlib}) {
    const std::string stored = encode_checkpoint(enc, next, &base);
    const std::string back = decode_checkpoint(enc, stored, next.size(), &base, "f.db", "checkpoints");
    EXPECT_EQ(back, next) << enc;
  }
  // Odd lengths and the empty state.
  for (const std::string& s : {std::string(), std::string("x"), next.substr(0, 12345)}) {
    for (std::string_view enc : {kEncRaw, kEncZlib, kEncShuffleZlib})
      EXPECT_EQ(decode_checkpoint(enc, encode_checkpoint(enc, s), s.size(), nullptr, "f.db", "c"), s) << enc;
    EXPECT_EQ(decode_checkpoint(kEncXorShuffleZlib, encode_checkpoint(kEncXorShuffleZlib, s, &s), s.size(), &s, "f", "c"), s);
  }
}

TEST(CheckpointCodec, SizesOnRealisticBlobs) {
  // A state-like blob: 800 particles moving smoothly, 3300 links and 760 quads fixed (~204 KB).
  const std::string key = synthetic_state_blob(800, 3300, 1000);
  const std::string one_s = synthetic_state_blob(800, 3300, 2000);
  const std::string same = key;
  const size_t raw = key.size();
  EXPECT_EQ(raw, 204000u);
  const size_t z = encode_checkpoint(kEncZlib, one_s).size();
  const size_t sz = encode_checkpoint(kEncShuffleZlib, one_s).size();
  const size_t dz = encode_checkpoint(kEncXorShuffleZlib, one_s, &key).size();
  const size_t unchanged = encode_checkpoint(kEncXorShuffleZlib, same, &key).size();
  std::printf("state-like %zu B: zlib %zu, shuffle8+zlib %zu, xor+shuffle8+zlib (1 s later) %zu, unchanged %zu\n", raw,
              z, sz, dz, unchanged);
  EXPECT_LT(sz, raw * 40 / 100);  // keyframe: topology compresses, moving doubles barely do
  EXPECT_LT(sz, z);               // shuffling helps on 8-byte words
  EXPECT_LT(dz, raw * 30 / 100);  // delta: only what moved costs
  EXPECT_LT(dz, sz);
  EXPECT_LT(unchanged, raw / 200);  // nothing changed: almost nothing stored

  // Worst case: 150 KB of doubles that all change smoothly between checkpoints.
  const std::string a = synthetic_smooth_doubles(19200, 1000), b = synthetic_smooth_doubles(19200, 2000);
  const size_t wz = encode_checkpoint(kEncZlib, b).size();
  const size_t ws = encode_checkpoint(kEncShuffleZlib, b).size();
  const size_t wd = encode_checkpoint(kEncXorShuffleZlib, b, &a).size();
  std::printf("all-dynamic %zu B: zlib %zu, shuffle8+zlib %zu, xor+shuffle8+zlib %zu\n", b.size(), wz, ws, wd);
  EXPECT_LT(ws, b.size() * 80 / 100);
  EXPECT_LT(ws, wz);
}

TEST(CheckpointCodec, BadInputIsAnInputErrorNamingTheField) {
  const std::string s = synthetic_state_blob(100, 300, 5);
  std::string z = encode_checkpoint(kEncShuffleZlib, s);
  auto expect_error = [](auto&& f, const std::string& what) {
    try {
      f();
      ADD_FAILURE() << "no error, expected: " << what;
    } catch (const sim::InputError& e) {
      EXPECT_EQ(e.file(), "s.db");
      EXPECT_EQ(e.field(), "checkpoints (step 7)");
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  const std::string field = "checkpoints (step 7)";
  std::string bad = z;
  bad[bad.size() / 2] = static_cast<char>(bad[bad.size() / 2] ^ 0x55);
  expect_error([&] { decode_checkpoint(kEncShuffleZlib, bad, s.size(), nullptr, "s.db", field); }, "zlib");
  expect_error([&] { decode_checkpoint(kEncShuffleZlib, z.substr(0, z.size() - 9), s.size(), nullptr, "s.db", field); },
               "zlib");
  expect_error([&] { decode_checkpoint(kEncShuffleZlib, z, s.size() + 1, nullptr, "s.db", field); }, "recorded size");
  expect_error([&] { decode_checkpoint(kEncShuffleZlib, z, s.size() - 1, nullptr, "s.db", field); }, "more than");
  expect_error([&] { decode_checkpoint(kEncRaw, s, s.size() + 3, nullptr, "s.db", field); }, "recorded size");
  expect_error([&] { decode_checkpoint("lz4", s, s.size(), nullptr, "s.db", field); }, "unknown checkpoint encoding 'lz4'");
  const std::string d = encode_checkpoint(kEncXorShuffleZlib, s, &s);
  expect_error([&] { decode_checkpoint(kEncXorShuffleZlib, d, s.size(), nullptr, "s.db", field); }, "without a base");
  const std::string shorter = s.substr(1);
  expect_error([&] { decode_checkpoint(kEncXorShuffleZlib, d, s.size(), &shorter, "s.db", field); }, "base checkpoint");
  expect_error([&] { decode_checkpoint(kEncZlib, z, uint64_t{1} << 40, nullptr, "s.db", field); }, "implausibly large");
  EXPECT_THROW(encode_checkpoint("nope", s), std::invalid_argument);
  EXPECT_THROW(encode_checkpoint(kEncXorShuffleZlib, s, &shorter), std::invalid_argument);
}

}  // namespace
