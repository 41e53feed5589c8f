// 64-bit digest of the canonical state (DESIGN.md section 3, rule 6). Fixed algorithm, fixed byte
// order: values are hashed by their bit patterns, so +0.0 and -0.0 differ and a one-ulp change of
// any hashed double changes the digest.
#pragma once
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

// Four Hashers fed round-robin, so the four mixing chains run in parallel in the CPU (the single
// chain is latency-bound at ~5 ns a word); the digest combines the lanes and the word count. Used
// for the per-step state hash.
class LaneHasher {
 public:
  void u64(uint64_t v) { lane_[n_++ & 3].u64(v); }
  void f64(double d) {
    uint64_t v;
    std::memcpy(&v, &d, 8);
    u64(v);
  }
  uint64_t digest() const {
    Hasher h(n_);
    for (const Hasher& l : lane_) h.u64(l.digest());
    return h.digest();
  }

 private:
  Hasher lane_[4] = {Hasher(0x9E3779B97F4A7C15ull), Hasher(0xC2B2AE3D27D4EB4Full), Hasher(0x165667B19E3779F9ull),
                     Hasher(0xD6E8FEB86659FD93ull)};
  uint64_t n_ = 0;
};

inline uint64_t hash_bytes(std::string_view s) {
  Hasher h;
  h.bytes(s);
  return h.digest();
}

}  // namespace sim
