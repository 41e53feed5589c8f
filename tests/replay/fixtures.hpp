// Recorded sessions shared by the tests of the replay suite (one test binary): recorded once per
// executable digest by `staplesim record` and cached under the build directory. rrtest: the expert
// trajectory (or a generated one) and its first 3 s, defined in tests/replay/replay_test.cpp;
// vistest: the expert session with its split/join step and an excerpt around it, defined in
// tests/replay/render_scene_test.cpp. Tests copy a cached file before changing it.
#pragma once
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "sim/scene.hpp"

namespace rrtest {

struct Recorded {
  std::string db;          // cached file: copy it before changing it
  std::string record_out;  // what `staplesim record` printed
  int64_t steps = 0, samples = 0, rejected = 0, events = 0;
  double seconds = 0;
};
const Recorded& full_session();   // the whole trajectory
const Recorded& short_session();  // its first 3 s: checkpoints 0, 1000, 2000, 3000
bool using_expert();              // the trajectory is sessions/expert.trajectory.json
const std::string& scene_path();
const std::string& trajectory_path();
std::string copy_of(const Recorded& r, const std::string& name);
std::string sqlite_shell(const std::string& db, const std::string& sql, bool readonly);
int64_t sqlite_count(const std::string& db, const std::string& sql);
uint64_t file_digest(const std::string& path);

}  // namespace rrtest

namespace vistest {

struct ExpertSession {
  std::string full;        // the whole expert session (cached file: never modify it)
  std::string excerpt;     // steps [excerpt_from, excerpt_to) of it
  int64_t join_step = -1;  // recorded step k of the fire / split / join (state step k -> k + 1)
  int64_t excerpt_from = 0, excerpt_to = 0;
  int64_t checkpoint_after_join = 0;  // first checkpoint with step > join_step
  double dt = 0;
  nlohmann::json split, join;  // event payloads (as record::event_payload writes them)
};
const ExpertSession& expert_session();
const std::string& scene_path();
std::shared_ptr<const sim::Scene> default_scene();

}  // namespace vistest
