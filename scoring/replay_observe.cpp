#include "scoring/replay_observe.hpp"

#include "replay/session_replay.hpp"

namespace scoring {

int64_t replay_observe(const std::string& path, const std::vector<StepObserver*>& observers) {
  replay::Replayer rp(path);
  std::unique_ptr<sim::World> w = rp.world_at(0);
  for (StepObserver* o : observers) o->begin(*w);
  const int64_t n = rp.recorded_steps();
  int64_t k = 0;
  for (; k < n; ++k) {
    const sim::InputFrame f = rp.frame(k);
    const sim::StepResult r = w->step(f);
    for (StepObserver* o : observers) o->after_step(*w, f, r);
    if (!r.stable) {
      ++k;
      break;
    }
  }
  for (StepObserver* o : observers) o->end(*w);
  return k;
}

}  // namespace scoring
