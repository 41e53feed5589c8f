// Bit-for-bit verification of a session (replay::verify) over checkpoint segments, serial or
// parallel, and the part-by-part comparison of two states (replay::differing_parts). The design is
// described above VerifyOptions in replay/session_replay.hpp.
#include "replay/session_replay.hpp"

#include <algorithm>
#include <atomic>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "record/event_json.hpp"
#include "record/fingerprint.hpp"
#include "sim/error.hpp"
#include "sim/serialize.hpp"
#include "sim/step_clock.hpp"
#include "sim/step_loop.hpp"

namespace replay {

namespace {
std::string hex(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}
}  // namespace

std::vector<std::string> differing_parts(const sim::State& a, const sim::State& b) {
  std::vector<std::string> d;
  auto vec_eq = [](const std::vector<sim::Vec3>& x, const std::vector<sim::Vec3>& y) {
    if (x.size() != y.size()) return false;
    for (size_t i = 0; i < x.size(); ++i)
      if (std::memcmp(&x[i], &y[i], sizeof(sim::Vec3)) != 0) return false;
    return true;
  };
  if (a.step != b.step) d.push_back("step");
  if (!vec_eq(a.x, b.x)) d.push_back("positions");
  if (!vec_eq(a.v, b.v)) d.push_back("velocities");
  if (a.mass != b.mass || a.inv_mass != b.inv_mass) d.push_back("masses");
  // The other parts are compared by serialising each alone.
  auto part = [](const sim::State& s, int which) {
    sim::State t;
    if (which == 0) { t.links = s.links; t.quads = s.quads; t.cubes = s.cubes; t.hinges = s.hinges; }
    if (which == 1) t.meshes = s.meshes;
    if (which == 2) { t.tools = s.tools; t.anchors = s.anchors; }
    if (which == 3) {
      t.warm_dv = s.warm_dv;
      t.warm_dv_prev = s.warm_dv_prev;
    }
    return sim::serialize_state(t);
  };
  if (part(a, 0) != part(b, 0)) d.push_back("topology (links, quads, cubes, hinges)");
  if (part(a, 1) != part(b, 1)) d.push_back("mesh bindings");
  if (part(a, 2) != part(b, 2)) d.push_back("tools and grasps");
  if (part(a, 3) != part(b, 3)) d.push_back("solver warm start");
  // Anything else the serialisation holds (e.g. the topology version).
  if (d.empty() && sim::serialize_state(a) != sim::serialize_state(b)) d.push_back("other fields");
  return d;
}

namespace {

constexpr int64_t kProgressEvery = 1000;  // steps

// An event as compared and reported: its kind and canonical payload (no wall-clock field is in an
// event; a recorded one was read back into the struct, its numbers rounded as the simulator's are).
std::string comparable(const sim::Event& e) { return std::string(e.kind()) + " " + record::event_payload(e); }

// Rejected samples are not fed again (they never change the state), so their events are not
// regenerated: the rejected_samples table is their record.
bool replayable(const sim::Event& e) { return !e.as<sim::RejectedSampleEvent>(); }

std::string where(const record::SessionReader& rd, int64_t checkpoint) {
  return rd.path() + ":checkpoints@" + std::to_string(checkpoint);
}

// Steps [from, to); `to` is a checkpoint when chain_link.
struct Segment {
  int64_t from = 0, to = 0;
  bool chain_link = false;
};

// What verifying one segment found. Everything but Passed ends the verification there.
struct Outcome {
  enum class Kind { Pending, Passed, Diverged, Stopped, Error, Cancelled };
  Kind kind = Kind::Pending;
  int64_t steps_checked = 0, events_checked = 0;
  int64_t first_divergent_step = -1;
  std::string divergence;
  int64_t compared_checkpoint = -1;
  std::vector<std::string> differing_parts;
  std::exception_ptr error;
  bool final() const { return kind == Kind::Diverged || kind == Kind::Stopped || kind == Kind::Error; }
};

// State shared by the workers of one verify() call.
struct Shared {
  const VerifyOptions* options = nullptr;
  std::shared_ptr<const sim::Model> model;  // immutable: shared by every World (no grid is rebuilt)
  std::vector<Segment> segments;
  std::vector<int64_t> checkpoints;         // every checkpoint's step (locating a divergence)
  std::vector<Outcome> outcomes;            // one per segment, each written by one worker
  std::unique_ptr<sim::World> start_world;  // the checked start state, taken by segment 0
  std::atomic<size_t> next{0};              // the next segment to take
  // The lowest segment whose outcome is final: later segments cannot matter and stop.
  std::atomic<size_t> first_final{SIZE_MAX};
  // Progress: steps done by all workers; the callback runs under the mutex, `done` increasing.
  std::atomic<int64_t> done{0};
  int64_t total = 0;
  std::mutex progress_mutex;
  int64_t reported = -1;
  // A checkpoint's bytes decoded by the worker that restored it, kept for the chain link of the
  // segment before it: decoded once instead of twice, and compared with the very bytes restored.
  std::mutex decoded_mutex;
  std::map<int64_t, std::string> decoded;
  std::vector<int64_t> linked;  // checkpoints whose chain link is done: no one will take them

  void offer_decoded(int64_t c, std::string bytes) {
    const std::lock_guard<std::mutex> lock(decoded_mutex);
    if (std::find(linked.begin(), linked.end(), c) == linked.end()) decoded.emplace(c, std::move(bytes));
  }
  std::optional<std::string> take_decoded(int64_t c) {
    const std::lock_guard<std::mutex> lock(decoded_mutex);
    linked.push_back(c);
    const auto it = decoded.find(c);
    if (it == decoded.end()) return std::nullopt;
    std::string b = std::move(it->second);
    decoded.erase(it);
    return b;
  }

  void report_progress(int64_t d) {
    if (!options->progress) return;
    const std::lock_guard<std::mutex> lock(progress_mutex);
    if (d <= reported) return;
    reported = d;
    options->progress(d, total);
  }
  void report_divergence(int64_t step, const std::string& what) {
    if (!options->on_divergence) return;
    const std::lock_guard<std::mutex> lock(progress_mutex);
    options->on_divergence(step, what);
  }
  void mark_final(size_t i) {
    size_t cur = first_final.load();
    while (i < cur && !first_final.compare_exchange_weak(cur, i)) {
    }
  }
  bool cancelled(size_t i) const { return i > first_final.load(std::memory_order_relaxed); }
};

// The comparisons of one segment, as an observer of the step loop: after every step the state hash
// and the events against the recorded ones; the first difference ends the run.
class SegmentCheck : public sim::StepObserver {
 public:
  SegmentCheck(Shared& sh, const std::vector<record::HashRow>& hashes,
               const std::map<int64_t, std::vector<std::string>>& recorded_events, Outcome& out)
      : sh_(sh), hashes_(hashes), recorded_(recorded_events), out_(out) {}

  void after_step(const sim::World& world, const sim::InputFrame&, const sim::StepResult& r) override {
    static const std::vector<std::string> kNone;
    const int64_t k = world.step_count() - 1;
    ++out_.steps_checked;
    got_.clear();
    for (const sim::Event& e : r.events)
      if (replayable(e)) got_.push_back(comparable(e));
    const auto it = recorded_.find(k);
    const std::vector<std::string>& want = it == recorded_.end() ? kNone : it->second;
    out_.events_checked += static_cast<int64_t>(got_.size());
    while (hi_ < hashes_.size() && hashes_[hi_].step < k) ++hi_;
    const bool have_hash = hi_ < hashes_.size() && hashes_[hi_].step == k;
    if (!have_hash) return fail(k, "the file has no hash for this step");
    if (const uint64_t h = world.hash(); hashes_[hi_].hash != h)
      return fail(k, "state hash: recorded " + hex(hashes_[hi_].hash) + ", replayed " + hex(h));
    if (got_ != want) {
      std::string d = "events: recorded " + std::to_string(want.size()) + ", replayed " + std::to_string(got_.size());
      for (size_t j = 0; j < std::max(got_.size(), want.size()); ++j) {
        const std::string& a = j < want.size() ? want[j] : "(none)";
        const std::string& b = j < got_.size() ? got_[j] : "(none)";
        if (a != b) {
          d += "; first difference: recorded '" + a + "', replayed '" + b + "'";
          break;
        }
      }
      return fail(k, d);
    }
    const int64_t d = sh_.done.fetch_add(1, std::memory_order_relaxed) + 1;
    if (d % kProgressEvery == 0) sh_.report_progress(d);
  }
  bool done() const override { return step_ >= 0; }

  bool diverged() const { return step_ >= 0; }
  int64_t step() const { return step_; }
  const std::string& what() const { return what_; }

 private:
  void fail(int64_t k, std::string what) {
    step_ = k;
    what_ = std::move(what);
  }
  Shared& sh_;
  const std::vector<record::HashRow>& hashes_;
  const std::map<int64_t, std::vector<std::string>>& recorded_;
  Outcome& out_;
  std::vector<std::string> got_;
  size_t hi_ = 0;
  int64_t step_ = -1;
  std::string what_;
};

// One thread's verifier: its own reader (SQLite connection), sample window and World.
class Worker {
 public:
  Worker(Shared& sh, const record::SessionReader& rd) : sh_(sh), rd_(rd), feed_(rd) {}

  void run() {
    for (;;) {
      const size_t i = sh_.next.fetch_add(1);
      if (i >= sh_.segments.size() || sh_.cancelled(i)) return;
      Outcome& out = sh_.outcomes[i];
      try {
        verify(i, out);
      } catch (...) {
        out = Outcome{};
        out.kind = Outcome::Kind::Error;
        out.error = std::current_exception();
      }
      // Only a World that passed its chain link may be carried over to the next segment.
      if (out.kind != Outcome::Kind::Passed) world_.reset();
      if (out.final()) sh_.mark_final(i);
    }
  }

 private:
  void verify(size_t i, Outcome& out) {
    const Segment& seg = sh_.segments[i];
    if (i == 0) {
      world_ = std::move(sh_.start_world);
    } else if (!world_ || world_->step_count() != seg.from) {
      // Trusted because segment i - 1's chain link compares the replayed state with these bytes.
      std::string bytes = rd_.load_checkpoint(seg.from);
      world_ = std::make_unique<sim::World>(sh_.model, sim::deserialize_state(bytes, where(rd_, seg.from)));
      sh_.offer_decoded(seg.from, std::move(bytes));
    }
    feed_.load(seg.from, seg.to);
    const std::vector<record::HashRow> hashes = rd_.hashes(seg.from, seg.to);
    std::map<int64_t, std::vector<std::string>> recorded_events;
    for (const sim::Event& e : rd_.events(seg.from, seg.to))
      if (replayable(e)) recorded_events[e.step].push_back(comparable(e));
    SegmentCheck check(sh_, hashes, recorded_events, out);
    RecordedInput in(feed_, seg.to);
    sim::RunLimits lim;
    lim.end_step = seg.to;
    lim.stop = [&] { return sh_.cancelled(i); };
    const sim::RunOutcome ro = sim::run_steps(*world_, &in, {&check}, lim);
    if (ro.stopped) {
      out.kind = Outcome::Kind::Cancelled;
      return;
    }
    if (check.diverged()) {
      diverged(out, check.step(), check.what());
      return;
    }
    if (!ro.stable) {  // the recording stopped here too (its hash matched): nothing after it
      out.kind = Outcome::Kind::Stopped;
      return;
    }
    if (seg.chain_link) {
      std::optional<std::string> taken = sh_.take_decoded(seg.to);
      const std::string recorded = taken ? std::move(*taken) : rd_.load_checkpoint(seg.to);
      if (sim::serialize_state(world_->state()) != recorded) {
        out.first_divergent_step = seg.to - 1;
        out.divergence = "checkpoint " + std::to_string(seg.to) + ": the stored state differs from the state replayed "
                         "through step " + std::to_string(seg.to - 1) + " (every state hash matched)";
        sh_.report_divergence(out.first_divergent_step, out.divergence);
        compare(out, seg.to, recorded);
        out.kind = Outcome::Kind::Diverged;
        return;
      }
    }
    out.kind = Outcome::Kind::Passed;
  }

  // Step k differs: replay on to the first checkpoint after it and name the parts that differ.
  void diverged(Outcome& out, int64_t k, std::string what) {
    out.kind = Outcome::Kind::Diverged;
    out.first_divergent_step = k;
    out.divergence = std::move(what);
    sh_.report_divergence(k, out.divergence);
    const auto c = std::upper_bound(sh_.checkpoints.begin(), sh_.checkpoints.end(), k);
    if (c == sh_.checkpoints.end()) return;
    RecordedInput in(feed_, *c);
    sim::RunLimits lim;
    lim.end_step = *c;
    sim::run_steps(*world_, &in, {}, lim);
    if (world_->step_count() != *c) return;
    compare(out, *c, rd_.load_checkpoint(*c));
  }

  void compare(Outcome& out, int64_t checkpoint, const std::string& bytes) {
    out.compared_checkpoint = checkpoint;
    out.differing_parts = differing_parts(world_->state(), sim::deserialize_state(bytes, where(rd_, checkpoint)));
  }

  Shared& sh_;
  const record::SessionReader& rd_;
  SampleFeed feed_;
  std::unique_ptr<sim::World> world_;
};

}  // namespace

VerifyReport verify(const std::string& path, const VerifyOptions& o) {
  VerifyReport rep;
  Replayer rp(path);
  const record::SessionReader& rd = rp.reader();
  rep.dt = rd.session_meta().dt;
  rep.status = rd.status();
  rep.recorded_steps = rd.steps_recorded();
  rep.compatibility = check_compatibility(rd);
  if (!rep.compatibility.ok && !o.force) {
    rep.refused = true;
    return rep;
  }
  const int64_t from_step = o.from_time_s >= 0 ? sim::StepClock(rep.dt).step_at(o.from_time_s) : o.from_step;
  // The start state, checked against the file.
  std::unique_ptr<sim::World> w;
  const std::vector<record::CheckpointInfo> cps = rd.checkpoints();
  // A session without a checkpoint at step 0 (an excerpt) starts at its earliest checkpoint.
  const bool from_scene = cps.empty() || cps.front().step == 0;
  if (from_step > 0 || !from_scene) {
    int64_t s = cps.empty() ? 0 : cps.front().step;
    if (const auto c = rd.checkpoint_at_or_before(std::max<int64_t>(from_step, 0))) s = *c;
    w = rp.world_at(s);
    // The restored state must be the recorded one: its hash is that of step s - 1 (when recorded).
    if (const auto h = s > 0 ? rd.hash_at(s - 1) : std::nullopt; h && *h != w->hash()) {
      rep.start_step = s;
      rep.first_divergent_step = s - 1;
      rep.divergence = "restored checkpoint " + std::to_string(s) + ": state hash " + hex(w->hash()) +
                       ", recorded hash of step " + std::to_string(s - 1) + " " + hex(*h);
      return rep;
    }
  } else {
    w = std::make_unique<sim::World>(rp.model());
    // The state built from the stored scene must be the recorded initial state, byte for byte.
    if (rd.checkpoint_at_or_before(0)) {
      const std::string s0 = rd.load_checkpoint(0);
      if (sim::serialize_state(w->state()) != s0) {
        rep.first_divergent_step = 0;
        rep.divergence = "initial state: the scene stored in the file does not build the recorded initial state";
        rep.compared_checkpoint = 0;
        rep.differing_parts = differing_parts(w->state(), sim::deserialize_state(s0, where(rd, 0)));
        return rep;
      }
    }
  }
  rep.start_step = w->step_count();
  const int64_t end = o.to_step >= 0 ? std::min(o.to_step, rp.recorded_steps()) : rp.recorded_steps();

  Shared sh;
  sh.options = &o;
  sh.model = rp.model();
  for (const record::CheckpointInfo& c : cps) sh.checkpoints.push_back(c.step);
  for (int64_t from = rep.start_step; from < end;) {
    const auto c = std::upper_bound(sh.checkpoints.begin(), sh.checkpoints.end(), from);
    Segment seg{from, end, false};
    if (c != sh.checkpoints.end() && *c <= end) seg = {from, *c, true};
    sh.segments.push_back(seg);
    from = seg.to;
  }
  sh.outcomes.resize(sh.segments.size());
  sh.start_world = std::move(w);
  sh.total = std::max<int64_t>(end - rep.start_step, 0);
  rep.segments = static_cast<int64_t>(sh.segments.size());
  // One worker per CPU this process may use; under emulation (qemu-user) more workers make it
  // crawl (emulated atomics): one by default.
  int jobs = o.jobs > 0 ? o.jobs : record::emulation().empty() ? record::usable_cpus() : 1;
  jobs = static_cast<int>(std::min<int64_t>(jobs, std::max<int64_t>(rep.segments, 1)));
  rep.jobs = jobs;

  {
    std::vector<std::jthread> threads;
    for (int t = 1; t < jobs; ++t)
      threads.emplace_back([&sh, &path] {
        // A thread that cannot open the file leaves its share to the others: the calling thread's
        // worker takes segments until none is left.
        try {
          const record::SessionReader r(path);
          Worker(sh, r).run();
        } catch (...) {
        }
      });
    Worker(sh, rd).run();
  }

  // The outcome of the earliest segment that ended the verification; every segment before it passed.
  for (const Outcome& out : sh.outcomes) {
    rep.steps_checked += out.steps_checked;
    rep.events_checked += out.events_checked;
    if (out.kind == Outcome::Kind::Passed) continue;
    if (out.kind == Outcome::Kind::Error) std::rethrow_exception(out.error);
    if (out.kind == Outcome::Kind::Diverged) {
      rep.first_divergent_step = out.first_divergent_step;
      rep.divergence = out.divergence;
      rep.compared_checkpoint = out.compared_checkpoint;
      rep.differing_parts = out.differing_parts;
      return rep;
    }
    if (out.kind == Outcome::Kind::Stopped) break;
    throw std::logic_error("replay::verify: segment " + std::to_string(&out - sh.outcomes.data()) +
                           " was not verified and nothing before it failed");
  }
  sh.report_progress(sh.done.load());
  rep.ok = true;
  return rep;
}

}  // namespace replay
