// record::WriterThread: batches are written in order, the queue bound holds the producer back
// (stalls, never reordering), drain() writes everything, and an error on the writer thread reaches
// the producer with its message while the committed batches stay.
#include <gtest/gtest.h>

#include <string>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>

#include "record/session_bench.hpp"
#include "record/session_reader.hpp"
#include "record/writer_thread.hpp"

namespace {

using namespace record;
namespace fs = std::filesystem;

std::string fresh(const std::string& name) {
  const std::string p = testing::TempDir() + "writer_thread_" + std::to_string(getpid()) + "_" + name + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
  return p;
}

SessionWriter make_writer(const std::string& path, int64_t batch_steps) {
  SessionMeta meta;
  meta.scene_name = "writer_thread";
  meta.scene_json = "{}";
  meta.dt = 1e-3;
  WriterOptions opt;
  opt.batch_steps = batch_steps;
  opt.vacuum_on_finish = false;
  return SessionWriter::create(path, meta, opt);
}

uint64_t hash_of(int64_t s) { return static_cast<uint64_t>(s) * 0x9E3779B97F4A7C15ull ^ 0xABCDEF; }

// Steps first .. first + n - 1, two samples each (tools 0 and 1), a checkpoint after the last one
// when `checkpoint`.
void fill(StepBatch& b, int64_t first, int64_t n, bool checkpoint = false) {
  b.first_step = first;
  for (int64_t s = first; s < first + n; ++s) {
    for (int t = 0; t < 2; ++t) b.samples.push_back({s, t, t, synthetic_sample(t, s)});
    b.hashes.push_back(hash_of(s));
  }
  if (checkpoint) {
    b.checkpoint = synthetic_state_blob(50, 150, first + n);
    b.checkpoint_step = first + n;
  }
}

TEST(WriterThread, BackpressureKeepsOrderAndDrainWritesEverything) {
  const std::string path = fresh("order");
  // A slow writer (a commit every step) and a short queue: the producer has to wait.
  WriterThread wt(make_writer(path, 1), {"forceps", "stapler"}, 20);
  const int64_t batches = 150, per = 5;
  for (int64_t i = 0; i < batches; ++i) {
    std::unique_ptr<StepBatch> b = wt.take_batch();
    fill(*b, i * per, per, i % 50 == 49);
    wt.push(std::move(b));
  }
  wt.drain().finish();
  const WriterThreadStats st = wt.stats();
  EXPECT_EQ(st.batches, batches);
  EXPECT_GT(st.stalls, 0) << "the queue bound never held the producer back";
  EXPECT_LE(st.max_queued_steps, 20);
  EXPECT_GT(st.writer_cpu_seconds, 0);

  SessionReader r(path);
  EXPECT_EQ(r.status(), "completed");
  EXPECT_EQ(r.steps_recorded(), batches * per);
  const auto h = r.hashes();
  ASSERT_EQ(static_cast<int64_t>(h.size()), batches * per);
  for (int64_t s = 0; s < batches * per; ++s) {
    ASSERT_EQ(h[static_cast<size_t>(s)].step, s);
    ASSERT_EQ(h[static_cast<size_t>(s)].hash, hash_of(s)) << s;
  }
  const auto rows = r.samples();
  ASSERT_EQ(static_cast<int64_t>(rows.size()), 2 * batches * per);
  for (size_t i = 0; i < rows.size(); ++i) {
    const int64_t s = static_cast<int64_t>(i / 2);
    const int t = static_cast<int>(i % 2);
    EXPECT_EQ(rows[i], (SampleRow{s, t, t == 0 ? "forceps" : "stapler", synthetic_sample(t, s), true})) << i;
  }
  const auto cps = r.checkpoints();
  ASSERT_EQ(cps.size(), 3u);
  EXPECT_EQ(cps[2].step, 150 * per);
  EXPECT_EQ(r.load_checkpoint(cps[1].step), synthetic_state_blob(50, 150, cps[1].step));
}

TEST(WriterThread, ErrorOnTheWriterThreadReachesTheProducerAndKeepsCommittedBatches) {
  const std::string path = fresh("error");
  WriterThread wt(make_writer(path, 10), {"forceps", "stapler"}, 1000);
  for (int64_t i = 0; i < 3; ++i) {  // steps 0 .. 29: three committed batches
    std::unique_ptr<StepBatch> b = wt.take_batch();
    fill(*b, i * 10, 10);
    wt.push(std::move(b));
  }
  {
    // A duplicate (step, seq) at step 32: the constraint fails on the writer thread.
    std::unique_ptr<StepBatch> b = wt.take_batch();
    fill(*b, 30, 5);
    b->samples.insert(b->samples.begin() + 5, b->samples[4]);
    wt.push(std::move(b));
  }
  // The error arrives asynchronously: a later push, check or drain throws it with SQLite's message.
  std::string message;
  try {
    for (int64_t i = 0; i < 1000; ++i) {
      wt.check();
      std::unique_ptr<StepBatch> b = wt.take_batch();
      fill(*b, 35 + i, 1);
      wt.push(std::move(b));
    }
    wt.drain();
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("UNIQUE constraint failed: samples.step, samples.seq"), std::string::npos) << message;
  EXPECT_THROW(wt.check(), std::runtime_error);
  EXPECT_THROW(wt.drain(), std::runtime_error);

  // The file holds exactly the committed batches and is marked as still recording.
  SessionReader r(path);
  EXPECT_EQ(r.status(), "recording");
  EXPECT_EQ(r.steps_recorded(), 30);
  EXPECT_EQ(r.counts().hashes, 30);
  EXPECT_EQ(r.counts().samples, 60);
  EXPECT_EQ(r.hash_at(29), hash_of(29));
  EXPECT_FALSE(r.hash_at(30).has_value());
}

TEST(WriterThread, DestroyedWithoutDrainCommitsWhatWasHandedOver) {
  const std::string path = fresh("dropped");
  {
    WriterThread wt(make_writer(path, 100), {"forceps", "stapler"}, 1000);
    for (int64_t i = 0; i < 7; ++i) {
      std::unique_ptr<StepBatch> b = wt.take_batch();
      fill(*b, i * 10, 10);
      wt.push(std::move(b));
    }
  }
  SessionReader r(path);
  EXPECT_EQ(r.status(), "recording");
  EXPECT_EQ(r.steps_recorded(), 70);
  EXPECT_EQ(r.counts().hashes, 70);
  EXPECT_EQ(r.counts().samples, 140);
}

}  // namespace
