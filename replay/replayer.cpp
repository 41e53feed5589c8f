// replay::Replayer: a session's scene rebuilt from the file alone and worlds at any step, restored
// from the latest checkpoint (on the one compiled sim::Model) and stepped with the recorded frames through sim::run_steps.
#include "replay/session_replay.hpp"

#include "sim/error.hpp"
#include "sim/serialize.hpp"
#include "sim/step_loop.hpp"

namespace replay {

std::shared_ptr<const sim::Scene> scene_of(const record::SessionReader& r) {
  // The meshes as the recording simulator had them (welded arrays): the importer is not called.
  return std::make_shared<const sim::Scene>(
      sim::parse_scene_embedded(r.scene_json(), r.path() + ":meta.scene_json", r.mesh_blobs(), r.limb_meshes()));
}

Replayer::Replayer(const std::string& path) : reader_(path), model_(sim::Model::compile(scene_of(reader_))), feed_(reader_) {
  const auto h = reader_.hashes();
  steps_ = h.empty() ? 0 : h.back().step + 1;
}

sim::InputFrame Replayer::frame(int64_t k) { return feed_.frame(k); }

sim::RunOutcome Replayer::advance(sim::World& w, int64_t to_step, const std::vector<sim::StepObserver*>& observers) {
  RecordedInput in(feed_, steps_);
  sim::RunLimits lim;
  lim.end_step = to_step;
  return sim::run_steps(w, &in, observers, lim);
}

std::unique_ptr<sim::World> Replayer::world_at(int64_t step) {
  std::unique_ptr<sim::World> w;
  const auto c = reader_.checkpoint_at_or_before(step);
  if (c) w = std::make_unique<sim::World>(model_, sim::deserialize_state(reader_.load_checkpoint(*c),
                                                                         reader_.path() + ":checkpoints@" +
                                                                             std::to_string(*c)));
  else if (const auto cps = reader_.checkpoints(); !cps.empty())
    // An excerpt (record/excerpt.hpp) starts at its first checkpoint: nothing before it is recorded.
    throw sim::InputError(reader_.path(), "checkpoints",
                          "the session starts at step " + std::to_string(cps.front().step) + " (an excerpt); step " +
                              std::to_string(step) + " is before it");
  else w = std::make_unique<sim::World>(model_);
  advance(*w, step);
  return w;
}

}  // namespace replay
