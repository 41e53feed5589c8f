// staplesim-peer-record --scene S.json --input T.json --out DB [--seconds S] [--overwrite]: records
// a scripted session with the second build (sim/ and record/ only, no GL), so a session recorded on
// another architecture (aarch64 under qemu-user) can be verified by the main build's
// `staplesim replay` (tests/determinism_peer/cross_arch.sh). The step loop is that of
// `staplesim record` (cli/run_loop.cpp): the scene's trajectory frames, one World::step each.
// Exit 0 recorded, 4 stopped for instability (session kept), 2 bad input, 1 usage.
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>

#include "record/recorder.hpp"
#include "sim/error.hpp"
#include "sim/input_source.hpp"
#include "sim/world.hpp"

namespace {
int usage() {
  std::fprintf(stderr, "usage: staplesim-peer-record --scene S.json --input T.json --out DB [--seconds S] [--overwrite]\n");
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, input, out;
  double seconds = -1;
  bool overwrite = false;
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    if (!std::strcmp(argv[i], "--scene") && more) scene_path = argv[++i];
    else if (!std::strcmp(argv[i], "--input") && more) input = argv[++i];
    else if (!std::strcmp(argv[i], "--out") && more) out = argv[++i];
    else if (!std::strcmp(argv[i], "--seconds") && more) {
      char* end = nullptr;
      seconds = std::strtod(argv[++i], &end);
      if (*end || seconds < 0) return usage();
    } else if (!std::strcmp(argv[i], "--overwrite")) overwrite = true;
    else return usage();
  }
  if (scene_path.empty() || input.empty() || out.empty()) return usage();
  try {
    auto scene = std::make_shared<const sim::Scene>(sim::load_scene(scene_path));
    std::unique_ptr<sim::InputSource> src = sim::open_trajectory(input, *scene);
    sim::World world(scene);
    record::RecorderOptions ro;
    ro.writer.overwrite = overwrite;
    record::Recorder rec(out, world, ro);
    const int64_t max_steps = seconds >= 0 ? static_cast<int64_t>(std::llround(seconds / scene->dt)) : -1;
    // Counts the events; the recorder observes the same steps.
    struct EventCount : sim::StepObserver {
      int64_t n = 0;
      void after_step(const sim::World&, const sim::InputFrame&, const sim::StepResult& r) override {
        n += static_cast<int64_t>(r.events.size());
      }
    } count;
    record::RecordingObserver recording(rec, src.get());
    sim::RunLimits lim;
    lim.end_step = max_steps;
    const bool stable = sim::run_steps(world, src.get(), {&recording, &count}, lim).stable;
    const int64_t events = count.n;
    const std::string status =
        stable ? "completed" : "failed:instability at step " + std::to_string(world.step_count() - 1);
    rec.finish(world, status);
    std::printf("recorded %s: %" PRId64 " steps (%.3f s), %" PRId64 " samples, %" PRId64 " events, status %s\n",
                out.c_str(), world.step_count(), world.time(), rec.samples(), events, status.c_str());
    return stable ? 0 : 4;
  } catch (const sim::InputError& e) {
    std::fprintf(stderr, "bad input: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
