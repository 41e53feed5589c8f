// Deterministic two-part fork/join for the per-limb work of a step (sim/integrator_implicit.cpp,
// sim/bending.cpp). Work is split into two fixed parts (part 0 and part 1, a function of the state
// only, never of the thread count); run(f) calls f(0) and f(1) and returns when both are done:
//  - 1 thread: f(0) then f(1) on the caller;
//  - 2 threads: f(0) on the caller and f(1) on one persistent worker thread, concurrently.
// Each part writes only its own data (disjoint particle ranges, its own rows and partial sums), so
// both give the same bits; whatever touches both parts runs on the caller between two run()s.
//
// The hand-off is a generation counter per direction. The waiting side spins briefly (a run() is a
// few microseconds apart from the next within a step) and then blocks in std::atomic::wait (a futex),
// so an oversubscribed machine (CI: two test processes on two cores) does not lose a core to
// spinning. The notifier only makes the wake-up call when the other side announced that it sleeps.
// No std::async, no per-step thread creation; the worker lives as long as its Parallel.
#pragma once
#include <atomic>
#include <cstdint>
#include <thread>
#include <type_traits>
#include <vector>

#include "sim/force_terms.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace sim {

class Parallel {
 public:
  explicit Parallel(int threads) : threads_(threads >= 2 ? 2 : 1) {
    if (threads_ == 2) worker_ = std::thread([this] { loop(); });
  }
  ~Parallel() {
    if (threads_ == 2) {
      stop_ = true;
      signal(go_, go_sleeping_);
      worker_.join();
    }
  }
  Parallel(const Parallel&) = delete;
  Parallel& operator=(const Parallel&) = delete;

  int threads() const { return threads_; }

  // Scratch for the second half of bending_terms' stencils (sim/bending.cpp), rewritten every step.
  std::vector<Stencil>& stencil_scratch() { return stencil_scratch_; }

  // f(0) and f(1); see the file comment.
  template <class F>
  void run(F&& f) {
    if (threads_ == 1) {
      f(0);
      f(1);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    ctx_ = const_cast<void*>(static_cast<const void*>(&f));
    call_ = [](void* c, int part) { (*static_cast<Fn*>(c))(part); };
    const uint32_t gen = go_.load(std::memory_order_relaxed) + 1;
    signal(go_, go_sleeping_, gen);
    f(0);
    await(done_, done_sleeping_, gen);
  }

 private:
  static void pause() {
#if defined(__SSE2__)
    _mm_pause();
#endif
  }
  // Publishes `value` (default: current + 1) and wakes the other side if it sleeps.
  static void signal(std::atomic<uint32_t>& a, std::atomic<uint32_t>& sleeping, uint32_t value = 0) {
    a.store(value ? value : a.load(std::memory_order_relaxed) + 1, std::memory_order_seq_cst);
    if (sleeping.load(std::memory_order_seq_cst)) a.notify_one();
  }
  // Returns once a == value (spinning kSpin rounds, then blocking).
  static void await(std::atomic<uint32_t>& a, std::atomic<uint32_t>& sleeping, uint32_t value) {
    for (int i = 0; i < kSpin; ++i) {
      if (a.load(std::memory_order_acquire) == value) return;
      pause();
    }
    for (;;) {
      const uint32_t seen = a.load(std::memory_order_acquire);
      if (seen == value) return;
      sleeping.store(1, std::memory_order_seq_cst);
      if (a.load(std::memory_order_seq_cst) == seen) a.wait(seen, std::memory_order_acquire);
      sleeping.store(0, std::memory_order_relaxed);
    }
  }
  void loop() {
    uint32_t gen = 0;
    for (;;) {
      ++gen;
      await(go_, go_sleeping_, gen);
      if (stop_) return;
      call_(ctx_, 1);
      signal(done_, done_sleeping_, gen);
    }
  }

  // Spin rounds before blocking: 1000 pauses are ~5-40 us (the pause instruction takes 10-140
  // cycles by CPU), longer than a serial gap inside a step, about the gap between two steps'
  // integrator calls; a worker idle for longer sleeps instead of holding a core.
  static constexpr int kSpin = 1000;
  const int threads_;
  std::vector<Stencil> stencil_scratch_;
  std::thread worker_;
  // Written by the caller before go_ is published (release by the seq_cst store), read by the
  // worker after it sees go_.
  void* ctx_ = nullptr;
  void (*call_)(void*, int) = nullptr;
  bool stop_ = false;
  alignas(64) std::atomic<uint32_t> go_{0};
  std::atomic<uint32_t> go_sleeping_{0};
  alignas(64) std::atomic<uint32_t> done_{0};
  std::atomic<uint32_t> done_sleeping_{0};
};

// The thread count of a step: STAPLESIM_THREADS=1|2 in the environment wins; else `requested`
// (1 or 2); else (0, auto) 2 when the machine has >= 2 hardware threads and the work has two parts
// big enough to pay (particles >= kParallelMinParticles), otherwise 1.
constexpr size_t kParallelMinParticles = 400;
int resolve_threads(int requested, bool two_parts, size_t particles);

}  // namespace sim
