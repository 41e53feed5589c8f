// 64-bit digest of the canonical state (DESIGN.md section 3, rule 6). Fixed algorithm, fixed byte
// order: values are hashed by their bit patterns, so +0.0 and -0.0 differ and a one-ulp change of
// any hashed double changes the digest.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

namespace sim {

class Hasher {
 public:
  explicit Hasher(uint64_t seed = 0x9E3779B97F4A7C15ull) : h_(seed) {}
  void u64(uint64_t v) {
    // One round of a multiply-xorshift mixer per word (splitmix64 finaliser on h ^ v).
    uint64_t z = h_ ^ (v + 0x9E3779B97F4A7C15ull + (h_ << 6) + (h_ >> 2));
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    h_ = z ^ (z >> 31);
  }
  void i64(int64_t v) { u64(static_cast<uint64_t>(v)); }
  void f64(double d) {
    uint64_t v;
    std::memcpy(&v, &d, 8);
    u64(v);
  }
  void f64s(std::span<const double> ds) {
    for (double d : ds) f64(d);
  }
  void bytes(std::string_view s) {
    u64(s.size());
    uint64_t w = 0;
    int n = 0;
    for (unsigned char c : s) {
      w |= static_cast<uint64_t>(c) << (8 * n);
      if (++n == 8) { u64(w); w = 0; n = 0; }
    }
    if (n) u64(w);
  }
  uint64_t digest() const { return h_; }

 private:
  uint64_t h_;
};

// The per-step state hash: eight independent lanes, word i of the stream going to lane i % 8, each
// lane updated by a = rotl((a ^ w) * M, 31). For a fixed lane value the update is a bijection of w,
// and for a fixed w a bijection of a (xor, multiplication by an odd constant and rotation are all
// invertible), so changing any single word always changes its lane's final value; the digest then
// runs the splitmix Hasher over the word count and the eight lanes. The eight chains are
// independent, so the CPU overlaps them: ~1 cycle per word (one multiply), where the Hasher chain
// (two dependent multiplies per word) costs ~12. words() feeds a contiguous array in bulk with the
// same result as feeding its words one at a time. Integer arithmetic only: identical on every
// compiler and target.
class LaneHasher {
 public:
  void u64(uint64_t v) {
    lane_[n_ & 7] = mix(lane_[n_ & 7], v);
    ++n_;
  }
  void f64(double d) {
    uint64_t v;
    std::memcpy(&v, &d, 8);
    u64(v);
  }
  // n 8-byte words from p (any alignment), read little-endian as stored (doubles by their bits).
  void words(const void* p, size_t n) {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    size_t i = 0;
    for (; i < n && (n_ & 7) != 0; ++i) u64(load(b + 8 * i));
    uint64_t a0 = lane_[0], a1 = lane_[1], a2 = lane_[2], a3 = lane_[3];
    uint64_t a4 = lane_[4], a5 = lane_[5], a6 = lane_[6], a7 = lane_[7];
    const size_t first_block = i;
    for (; i + 8 <= n; i += 8) {
      const unsigned char* q = b + 8 * i;
      a0 = mix(a0, load(q));
      a1 = mix(a1, load(q + 8));
      a2 = mix(a2, load(q + 16));
      a3 = mix(a3, load(q + 24));
      a4 = mix(a4, load(q + 32));
      a5 = mix(a5, load(q + 40));
      a6 = mix(a6, load(q + 48));
      a7 = mix(a7, load(q + 56));
    }
    lane_[0] = a0; lane_[1] = a1; lane_[2] = a2; lane_[3] = a3;
    lane_[4] = a4; lane_[5] = a5; lane_[6] = a6; lane_[7] = a7;
    n_ += i - first_block;
    for (; i < n; ++i) u64(load(b + 8 * i));
  }
  uint64_t digest() const {
    Hasher h(n_);
    for (const uint64_t l : lane_) h.u64(l);
    return h.digest();
  }

 private:
  static uint64_t load(const unsigned char* q) {
    uint64_t v;
    std::memcpy(&v, q, 8);  // little-endian targets only (x86-64, aarch64): the stored bits
    return v;
  }
  static uint64_t mix(uint64_t a, uint64_t w) {
    const uint64_t m = (a ^ w) * 0x9E3779B97F4A7C15ull;
    return (m << 31) | (m >> 33);
  }
  uint64_t lane_[8] = {0x243F6A8885A308D3ull, 0x13198A2E03707344ull, 0xA4093822299F31D0ull, 0x082EFA98EC4E6C89ull,
                       0x452821E638D01377ull, 0xBE5466CF34E90C6Cull, 0xC0AC29B7C97C50DDull, 0x3F84D5B5B5470917ull};
  uint64_t n_ = 0;
};

inline uint64_t hash_bytes(std::string_view s) {
  Hasher h;
  h.bytes(s);
  return h.digest();
}

}  // namespace sim
