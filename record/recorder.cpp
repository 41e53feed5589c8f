#include "record/recorder.hpp"

#include <cmath>
#include <stdexcept>
#include <nlohmann/json.hpp>

#include "sim/serialize.hpp"

namespace record {

namespace {
SessionMeta meta_for(const sim::World& world, const RecorderOptions& o, int64_t interval) {
  const sim::Scene& sc = world.scene();
  SessionMeta m;
  m.scene_name = sc.name;
  m.scene_json = sc.json_text;
  m.meshes = sc.mesh_blobs;
  m.seed = sc.seed;
  m.dt = sc.dt;
  m.integrator = sim::integrator_name(sc.integrator.kind);
  m.layout_hash = sim::layout_hash();
  m.participant = o.participant;
  m.cohort = o.cohort;
  m.attempt = o.attempt;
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
  return std::max<int64_t>(1, std::llround(1.0 / world.scene().dt));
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

Recorder::Recorder(const std::string& path, const sim::World& world, const RecorderOptions& options)
    : writer_(SessionWriter::create(path, meta_for(world, options, interval_for(world, options)), options.writer)),
      interval_(interval_for(world, options)) {
  writer_.add_checkpoint(world.state().step, sim::serialize_state(world.state()));
  last_checkpoint_ = world.state().step;
}

void Recorder::on_step(const sim::World& world, const sim::InputFrame& frame, const sim::StepResult& r,
                       const std::vector<sim::MalformedLine>& malformed) {
  const int64_t k = world.state().step - 1;
  // One outcome per frame sample (a stopped world returns none: nothing was consumed).
  if (r.samples.size() != frame.samples.size())
    throw std::logic_error("Recorder::on_step: " + std::to_string(frame.samples.size()) + " samples in the frame, " +
                           std::to_string(r.samples.size()) + " outcomes (a step of a stopped world?)");
  int32_t seq = 0;
  for (size_t i = 0; i < frame.samples.size(); ++i, ++seq) {
    const sim::HapticSample& s = frame.samples[i];
    const sim::SampleOutcome& o = r.samples[i];
    if (o.accepted) {
      writer_.add_sample(k, seq, s.tool, sim::quantize(s), o.applied);
      ++samples_;
    } else {
      writer_.add_rejected(k, seq, s.tool, sample_to_json(s), o.reason);
      ++rejected_;
    }
  }
  for (const sim::MalformedLine& m : malformed) {
    writer_.add_rejected(k, seq++, "", m.raw, m.reason);
    ++rejected_;
  }
  for (size_t e = 0; e < r.events.size(); ++e) writer_.add_event(r.events[e], static_cast<int32_t>(e));
  writer_.add_hash(k, world.hash());
  if (world.state().step % interval_ == 0 && state_finite(world.state())) {
    writer_.add_checkpoint(world.state().step, sim::serialize_state(world.state()));
    last_checkpoint_ = world.state().step;
  }
  writer_.end_step(k);
}

void Recorder::finish(const sim::World& world, const std::string& status) {
  // Never a non-finite state in the file: after a blow-up the last good checkpoint stands.
  if (state_finite(world.state()) && last_checkpoint_ != world.state().step)
    writer_.add_checkpoint(world.state().step, sim::serialize_state(world.state()));
  writer_.finish(status);
}

}  // namespace record
