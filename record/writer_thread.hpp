// record::WriterThread: runs a SessionWriter on a thread of its own, so that SQLite (inserts,
// commits, checkpoint encoding, meta updates) stays off the simulation thread.
//
// The producer (the simulation thread) fills a StepBatch with plain copies of what the steps
// produced and hands it over with push(): one lock and one wake-up per batch (by default a commit
// batch of 100 steps, or a checkpoint). The queue is bounded by a number of steps (a few simulated
// seconds): when the writer falls that far behind, push() blocks until it catches up and counts a
// stall. The writer thread replays each batch step by step through the SessionWriter in the order
// a synchronous recorder would use (rows, hash, checkpoint, end_step), so the file is the same,
// and commits when it has caught up with the queue (so a transaction holds at most the steps that
// piled up, normally one batch; the SessionWriter's own batch_steps commits still apply).
//
// Errors on the writer thread (disk full, I/O, a constraint) stop it: the open transaction is
// rolled back (committed batches stay, meta.status stays 'recording'), later batches are dropped,
// and the exception (type and message) is rethrown on the producer by the next push(), check() or
// drain(). One producer thread.
#pragma once
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "record/session_writer.hpp"
#include "sim/event.hpp"
#include "sim/input.hpp"

namespace record {

// What consecutive steps produced, as plain copies (no reference into the world).
struct StepBatch {
  struct Sample {
    int64_t step;
    int32_t seq;
    int32_t tool;  // index into WriterThread's tool names
    sim::QuantizedSample q;
  };
  struct Rejected {
    int64_t step;
    int32_t seq;
    std::string tool, raw, reason;
  };
  struct Event {
    sim::Event e;
    int32_t seq;
  };
  int64_t first_step = 0;
  std::vector<uint64_t> hashes;  // hashes[i]: the state after step first_step + i; one per step
  std::vector<Sample> samples;   // in (step, seq) order
  std::vector<Rejected> rejected;
  std::vector<Event> events;
  // A serialised state to store as checkpoint `checkpoint_step` (State::step of that state): written
  // before the end of step checkpoint_step - 1 when that is the batch's last step (as on_step does),
  // else after the batch's steps (a final checkpoint; the batch may then have no steps at all).
  std::optional<std::string> checkpoint;
  int64_t checkpoint_step = 0;

  int64_t steps() const { return static_cast<int64_t>(hashes.size()); }
  void clear();  // keeps the capacity
};

struct WriterThreadStats {
  int64_t batches = 0;
  int64_t stalls = 0;           // push() calls that waited for room in the queue
  double stall_seconds = 0;     // total wait
  int64_t max_queued_steps = 0; // deepest the queue got
  double writer_cpu_seconds = 0;  // CPU time of the writer thread (CLOCK_THREAD_CPUTIME_ID), when joined
};

class WriterThread {
 public:
  // Takes over `writer`; tool_names maps StepBatch::Sample::tool to the scene's names.
  // max_queued_steps: steps in the queue beyond which push() waits (>= 1).
  WriterThread(SessionWriter writer, std::vector<std::string> tool_names, int64_t max_queued_steps);
  // Drains and joins (errors are swallowed here: call drain() to see them). What was handed over
  // is committed; meta.status stays 'recording'.
  ~WriterThread();
  WriterThread(const WriterThread&) = delete;
  WriterThread& operator=(const WriterThread&) = delete;

  // An empty batch to fill (recycled: its vectors keep their capacity).
  std::unique_ptr<StepBatch> take_batch();
  // Queues `b`; blocks while the queue holds more than max_queued_steps. Throws the writer thread's
  // error, if it has failed.
  void push(std::unique_ptr<StepBatch> b);
  // Throws the writer thread's error, if any (cheap: an atomic load).
  void check();
  // Waits until every queued batch is written, stops the thread and gives the writer back (on the
  // calling thread, e.g. for finish()). Throws the writer thread's error, if any.
  SessionWriter& drain();

  WriterThreadStats stats() const;

 private:
  void run();
  [[noreturn]] void rethrow_locked();

  SessionWriter writer_;
  std::vector<std::string> tools_;
  int64_t max_steps_;
  mutable std::mutex mu_;
  std::condition_variable work_cv_, room_cv_;
  std::deque<std::unique_ptr<StepBatch>> queue_;
  std::vector<std::unique_ptr<StepBatch>> free_;
  int64_t queued_steps_ = 0;
  bool stop_ = false;
  bool busy_ = false;
  std::exception_ptr error_;
  std::atomic<bool> failed_{false};
  WriterThreadStats stats_;
  std::thread thread_;
};

}  // namespace record
