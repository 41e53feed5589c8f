// staplesim-peer-verify DB: the replay verifier of the second build. Prints the build and the
// verdict; exit 0 bit-for-bit, 3 diverged, 2 bad input or refused.
#include <cinttypes>
#include <cstdio>
#include <exception>

#include "replay/session_replay.hpp"
#include "sim/build_info_gen.hpp"
#include "sim/error.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: staplesim-peer-verify SESSION.db\n");
    return 1;
  }
  std::printf("peer build: %s, %s, flags '%s'\n", STAPLESIM_BUILD_COMPILER, STAPLESIM_BUILD_TYPE, STAPLESIM_BUILD_FLAGS);
  try {
    const replay::VerifyReport r = replay::verify(argv[1], {});
    for (const auto& n : r.compatibility.notes) std::printf("note: %s\n", n.c_str());
    if (r.refused) {
      for (const auto& p : r.compatibility.problems) std::fprintf(stderr, "refused: %s\n", p.c_str());
      return 2;
    }
    if (r.ok) {
      std::printf("bit-for-bit: %" PRId64 " steps and %" PRId64 " events reproduced exactly\n", r.steps_checked,
                  r.events_checked);
      return 0;
    }
    std::printf("DIVERGED at step %" PRId64 ": %s\n", r.first_divergent_step, r.divergence.c_str());
    return 3;
  } catch (const sim::InputError& e) {
    std::fprintf(stderr, "bad input: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
