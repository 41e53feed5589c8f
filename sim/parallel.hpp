// Deterministic two-part fork/join for the per-limb work of a step (sim/integrator_implicit.cpp,
// sim/bending.cpp). Work is split into two fixed parts (part 0 and part 1, a function of the state
// only, never of the thread count); run(f) calls f(0) and f(1) and returns when both are done:
//  - 1 thread: f(0) then f(1) on the caller;
//  - 2 threads: f(0) on the caller and f(1) on one persistent worker thread, concurrently (or on
//    the caller after f(0) when the worker has not claimed it by then: a loaded machine).
// Each part writes only its own data (disjoint particle ranges, its own rows and partial sums), so
// both give the same bits; whatever touches both parts runs on the caller between two run()s.
//
// The hand-off is a generation counter per direction. The waiting side spins briefly (a run() is a
// few microseconds apart from the next within a step), yields a few times and then blocks in
// std::atomic::wait (a futex),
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

struct State;

class Parallel {
 public:
  explicit Parallel(int threads) : threads_(threads >= 2 ? 2 : 1) {
    if (threads_ == 2) worker_ = std::thread([this] { loop(); });
  }
  ~Parallel() {
    if (threads_ == 2) {
      stop_ = true;
      signal(go_, go_sleeping_, go_.load(std::memory_order_relaxed) + 1);
      worker_.join();
    }
  }
  Parallel(const Parallel&) = delete;
  Parallel& operator=(const Parallel&) = delete;

  int threads() const { return threads_; }
  // Parts the worker ran so far (the others ran on the caller); tests check that it works.
  uint64_t worker_runs() const { return worker_runs_.load(std::memory_order_relaxed); }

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
    // Part 1 goes to whoever claims it first: the worker, or the caller when the worker has not
    // started it yet (descheduled on a loaded machine). Either thread runs the same code on the
    // same data: the same bits.
    uint32_t expected = gen - 1;
    if (claimed_.compare_exchange_strong(expected, gen, std::memory_order_acq_rel)) {
      f(1);
      return;
    }
    await(done_, done_sleeping_, gen);
  }

 private:
  static void pause() {
#if defined(__SSE2__)
    _mm_pause();
#endif
  }
  static void signal(std::atomic<uint32_t>& a, std::atomic<uint32_t>& sleeping, uint32_t value) {
    a.store(value, std::memory_order_seq_cst);
    if (sleeping.load(std::memory_order_seq_cst)) a.notify_one();
  }
  // Returns the value of `a` once it differs from `old` (spinning kSpin rounds, yielding kYield
  // times, then blocking in std::atomic::wait).
  static uint32_t await_change(std::atomic<uint32_t>& a, std::atomic<uint32_t>& sleeping, uint32_t old) {
    for (int i = 0; i < kSpin; ++i) {
      const uint32_t v = a.load(std::memory_order_acquire);
      if (v != old) return v;
      pause();
    }
    // Then give the core away a few times (an oversubscribed machine: the other side may be
    // waiting for this very core), then sleep.
    for (int i = 0; i < kYield; ++i) {
      const uint32_t v = a.load(std::memory_order_acquire);
      if (v != old) return v;
      std::this_thread::yield();
    }
    for (;;) {
      sleeping.store(1, std::memory_order_seq_cst);
      const uint32_t v = a.load(std::memory_order_seq_cst);
      if (v != old) {
        sleeping.store(0, std::memory_order_relaxed);
        return v;
      }
      a.wait(old, std::memory_order_acquire);
      sleeping.store(0, std::memory_order_relaxed);
    }
  }
  // Returns once a == value (the caller waits for the worker's part 1 of generation `value`).
  static void await(std::atomic<uint32_t>& a, std::atomic<uint32_t>& sleeping, uint32_t value) {
    uint32_t v = a.load(std::memory_order_acquire);
    while (v != value) v = await_change(a, sleeping, v);
  }
  void loop() {
    uint32_t seen = 0;
    for (;;) {
      seen = await_change(go_, go_sleeping_, seen);
      if (stop_) return;
      uint32_t expected = seen - 1;
      if (!claimed_.compare_exchange_strong(expected, seen, std::memory_order_acq_rel)) continue;  // the caller took it
      call_(ctx_, 1);
      worker_runs_.store(worker_runs_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      signal(done_, done_sleeping_, seen);
    }
  }

  // Spin rounds before blocking: 1000 pauses are ~5-40 us (the pause instruction takes 10-140
  // cycles by CPU), longer than a serial gap inside a step, about the gap between two steps'
  // integrator calls; a worker idle for longer sleeps instead of holding a core.
  static constexpr int kSpin = 1000;
  static constexpr int kYield = 20;
  const int threads_;
  std::vector<Stencil> stencil_scratch_;
  std::thread worker_;
  // Written by the caller before go_ is published (release by the seq_cst store), read by the
  // worker after it sees go_.
  void* ctx_ = nullptr;
  void (*call_)(void*, int) = nullptr;
  bool stop_ = false;
  std::atomic<uint64_t> worker_runs_{0};
  alignas(64) std::atomic<uint32_t> go_{0};
  std::atomic<uint32_t> go_sleeping_{0};
  alignas(64) std::atomic<uint32_t> claimed_{0};  // the last generation whose part 1 was claimed
  alignas(64) std::atomic<uint32_t> done_{0};
  std::atomic<uint32_t> done_sleeping_{0};
};

// The thread count of a step: STAPLESIM_THREADS=1|2 in the environment wins; else `requested`
// (1 or 2); else (0, auto) 2 when the machine has >= 2 hardware threads and the work has two parts
// big enough to pay (particles >= kParallelMinParticles), otherwise 1.
// Measured (default scene resized, steady state, best of 5 x 200 steps, 2-vCPU AMD EPYC, nearly
// idle, bending wired through World): 2 x 8 x 8 = 128 particles 58 us both; 2 x 11 x 10 = 220
// particles 105 vs 98-116 us (even); 2 x 15 x 15 = 450 particles 230-238 vs 169-228 us; 2 x 20 x 20
// = 800 particles 451-460 vs 269-277 us (1 vs 2 threads).
constexpr size_t kParallelMinParticles = 400;
int resolve_threads(int requested, bool two_parts, size_t particles);

// The two parts' boundary (implicit Euler and XPBD): the first particle of the second limb, the
// lowest particle of the quads a limb >= 1 built (not the join's seam quads, which span both
// limbs); n with one limb. A function of the state only.
uint32_t limb_split(const State& s);

}  // namespace sim
