#include "record/recorder.hpp"

#include <cmath>
#include <stdexcept>
#include <nlohmann/json.hpp>

#include "sim/budget.hpp"
#include "sim/serialize.hpp"
#include "sim/step_clock.hpp"

namespace record {

namespace {
SessionMeta meta_for(const sim::World& world, const RecorderOptions& o, int64_t interval) {
  const sim::Scene& sc = world.scene();
  SessionMeta m;
  m.scene_name = sc.name;
  m.scene_json = sc.json_text;
  m.meshes = sc.mesh_blobs;
  m.limb_meshes = sim::file_limb_meshes(sc);
  m.seed = sc.seed;
  m.dt = sc.dt;
  m.integrator = sim::integrator_name(sc.integrator.kind);
  m.layout_hash = sim::layout_hash();
  m.participant = o.participant;
  m.cohort = o.cohort;
  m.attempt = o.attempt;
  m.study = o.study;
  m.experience = o.experience;
  m.handedness = o.handedness;
  m.device = o.device;
  m.synthetic = o.synthetic;
  m.checkpoint_interval = interval;
  return m;
}

// A blown-up state (NaN/inf after an instability) is never stored as a checkpoint: the last good
// checkpoint stands for seeking, and the hashes still record every step.
bool state_finite(const sim::State& s) {
  for (size_t i = 0; i < s.x.size(); ++i)
    if (!sim::finite(s.x[i]) || !sim::finite(s.v[i])) return false;
  return true;
}

int64_t interval_for(const sim::World& world, const RecorderOptions& o) {
  if (o.checkpoint_interval > 0) return o.checkpoint_interval;
  return sim::StepClock(world.scene().dt).steps_in(1.0, 1);  // one simulated second
}
}  // namespace

std::string sample_to_json(const sim::HapticSample& s) {
  nlohmann::json j;
  j["t_us"] = s.device_time_us;
  j["tool"] = s.tool;
  // Non-finite numbers have no JSON spelling: written as strings so the row says what came in.
  auto num = [](double v) -> nlohmann::json {
    if (std::isfinite(v)) return v;
    return std::isnan(v) ? "NaN" : (v > 0 ? "Infinity" : "-Infinity");
  };
  j["position_mm"] = {num(s.position_mm.x), num(s.position_mm.y), num(s.position_mm.z)};
  j["orientation_wxyz"] = {num(s.orientation.w), num(s.orientation.x), num(s.orientation.y), num(s.orientation.z)};
  j["jaw"] = num(s.jaw);
  j["buttons"] = s.buttons;
  return j.dump();
}

std::string escape_raw_line(const std::string& raw) {
  static const char* kHex = "0123456789abcdef";
  const size_t limit = static_cast<size_t>(sim::budget::kMaxRejectedRawBytes);
  std::string out;
  size_t i = 0;
  const size_t n = raw.size();
  while (i < n && out.size() < limit) {
    const auto c = static_cast<unsigned char>(raw[i]);
    // Length of a well-formed UTF-8 sequence starting here (0: not one).
    size_t len = 0;
    if (c >= 0x20 && c < 0x7f) len = 1;
    else if (c >= 0xc2 && c <= 0xdf) len = 2;
    else if (c >= 0xe0 && c <= 0xef) len = 3;
    else if (c >= 0xf0 && c <= 0xf4) len = 4;
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) ok = (static_cast<unsigned char>(raw[i + k]) & 0xc0) == 0x80;
    if (ok && len == 3) {
      const auto c1 = static_cast<unsigned char>(raw[i + 1]);
      ok = !(c == 0xe0 && c1 < 0xa0) && !(c == 0xed && c1 >= 0xa0);  // overlong, surrogates
    }
    if (ok && len == 4) {
      const auto c1 = static_cast<unsigned char>(raw[i + 1]);
      ok = !(c == 0xf0 && c1 < 0x90) && !(c == 0xf4 && c1 >= 0x90);
    }
    if (c == '\\') {
      out += "\\\\";
      ++i;
    } else if (ok) {
      out.append(raw, i, len);
      i += len;
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
      ++i;
    }
  }
  if (i < n) out += "... (" + std::to_string(n) + " bytes)";
  return out;
}

namespace {
std::vector<std::string> tool_names(const sim::World& world) {
  std::vector<std::string> out;
  for (const sim::ToolSpec& t : world.scene().tools) out.push_back(t.name);
  return out;
}
}  // namespace

Recorder::Recorder(const std::string& path, const sim::World& world, const RecorderOptions& options)
    : batch_steps_(options.writer.batch_steps), interval_(interval_for(world, options)) {
  SessionWriter w = SessionWriter::create(path, meta_for(world, options, interval_), options.writer);
  w.add_checkpoint(world.state().step, sim::serialize_state(world.state()));  // committed before the first step
  last_checkpoint_ = world.state().step;
  const int64_t max_queued = options.max_queued_steps > 0 ? options.max_queued_steps : 3 * interval_;
  thread_ = std::make_unique<WriterThread>(std::move(w), tool_names(world), max_queued);
  batch_ = thread_->take_batch();
}

Recorder::~Recorder() {
  if (finished_ || !thread_) return;
  try {
    if (batch_ && (batch_->steps() > 0 || batch_->checkpoint)) push_batch();
  } catch (...) {
    // A destructor must not throw; what was committed stays valid.
  }
  thread_.reset();  // drains the queue, commits, joins
}

void Recorder::push_batch() {
  thread_->push(std::move(batch_));
  batch_ = thread_->take_batch();
}

WriterThreadStats Recorder::stats() const { return finished_ ? final_stats_ : thread_->stats(); }

void Recorder::on_step(const sim::World& world, const sim::InputFrame& frame, const sim::StepResult& r,
                       const std::vector<sim::MalformedLine>& malformed) {
  if (finished_) throw std::logic_error("Recorder::on_step after finish");
  thread_->check();  // a failed writer thread stops the recording here
  if (!batch_) batch_ = thread_->take_batch();
  const int64_t k = world.state().step - 1;
  // One outcome per frame sample (a stopped world returns none: nothing was consumed).
  if (r.samples.size() != frame.samples.size())
    throw std::logic_error("Recorder::on_step: " + std::to_string(frame.samples.size()) + " samples in the frame, " +
                           std::to_string(r.samples.size()) + " outcomes (a step of a stopped world?)");
  StepBatch& b = *batch_;
  if (b.steps() == 0) b.first_step = k;
  else if (k != b.first_step + b.steps())
    throw std::logic_error("Recorder::on_step: step " + std::to_string(k) + " after step " +
                           std::to_string(b.first_step + b.steps() - 1));
  int32_t seq = 0;
  for (size_t i = 0; i < frame.samples.size(); ++i, ++seq) {
    const sim::HapticSample& s = frame.samples[i];
    const sim::SampleOutcome& o = r.samples[i];
    if (o.accepted) {
      b.samples.push_back({k, seq, o.tool, sim::quantize(s)});
      ++samples_;
    } else {
      b.rejected.push_back({k, seq, s.tool, sample_to_json(s), o.reason});
      ++rejected_;
    }
  }
  for (const sim::MalformedLine& m : malformed) {
    b.rejected.push_back({k, seq++, "", escape_raw_line(m.raw), escape_raw_line(m.reason)});
    ++rejected_;
  }
  for (size_t e = 0; e < r.events.size(); ++e) b.events.push_back({r.events[e], static_cast<int32_t>(e)});
  b.hashes.push_back(world.hash());
  bool due = b.steps() >= batch_steps_;
  if (world.state().step % interval_ == 0 && state_finite(world.state())) {
    b.checkpoint = sim::serialize_state(world.state());
    b.checkpoint_step = world.state().step;
    last_checkpoint_ = world.state().step;
    due = true;
  }
  if (due) push_batch();
}

void Recorder::finish(const sim::World& world, const std::string& status,
                      const std::vector<sim::MalformedLine>& trailing) {
  if (finished_) throw std::logic_error("Recorder::finish called twice");
  thread_->check();  // a failed writer thread: its error, not a completed file
  if (!batch_) batch_ = thread_->take_batch();
  // Never a non-finite state in the file: after a blow-up the last good checkpoint stands.
  if (state_finite(world.state()) && last_checkpoint_ != world.state().step) {
    if (batch_->steps() == 0) batch_->first_step = world.state().step;
    batch_->checkpoint = sim::serialize_state(world.state());
    batch_->checkpoint_step = world.state().step;
    last_checkpoint_ = world.state().step;
  }
  if (batch_->steps() > 0 || batch_->checkpoint) push_batch();
  finished_ = true;  // from here on the destructor has nothing to hand over
  SessionWriter& w = thread_->drain();
  final_stats_ = thread_->stats();
  int32_t seq = 0;
  for (const sim::MalformedLine& m : trailing) {
    w.add_rejected(world.state().step, seq++, "", escape_raw_line(m.raw), escape_raw_line(m.reason));
    ++rejected_;
  }
  w.finish(status);
}

}  // namespace record
