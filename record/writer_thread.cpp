#include "record/writer_thread.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace record {

void StepBatch::clear() {
  first_step = 0;
  hashes.clear();
  samples.clear();
  rejected.clear();
  events.clear();
  checkpoint.reset();
  checkpoint_step = 0;
}

WriterThread::WriterThread(SessionWriter writer, std::vector<std::string> tool_names, int64_t max_queued_steps)
    : writer_(std::move(writer)), tools_(std::move(tool_names)), max_steps_(std::max<int64_t>(1, max_queued_steps)) {
  thread_ = std::thread([this] { run(); });
}

WriterThread::~WriterThread() {
  if (thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    work_cv_.notify_all();
    thread_.join();
  }
}

std::unique_ptr<StepBatch> WriterThread::take_batch() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (!free_.empty()) {
      std::unique_ptr<StepBatch> b = std::move(free_.back());
      free_.pop_back();
      return b;
    }
  }
  return std::make_unique<StepBatch>();
}

void WriterThread::rethrow_locked() { std::rethrow_exception(error_); }

void WriterThread::check() {
  if (failed_.load(std::memory_order_acquire)) {
    std::lock_guard<std::mutex> lk(mu_);
    rethrow_locked();
  }
}

void WriterThread::push(std::unique_ptr<StepBatch> b) {
  const int64_t n = std::max<int64_t>(1, b->steps());
  std::unique_lock<std::mutex> lk(mu_);
  if (error_) rethrow_locked();
  if (stop_) throw std::logic_error(writer_.path() + ": batch pushed after the writer thread was drained");
  if (queued_steps_ > 0 && queued_steps_ + n > max_steps_) {
    ++stats_.stalls;
    const auto t0 = std::chrono::steady_clock::now();
    room_cv_.wait(lk, [&] { return error_ || queued_steps_ == 0 || queued_steps_ + n <= max_steps_; });
    stats_.stall_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (error_) rethrow_locked();
  }
  queued_steps_ += n;
  stats_.max_queued_steps = std::max(stats_.max_queued_steps, queued_steps_);
  queue_.push_back(std::move(b));
  lk.unlock();
  work_cv_.notify_one();
}

SessionWriter& WriterThread::drain() {
  if (thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    work_cv_.notify_all();
    thread_.join();
  }
  std::lock_guard<std::mutex> lk(mu_);
  if (error_) rethrow_locked();
  return writer_;
}

WriterThreadStats WriterThread::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  return stats_;
}

void WriterThread::run() {
#ifdef SCHED_BATCH
  // A batch handed over wakes this thread; as SCHED_BATCH it does not preempt the simulation thread
  // on wake-up (it still gets its fair share of CPU time). Best effort: ignored where refused.
  {
    sched_param sp{};
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_BATCH, &sp);
  }
#endif
  // The batch's steps in the order a synchronous recorder writes them (session_writer.hpp).
  auto write = [this](const StepBatch& b) {
    size_t si = 0, ri = 0, ei = 0;
    const int64_t n = b.steps();
    for (int64_t i = 0; i < n; ++i) {
      const int64_t step = b.first_step + i;
      // Rows in arrival order: samples and rejected samples share seq.
      while (si < b.samples.size() && b.samples[si].step == step) {
        const StepBatch::Sample& s = b.samples[si++];
        writer_.add_sample(step, s.seq, tools_.at(static_cast<size_t>(s.tool)), s.q);
      }
      while (ri < b.rejected.size() && b.rejected[ri].step == step) {
        const StepBatch::Rejected& r = b.rejected[ri++];
        writer_.add_rejected(step, r.seq, r.tool, r.raw, r.reason);
      }
      while (ei < b.events.size() && b.events[ei].e.step == step) {
        writer_.add_event(b.events[ei].e, b.events[ei].seq);
        ++ei;
      }
      writer_.add_hash(step, b.hashes[static_cast<size_t>(i)]);
      if (i + 1 == n && b.checkpoint && b.checkpoint_step == step + 1) writer_.add_checkpoint(step + 1, *b.checkpoint);
      writer_.end_step(step);
    }
    if (b.checkpoint && (n == 0 || b.checkpoint_step != b.first_step + n))
      writer_.add_checkpoint(b.checkpoint_step, *b.checkpoint);
    if (si != b.samples.size() || ri != b.rejected.size() || ei != b.events.size())
      throw std::logic_error(writer_.path() + ": a batch holds rows outside its steps " + std::to_string(b.first_step) +
                             " .. " + std::to_string(b.first_step + n - 1));
  };
  for (;;) {
    std::unique_ptr<StepBatch> b;
    {
      std::unique_lock<std::mutex> lk(mu_);
      work_cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stop_ and drained
      b = std::move(queue_.front());
      queue_.pop_front();
    }
    if (!failed_.load(std::memory_order_relaxed)) {
      try {
        write(*b);
        // Caught up: commit the batch now rather than when batch_steps more steps have ended, so
        // what the simulation handed over is on disk at once (a batch is at most batch_steps).
        bool idle;
        {
          std::lock_guard<std::mutex> lk(mu_);
          idle = queue_.empty();
        }
        if (idle) writer_.commit();
      } catch (...) {
        writer_.abandon();  // committed batches stay; nothing more is written
        std::lock_guard<std::mutex> lk(mu_);
        error_ = std::current_exception();
        failed_.store(true, std::memory_order_release);
      }
    }
    {
      std::lock_guard<std::mutex> lk(mu_);
      queued_steps_ -= std::max<int64_t>(1, b->steps());
      ++stats_.batches;
      b->clear();
      free_.push_back(std::move(b));
    }
    room_cv_.notify_all();
  }
  // Commit what the last batches added (a batch's end_step commits only every batch_steps).
  if (!failed_.load(std::memory_order_relaxed)) {
    try {
      if (!writer_.finished()) writer_.commit();
    } catch (...) {
      writer_.abandon();
      std::lock_guard<std::mutex> lk(mu_);
      error_ = std::current_exception();
      failed_.store(true, std::memory_order_release);
    }
  }
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  std::lock_guard<std::mutex> lk(mu_);
  stats_.writer_cpu_seconds = static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace record
