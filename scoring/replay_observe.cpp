#include "scoring/replay_observe.hpp"

#include "replay/session_replay.hpp"

namespace scoring {

int64_t replay_observe(const std::string& path, const std::vector<StepObserver*>& observers) {
  replay::Replayer rp(path);
  std::unique_ptr<sim::World> w = rp.world_at(0);
  return rp.advance(*w, rp.recorded_steps(), observers).steps;
}

}  // namespace scoring
