// replay::verify over checkpoint segments (replay/session_replay.hpp): serial (jobs 1) and parallel
// (jobs 2, 3) verification give the same report on a clean session and on sessions changed in
// one place each: a sample, a hash, a checkpoint (also one whose change the state hash cannot
// see), a checkpoint that does not decode, the last segment cut short, no checkpoint after step 0,
// a file left 'recording'. The changed sessions are rewritten through record::SessionWriter from
// the short recorded session, so the tests depend on the session format only through the reader
// and writer interfaces.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include <sched.h>

#include "record/fingerprint.hpp"
#include "record/session_reader.hpp"
#include "record/session_writer.hpp"
#include "replay/session_replay.hpp"
#include "sim/error.hpp"
#include "sim/serialize.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"

namespace {

using rrtest::short_session;
using rrtest::full_session;
namespace fs = std::filesystem;

// What to change while copying a session.
struct Edit {
  int64_t first = 0;   // keep the steps [first, steps): first is a checkpoint (> 0: an excerpt)
  int64_t steps = -1;  // (-1: all)
  // May change the accepted sample rows of a step (they are written as left).
  std::function<void(int64_t step, std::vector<record::SampleRow>&)> samples;
  std::function<void(int64_t step, uint64_t& hash)> hash;
  std::function<void(int64_t step, sim::Events&)> events;
  // May change the serialised state of checkpoint `step`; false drops it.
  std::function<bool(int64_t step, std::string& state)> checkpoint;
  bool finish = true;  // false: leave meta.status 'recording', like a killed recorder
};

std::string out_path(const std::string& name) {
  const std::string p = testing::TempDir() + "/rr_par_" + std::to_string(getpid()) + "_" + name + ".db";
  for (const char* s : {"", "-wal", "-shm", "-journal"}) fs::remove(p + s);
  return p;
}

// Copies `src` step by step through SessionWriter, applying `edit`.
std::string rewrite(const std::string& src, const std::string& name, const Edit& edit) {
  const std::string dst = out_path(name);
  const record::SessionReader rd(src);
  const int64_t n = edit.steps >= 0 ? edit.steps : rd.steps_recorded();
  std::map<int64_t, std::string> cps;
  for (const record::CheckpointInfo& c : rd.checkpoints())
    if (c.step >= edit.first && c.step <= n) cps[c.step] = rd.load_checkpoint(c.step);
  EXPECT_TRUE(cps.count(edit.first)) << "no checkpoint at " << edit.first;
  const std::vector<record::SampleRow> samples = rd.samples(edit.first, n);
  const std::vector<record::RejectedRow> rejected = rd.rejected_samples(edit.first, n);
  const sim::Events events = rd.events(edit.first, n);
  const std::vector<record::HashRow> hashes = rd.hashes(edit.first, n);
  record::WriterOptions wo;
  wo.vacuum_on_finish = false;
  auto w = std::make_unique<record::SessionWriter>(record::SessionWriter::create(dst, rd.session_meta(), wo));
  auto put_checkpoint = [&](int64_t step) {
    auto it = cps.find(step);
    if (it == cps.end()) return;
    std::string s = it->second;
    if (!edit.checkpoint || edit.checkpoint(step, s)) w->add_checkpoint(step, s);
  };
  put_checkpoint(edit.first);
  size_t si = 0, ri = 0, ei = 0, hi = 0;
  for (int64_t k = edit.first; k < n; ++k) {
    std::vector<record::SampleRow> rows;
    for (; si < samples.size() && samples[si].step == k; ++si) rows.push_back(samples[si]);
    if (edit.samples) edit.samples(k, rows);
    for (const record::SampleRow& r : rows) w->add_sample(k, r.seq, r.tool, r.q);
    for (; ri < rejected.size() && rejected[ri].step == k; ++ri)
      w->add_rejected(k, rejected[ri].seq, rejected[ri].tool, rejected[ri].raw, rejected[ri].reason);
    sim::Events ev;
    for (; ei < events.size() && events[ei].step == k; ++ei) ev.push_back(events[ei]);
    if (edit.events) edit.events(k, ev);
    for (size_t e = 0; e < ev.size(); ++e) w->add_event(ev[e], static_cast<int32_t>(e));
    EXPECT_TRUE(hi < hashes.size() && hashes[hi].step == k) << k;
    uint64_t h = hashes[hi++].hash;
    if (edit.hash) edit.hash(k, h);
    w->add_hash(k, h);
    put_checkpoint(k + 1);
    w->end_step(k);
  }
  if (edit.finish) w->finish("completed");
  w.reset();  // without finish: commits and closes, status stays 'recording'
  return dst;
}

// One applied sample of `step` moved by 1 mm in x.
Edit move_sample(int64_t step) {
  Edit e;
  e.samples = [step](int64_t k, std::vector<record::SampleRow>& rows) {
    if (k != step) return;
    for (record::SampleRow& r : rows)
      if (r.applied) {
        r.q.pos_um[0] += 1000;
        return;
      }
    ADD_FAILURE() << "no applied sample at step " << step;
  };
  return e;
}

replay::VerifyReport verify(const std::string& db, int jobs, replay::VerifyOptions o = {}) {
  o.jobs = jobs;
  return replay::verify(db, o);
}

std::string describe(const replay::VerifyReport& r) {
  char b[256];
  std::snprintf(b, sizeof b, "ok %d, start %" PRId64 ", steps %" PRId64 ", events %" PRId64 ", first %" PRId64
                ", checkpoint %" PRId64 ", %" PRId64 " segments, %d jobs: ",
                r.ok, r.start_step, r.steps_checked, r.events_checked, r.first_divergent_step, r.compared_checkpoint,
                r.segments, r.jobs);
  std::string s = b + r.divergence + " [";
  for (const std::string& p : r.differing_parts) s += p + ";";
  return s + "]";
}

// Everything but the number of workers.
void expect_same(const replay::VerifyReport& a, const replay::VerifyReport& b) {
  EXPECT_EQ(a.ok, b.ok);
  EXPECT_EQ(a.refused, b.refused);
  EXPECT_EQ(a.start_step, b.start_step);
  EXPECT_EQ(a.steps_checked, b.steps_checked);
  EXPECT_EQ(a.events_checked, b.events_checked);
  EXPECT_EQ(a.first_divergent_step, b.first_divergent_step);
  EXPECT_EQ(a.divergence, b.divergence);
  EXPECT_EQ(a.compared_checkpoint, b.compared_checkpoint);
  EXPECT_EQ(a.differing_parts, b.differing_parts);
  EXPECT_EQ(a.segments, b.segments);
}

// Verifies with jobs 1, 2 and 3; every report equals the serial one, which is returned.
// Where a divergence is found and the workers race (a later segment can find its own first, a
// worker takes a second segment), both 2 and 3 workers run (kRacing). For a clean variant or one
// whose outcome the segment layout fixes, 3 workers (one per segment, all at once) is the
// comparison: jobs 2 adds a third replay of the same steps that proves nothing more (kOneParallel).
const std::vector<int> kRacing = {2, 3}, kOneParallel = {3};
replay::VerifyReport verify_all(const std::string& db, const std::string& what, replay::VerifyOptions o = {},
                                const std::vector<int>& parallel = kRacing) {
  const replay::VerifyReport serial = verify(db, 1, o);
  std::printf("[%s] %s\n", what.c_str(), describe(serial).c_str());
  EXPECT_EQ(serial.jobs, 1);
  for (int jobs : parallel) {
    SCOPED_TRACE(what + ", jobs " + std::to_string(jobs));
    const replay::VerifyReport par = verify(db, jobs, o);
    expect_same(serial, par);
    EXPECT_EQ(par.jobs, std::min<int64_t>(jobs, std::max<int64_t>(serial.segments, 1)));
  }
  return serial;
}

// The applied sample closest to `near` (a step whose frame holds one).
int64_t applied_step_near(const std::string& db, int64_t near) {
  const record::SessionReader rd(db);
  for (int64_t d = 0; d < 500; ++d)
    for (int64_t k : {near + d, near - d})
      for (const record::SampleRow& r : rd.samples(k, k + 1))
        if (r.applied) return k;
  ADD_FAILURE() << "no applied sample near step " << near;
  return near;
}

TEST(ParallelVerify, CleanSessionSameReportForEveryJobCount) {
  const rrtest::Recorded& s = short_session();
  ASSERT_EQ(s.steps, 3000);
  const replay::VerifyReport r = verify_all(s.db, "clean");
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.start_step, 0);
  EXPECT_EQ(r.steps_checked, 3000);
  EXPECT_EQ(r.segments, 3);  // [0, 1000), [1000, 2000), [2000, 3000), each chain-linked
  EXPECT_EQ(r.first_divergent_step, -1);
  // The copy made through the writer is the same session.
  const std::string copy = rewrite(s.db, "copy", {});
  expect_same(r, verify(copy, 2));
  // jobs 0: one worker per CPU of the affinity mask, never more than the segments.
  const replay::VerifyReport h = verify(copy, 0);
  expect_same(r, h);
  EXPECT_EQ(h.jobs, std::min<int>(3, record::usable_cpus()));
  cpu_set_t all, one;
  ASSERT_EQ(sched_getaffinity(0, sizeof all, &all), 0);
  CPU_ZERO(&one);
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &all)) {
      CPU_SET(c, &one);
      break;
    }
  ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);  // this thread only; verify runs on it
  EXPECT_EQ(record::usable_cpus(), 1);
  const replay::VerifyReport pinned = verify(copy, 0);
  ASSERT_EQ(sched_setaffinity(0, sizeof all, &all), 0);
  expect_same(r, pinned);
  EXPECT_EQ(pinned.jobs, 1);
  // --from 1.5 s: from checkpoint 1000, two segments.
  replay::VerifyOptions from;
  from.from_step = 1500;
  const replay::VerifyReport f = verify_all(s.db, "from 1500", from, kOneParallel);
  EXPECT_TRUE(f.ok);
  EXPECT_EQ(f.start_step, 1000);
  EXPECT_EQ(f.steps_checked, 2000);
  EXPECT_EQ(f.segments, 2);
  // to_step inside a segment: the last one ends there without a chain link.
  replay::VerifyOptions to;
  to.to_step = 2345;
  const replay::VerifyReport t = verify_all(s.db, "to 2345", to, kOneParallel);
  EXPECT_TRUE(t.ok);
  EXPECT_EQ(t.steps_checked, 2345);
  EXPECT_EQ(t.segments, 3);
}

// A sample changed at step k: every job count reports k, k + 1 steps checked, and the parts that
// differ at the next checkpoint. Three places: inside the middle segment, at the last step of the
// first one (the compared checkpoint is its chain link) and at the first step of the last one.
TEST(ParallelVerify, ChangedSampleReportedAtItsStep) {
  const rrtest::Recorded& s = short_session();
  for (int64_t near : {1500, 999, 2000}) {
    const int64_t k = applied_step_near(s.db, near);
    const std::string db = rewrite(s.db, "sample" + std::to_string(k), move_sample(k));
    const replay::VerifyReport r = verify_all(db, "sample at " + std::to_string(k));
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.first_divergent_step, k);
    EXPECT_EQ(r.steps_checked, k + 1);
    EXPECT_NE(r.divergence.find("state hash"), std::string::npos) << r.divergence;
    EXPECT_EQ(r.compared_checkpoint, (k / 1000 + 1) * 1000);
    // The tool pose is in the compared state only when the sample is the step before it (later
    // samples set the pose again: the states can agree again by the checkpoint).
    if (k % 1000 == 999) {
      EXPECT_EQ(r.differing_parts, std::vector<std::string>{"tools and grasps"});
    }
  }
}

// Two changed samples in different segments: the earlier one is reported, also when a worker
// finds the later one first.
TEST(ParallelVerify, EarliestOfTwoDivergencesReported) {
  const rrtest::Recorded& s = short_session();
  const int64_t a = applied_step_near(s.db, 2900), b = applied_step_near(s.db, 1800);
  Edit e = move_sample(a), eb = move_sample(b);
  e.samples = [fa = e.samples, fb = eb.samples](int64_t k, std::vector<record::SampleRow>& rows) {
    fa(k, rows);
    fb(k, rows);
  };
  const std::string db = rewrite(s.db, "two", e);
  const replay::VerifyReport r = verify_all(db, "samples at " + std::to_string(b) + " and " + std::to_string(a));
  EXPECT_EQ(r.first_divergent_step, b);
  EXPECT_EQ(r.steps_checked, b + 1);
  EXPECT_EQ(r.compared_checkpoint, 2000);
}

// A recorded hash changed: that step diverges, and the state at the next checkpoint is the recorded
// one (nothing differs).
TEST(ParallelVerify, ChangedHashReportedAtItsStep) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.hash = [](int64_t k, uint64_t& h) {
    if (k == 1234) h ^= 1;
  };
  const std::string db = rewrite(s.db, "hash", e);
  const replay::VerifyReport r = verify_all(db, "hash at 1234", {}, kOneParallel);
  EXPECT_EQ(r.first_divergent_step, 1234);
  EXPECT_EQ(r.steps_checked, 1235);
  EXPECT_EQ(r.compared_checkpoint, 2000);
  EXPECT_TRUE(r.differing_parts.empty());
}

// An excerpt of the full session around the staple fire (fire, split and join at one step):
// verified with every job count; then
// with the fire event removed, and with the split's payload changed.
TEST(ParallelVerify, EventsComparedInEverySegment) {
  const rrtest::Recorded& full = full_session();
  int64_t fire = -1;
  for (const sim::Event& ev : record::SessionReader(full.db).events())
    if (ev.kind() == "fire") fire = ev.step;
  if (fire < 0) GTEST_SKIP() << "no fire event in the recorded session";
  Edit e;
  e.first = (fire / 1000 - 1) * 1000;
  e.steps = fire + 1500;
  const std::string db = rewrite(full.db, "fire", e);
  const replay::VerifyReport r = verify_all(db, "excerpt with the fire at " + std::to_string(fire));
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.start_step, e.first);
  EXPECT_EQ(r.steps_checked, e.steps - e.first);
  EXPECT_GE(r.events_checked, 3);
  EXPECT_EQ(r.segments, 4);  // three whole seconds and half of one

  Edit drop = e;
  drop.events = [fire](int64_t step, sim::Events& ev) {
    if (step != fire) return;
    std::erase_if(ev, [](const sim::Event& x) { return x.kind() == "fire"; });
  };
  const replay::VerifyReport d = verify_all(rewrite(full.db, "fire_dropped", drop), "fire event removed");
  EXPECT_EQ(d.first_divergent_step, fire);
  EXPECT_NE(d.divergence.find("events: recorded"), std::string::npos) << d.divergence;
  EXPECT_EQ(d.steps_checked, fire - e.first + 1);

  Edit change = e;
  change.events = [fire](int64_t step, sim::Events& ev) {
    if (step != fire) return;
    for (sim::Event& x : ev)
      if (auto* sp = std::get_if<sim::SplitEvent>(&x.data)) sp->cut.layers_cut += 1;
  };
  const replay::VerifyReport c = verify_all(rewrite(full.db, "split_changed", change), "split payload changed");
  EXPECT_EQ(c.first_divergent_step, fire);
  EXPECT_NE(c.divergence.find("first difference: recorded 'split"), std::string::npos) << c.divergence;
}

// Checkpoint 2000 changed (one velocity component one ulp off): every hash still matches, the chain
// link at the end of segment [1000, 2000) finds it. In parallel, segment [2000, 3000) starts from
// the changed state and diverges at once; the earlier segment's report wins.
TEST(ParallelVerify, ChangedCheckpointReportedAtTheChainLink) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.checkpoint = [](int64_t step, std::string& bytes) {
    if (step != 2000) return true;
    sim::State st = sim::deserialize_state(bytes);
    EXPECT_FALSE(st.v.empty());
    st.v[st.v.size() / 2].x = std::nextafter(st.v[st.v.size() / 2].x, 1e300);
    bytes = sim::serialize_state(st);
    return true;
  };
  const std::string db = rewrite(s.db, "checkpoint", e);
  const replay::VerifyReport r = verify_all(db, "checkpoint 2000 changed");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_divergent_step, 1999);
  EXPECT_EQ(r.steps_checked, 2000);
  EXPECT_NE(r.divergence.find("checkpoint 2000"), std::string::npos) << r.divergence;
  EXPECT_EQ(r.compared_checkpoint, 2000);
  EXPECT_EQ(r.differing_parts, std::vector<std::string>{"velocities"});
}

// Checkpoint 1000 changed: a full verification finds it at the chain link (bytes), a verification
// --from 1000 by the recorded hash of step 999, before any step.
TEST(ParallelVerify, ChangedStartCheckpointRefusedByTheHash) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.checkpoint = [](int64_t step, std::string& bytes) {
    if (step != 1000) return true;
    sim::State st = sim::deserialize_state(bytes);
    st.x[3].y = std::nextafter(st.x[3].y, -1e300);
    bytes = sim::serialize_state(st);
    return true;
  };
  const std::string db = rewrite(s.db, "cp1000", e);
  const replay::VerifyReport r = verify_all(db, "checkpoint 1000 changed");
  EXPECT_EQ(r.first_divergent_step, 999);
  EXPECT_EQ(r.steps_checked, 1000);
  EXPECT_EQ(r.compared_checkpoint, 1000);
  EXPECT_EQ(r.differing_parts, std::vector<std::string>{"positions"});
  replay::VerifyOptions from;
  from.from_step = 1000;
  const replay::VerifyReport f = verify_all(db, "checkpoint 1000 changed, from 1000", from);
  EXPECT_FALSE(f.ok);
  EXPECT_EQ(f.start_step, 1000);
  EXPECT_EQ(f.first_divergent_step, 999);
  EXPECT_EQ(f.steps_checked, 0);
  EXPECT_NE(f.divergence.find("restored checkpoint 1000"), std::string::npos) << f.divergence;
}

// A checkpoint whose bytes are not a state: an InputError naming it, for every job count.
TEST(ParallelVerify, UndecodableCheckpointThrowsForEveryJobCount) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.checkpoint = [](int64_t step, std::string& bytes) {
    if (step == 2000) bytes = "not a serialised state";
    return true;
  };
  const std::string db = rewrite(s.db, "cp_garbage", e);
  for (int jobs : {1, 2, 3}) {
    try {
      verify(db, jobs);
      ADD_FAILURE() << "jobs " << jobs << ": no error";
    } catch (const sim::InputError& x) {
      EXPECT_NE(std::string(x.what()).find("checkpoints@2000"), std::string::npos) << x.what();
    }
  }
  // A divergence before it is still reported.
  Edit e2 = move_sample(applied_step_near(s.db, 600));
  e2.checkpoint = e.checkpoint;
  const std::string db2 = rewrite(s.db, "cp_garbage_after", e2);
  const replay::VerifyReport r = verify_all(db2, "sample before an undecodable checkpoint");
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.first_divergent_step, 1000);
  EXPECT_EQ(r.compared_checkpoint, 1000);
}

// The steps after the last checkpoint (2500 steps, checkpoints 0, 1000, 2000): the last segment
// has no chain link; a divergence in it has no checkpoint to compare against.
TEST(ParallelVerify, LastPartialSegment) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.steps = 2500;
  const std::string db = rewrite(s.db, "partial", e);
  {
    const record::SessionReader rd(db);
    ASSERT_EQ(rd.checkpoints().size(), 3u);
  }
  const replay::VerifyReport r = verify_all(db, "2500 steps", {}, kOneParallel);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.steps_checked, 2500);
  EXPECT_EQ(r.segments, 3);
  const int64_t k = applied_step_near(s.db, 2300);
  Edit t = move_sample(k);
  t.steps = 2500;
  const replay::VerifyReport d = verify_all(rewrite(s.db, "partial_sample", t), "2500 steps, sample at " + std::to_string(k));
  EXPECT_EQ(d.first_divergent_step, k);
  EXPECT_EQ(d.steps_checked, k + 1);
  EXPECT_EQ(d.compared_checkpoint, -1);
}

// Only checkpoint 0: one segment, whatever the job count.
TEST(ParallelVerify, NoCheckpointAfterTheStart) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.checkpoint = [](int64_t step, std::string&) { return step == 0; };
  const std::string db = rewrite(s.db, "cp0", e);
  const replay::VerifyReport r = verify_all(db, "checkpoint 0 only", {}, kOneParallel);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.steps_checked, 3000);
  EXPECT_EQ(r.segments, 1);
  EXPECT_EQ(verify(db, 3).jobs, 1);
  const int64_t k = applied_step_near(s.db, 1500);
  Edit t = move_sample(k);
  t.checkpoint = e.checkpoint;
  const replay::VerifyReport d = verify_all(rewrite(s.db, "cp0_sample", t), "checkpoint 0 only, sample", {}, kOneParallel);
  EXPECT_EQ(d.first_divergent_step, k);
  EXPECT_EQ(d.compared_checkpoint, -1);
}

// A file left 'recording' (the writer closed without finish, as after a kill) with 2950 steps:
// every committed step is verified.
TEST(ParallelVerify, RecordingFileVerifiesEveryCommittedStep) {
  const rrtest::Recorded& s = short_session();
  Edit e;
  e.steps = 2950;
  e.finish = false;
  const std::string db = rewrite(s.db, "recording", e);
  {
    const record::SessionReader rd(db);
    ASSERT_EQ(rd.status(), "recording");
  }
  const replay::VerifyReport r = verify_all(db, "recording, 2950 steps", {}, kOneParallel);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.steps_checked, 2950);
  EXPECT_EQ(r.segments, 3);
}

// Progress from several workers: called one at a time, `done` increasing, ending at the total.
TEST(ParallelVerify, ProgressIsMonotoneFromSeveralWorkers) {
  const rrtest::Recorded& s = short_session();
  for (int jobs : {1, 3}) {
    std::mutex m;
    bool inside = false, overlapped = false;
    std::vector<std::pair<int64_t, int64_t>> calls;
    replay::VerifyOptions o;
    o.jobs = jobs;
    o.progress = [&](int64_t done, int64_t total) {
      {
        const std::lock_guard<std::mutex> l(m);
        if (inside) overlapped = true;
        inside = true;
        calls.emplace_back(done, total);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      const std::lock_guard<std::mutex> l(m);
      inside = false;
    };
    ASSERT_TRUE(replay::verify(s.db, o).ok);
    EXPECT_FALSE(overlapped) << jobs;
    ASSERT_FALSE(calls.empty());
    for (size_t i = 1; i < calls.size(); ++i) EXPECT_GT(calls[i].first, calls[i - 1].first) << jobs;
    for (const auto& c : calls) EXPECT_EQ(c.second, 3000);
    EXPECT_EQ(calls.back().first, 3000) << jobs;
    // Every 1000 steps; in parallel a worker may pass a count that another already exceeded.
    if (jobs == 1) {
      EXPECT_EQ(calls.size(), 3u);
    }
    EXPECT_LE(calls.size(), 3u) << jobs;
  }
}

}  // namespace
