#include "replay/session_replay.hpp"

#include <algorithm>
#include <cstring>
#include <cinttypes>
#include <map>
#include <nlohmann/json.hpp>

#include "record/fingerprint.hpp"
#include "sim/error.hpp"
#include "sim/serialize.hpp"

namespace replay {

namespace {
constexpr int64_t kWindowSteps = 20000;

std::string hex(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

// Flags that change floating-point results; a recording made with any of them differs.
bool has_unsafe_flags(const std::string& flags) {
  for (const char* f : {"-ffast-math", "-Ofast", "-march=native", "-mfma", "-ffp-contract=fast"})
    if (flags.find(f) != std::string::npos) return true;
  return false;
}

// Event payload without the wall-clock fields (split/join timings), which no replay reproduces.
std::string comparable(const sim::Event& e) {
  if (e.payload.find("timing_us") == std::string::npos) return e.kind + " " + e.payload;
  nlohmann::json j = nlohmann::json::parse(e.payload, nullptr, false);
  if (j.is_object()) j.erase("timing_us");
  return e.kind + " " + j.dump();
}

// Rejected samples are not fed again (they never change the state), so their events are not
// regenerated: the rejected_samples table is their record.
bool replayable(const sim::Event& e) { return e.kind != "rejected-sample"; }
}  // namespace

Compatibility check_compatibility(const record::SessionReader& r) {
  Compatibility c;
  const uint64_t recorded = r.session_meta().layout_hash;
  if (recorded != sim::layout_hash())
    c.problems.push_back("state layout hash differs: recorded " + hex(recorded) + ", this build " +
                         hex(sim::layout_hash()) + " (a different state format or floating-point model)");
  const record::BuildFingerprint rec = r.fingerprint(), now = record::current_build();
  if (has_unsafe_flags(rec.flags))
    c.problems.push_back("the recording build used determinism-breaking flags: " + rec.flags);
  if (rec.compiler != now.compiler) c.notes.push_back("compiler: recorded " + rec.compiler + ", this build " + now.compiler);
  if (rec.flags != now.flags) c.notes.push_back("flags: recorded '" + rec.flags + "', this build '" + now.flags + "'");
  if (rec.cpu_features != now.cpu_features)
    c.notes.push_back("CPU features: recorded '" + rec.cpu_features + "', here '" + now.cpu_features + "'");
  c.ok = c.problems.empty();
  return c;
}

std::shared_ptr<const sim::Scene> scene_of(const record::SessionReader& r) {
  const std::vector<sim::MeshBlob> blobs = r.mesh_blobs();
  return std::make_shared<const sim::Scene>(
      sim::parse_scene(r.scene_json(), r.path() + ":meta.scene_json", ".", &blobs));
}

Replayer::Replayer(const std::string& path) : reader_(path), scene_(scene_of(reader_)) {
  const auto h = reader_.hashes();
  steps_ = h.empty() ? 0 : h.back().step + 1;
}

void Replayer::load_samples(int64_t from) {
  window_ = reader_.samples(from, from + kWindowSteps);
  window_from_ = from;
  window_to_ = from + kWindowSteps;
}

sim::InputFrame Replayer::frame(int64_t k) {
  if (k < window_from_ || k >= window_to_) load_samples(k);
  auto it = std::lower_bound(window_.begin(), window_.end(), k,
                             [](const record::SampleRow& r, int64_t step) { return r.step < step; });
  sim::InputFrame f;
  for (; it != window_.end() && it->step == k; ++it) f.samples.push_back(sim::dequantize(it->q, it->tool));
  return f;
}

sim::StepResult Replayer::step(sim::World& w) { return w.step(frame(w.step_count())); }

std::unique_ptr<sim::World> Replayer::world_at(int64_t step) {
  std::unique_ptr<sim::World> w;
  const auto c = reader_.checkpoint_at_or_before(step);
  if (c) w = std::make_unique<sim::World>(scene_, sim::deserialize_state(reader_.load_checkpoint(*c),
                                                                         reader_.path() + ":checkpoints@" +
                                                                             std::to_string(*c)));
  else if (const auto cps = reader_.checkpoints(); !cps.empty())
    // An excerpt (record/excerpt.hpp) starts at its first checkpoint: nothing before it is recorded.
    throw sim::InputError(reader_.path(), "checkpoints",
                          "the session starts at step " + std::to_string(cps.front().step) + " (an excerpt); step " +
                              std::to_string(step) + " is before it");
  else w = std::make_unique<sim::World>(scene_);
  while (w->step_count() < step) {
    const sim::StepResult r = this->step(*w);
    if (!r.stable) break;
  }
  return w;
}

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
    if (which == 0) { t.links = s.links; t.quads = s.quads; t.cubes = s.cubes; }
    if (which == 1) t.meshes = s.meshes;
    if (which == 2) { t.tools = s.tools; t.anchors = s.anchors; }
    if (which == 3) t.warm_dv = s.warm_dv;
    return sim::serialize_state(t);
  };
  if (part(a, 0) != part(b, 0)) d.push_back("topology (links, quads, cubes)");
  if (part(a, 1) != part(b, 1)) d.push_back("mesh bindings");
  if (part(a, 2) != part(b, 2)) d.push_back("tools and grasps");
  if (part(a, 3) != part(b, 3)) d.push_back("solver warm start");
  return d;
}

VerifyReport verify(const std::string& path, const VerifyOptions& o) {
  VerifyReport rep;
  Replayer rp(path);
  const record::SessionReader& rd = rp.reader();
  rep.compatibility = check_compatibility(rd);
  if (!rep.compatibility.ok && !o.force) {
    rep.refused = true;
    return rep;
  }
  std::unique_ptr<sim::World> w;
  // A session without a checkpoint at step 0 (an excerpt) starts at its earliest checkpoint.
  const std::vector<record::CheckpointInfo> cps = rd.checkpoints();
  const bool from_scene = cps.empty() || cps.front().step == 0;
  if (o.from_step > 0 || !from_scene) {
    int64_t s = cps.empty() ? 0 : cps.front().step;
    if (const auto c = rd.checkpoint_at_or_before(std::max<int64_t>(o.from_step, 0))) s = *c;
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
    w = std::make_unique<sim::World>(rp.scene());
    // The state built from the stored scene must be the recorded initial state.
    if (rd.checkpoint_at_or_before(0)) {
      const sim::State s0 = sim::deserialize_state(rd.load_checkpoint(0), path + ":checkpoints@0");
      if (sim::state_hash(s0) != w->hash()) {
        rep.first_divergent_step = 0;
        rep.divergence = "initial state: the scene stored in the file does not build the recorded initial state";
        rep.compared_checkpoint = 0;
        rep.differing_parts = differing_parts(w->state(), s0);
        return rep;
      }
    }
  }
  rep.start_step = w->step_count();
  const int64_t end = o.to_step >= 0 ? std::min(o.to_step, rp.recorded_steps()) : rp.recorded_steps();
  const std::vector<record::HashRow> hashes = rd.hashes(rep.start_step, end);
  std::map<int64_t, std::vector<std::string>> recorded_events;
  for (const sim::Event& e : rd.events(rep.start_step, end))
    if (replayable(e)) recorded_events[e.step].push_back(comparable(e));
  size_t hi = 0;
  for (int64_t k = rep.start_step; k < end; ++k) {
    const sim::StepResult r = rp.step(*w);
    ++rep.steps_checked;
    std::vector<std::string> got;
    for (const sim::Event& e : r.events)
      if (replayable(e)) got.push_back(comparable(e));
    auto it = recorded_events.find(k);
    const std::vector<std::string> want = it == recorded_events.end() ? std::vector<std::string>{} : it->second;
    rep.events_checked += static_cast<int64_t>(got.size());
    while (hi < hashes.size() && hashes[hi].step < k) ++hi;
    const bool have_hash = hi < hashes.size() && hashes[hi].step == k;
    if (!have_hash) {
      rep.first_divergent_step = k;
      rep.divergence = "the file has no hash for this step";
      break;
    }
    if (hashes[hi].hash != w->hash()) {
      rep.first_divergent_step = k;
      rep.divergence = "state hash: recorded " + hex(hashes[hi].hash) + ", replayed " + hex(w->hash());
      break;
    }
    if (got != want) {
      rep.first_divergent_step = k;
      rep.divergence = "events: recorded " + std::to_string(want.size()) + ", replayed " + std::to_string(got.size());
      for (size_t i = 0; i < std::max(got.size(), want.size()); ++i) {
        const std::string a = i < want.size() ? want[i] : "(none)", b = i < got.size() ? got[i] : "(none)";
        if (a != b) { rep.divergence += "; first difference: recorded '" + a + "', replayed '" + b + "'"; break; }
      }
      break;
    }
    if (o.progress && (k % 1000 == 0)) o.progress(k - rep.start_step, end - rep.start_step);
    if (!r.stable) break;
  }
  if (rep.first_divergent_step < 0) {
    rep.ok = true;
    return rep;
  }
  // Locate what differs: replay on to the first checkpoint after the divergence and compare.
  for (const record::CheckpointInfo& c : rd.checkpoints()) {
    if (c.step <= rep.first_divergent_step) continue;
    while (w->step_count() < c.step && !w->stopped()) rp.step(*w);
    if (w->step_count() != c.step) break;
    const sim::State rec = sim::deserialize_state(rd.load_checkpoint(c.step), path + ":checkpoints@" +
                                                                                  std::to_string(c.step));
    rep.compared_checkpoint = c.step;
    rep.differing_parts = differing_parts(w->state(), rec);
    break;
  }
  return rep;
}

}  // namespace replay
