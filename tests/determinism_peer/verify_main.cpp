// staplesim-peer-verify [--jobs N] [--seconds S] SESSION.db: the replay verifier of the second build
// (another compiler, -O level or architecture). Prints both builds' fingerprints, progress every
// 1000 steps, a divergence the moment it is found, then the verdict with the fingerprint notes.
// Exit 0 bit-for-bit, 3 diverged, 2 bad input or refused, 1 usage.
//   --jobs N     workers (default 0: one per hardware thread, one when running emulated)
//   --seconds S  verify only the steps of the first S simulated seconds
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "record/fingerprint.hpp"
#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "sim/error.hpp"

namespace {

int usage() {
  std::fprintf(stderr, "usage: staplesim-peer-verify [--jobs N] [--seconds S] SESSION.db\n");
  return 1;
}

std::string describe(const record::BuildFingerprint& f) {
  return f.compiler + " " + f.build_type + ", " + f.system + ", flags '" + f.flags + "', CPU '" + f.cpu_features + "'" +
         (f.simd_path.empty() ? std::string() : ", SIMD " + f.simd_path);
}

}  // namespace

int main(int argc, char** argv) {
  std::string db;
  int jobs = 0;
  double seconds = -1;
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    char* end = nullptr;
    if (!std::strcmp(argv[i], "--jobs") && more) {
      jobs = static_cast<int>(std::strtol(argv[++i], &end, 10));
      if (*end || jobs < 0) return usage();
    } else if (!std::strcmp(argv[i], "--seconds") && more) {
      seconds = std::strtod(argv[++i], &end);
      if (*end || seconds < 0) return usage();
    } else if (argv[i][0] == '-' || !db.empty()) {
      return usage();
    } else {
      db = argv[i];
    }
  }
  if (db.empty()) return usage();
  const record::BuildFingerprint self = record::current_build();
  std::printf("peer build: %s\n", describe(self).c_str());
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&t0] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  try {
    double dt = 0;
    replay::VerifyOptions vo;
    vo.jobs = jobs;
    {
      const record::SessionReader r(db);
      std::printf("recorded by: %s\n", describe(r.fingerprint()).c_str());
      dt = r.session_meta().dt;
      if (seconds >= 0) vo.to_step = static_cast<int64_t>(seconds / dt + 0.5);
    }
    if (const std::string emu = record::emulation(); !emu.empty())
      std::printf("running emulated (%s)%s\n", emu.c_str(), jobs == 0 ? ": one worker" : "");
    std::fflush(stdout);
    vo.progress = [&](int64_t done, int64_t total) {
      std::printf("verified %" PRId64 " / %" PRId64 " steps (%.1f s)\n", done, total, elapsed());
      std::fflush(stdout);
    };
    vo.on_divergence = [&](int64_t step, const std::string& what) {
      std::printf("divergence found at step %" PRId64 " (t = %.3f s): %s\n", step, step * dt, what.c_str());
      std::fflush(stdout);
    };
    const replay::VerifyReport r = replay::verify(db, vo);
    int code = 0;
    if (r.refused) {
      for (const auto& p : r.compatibility.problems) std::fprintf(stderr, "refused: %s\n", p.c_str());
      code = 2;
    } else if (r.ok) {
      std::printf("bit-for-bit: %" PRId64 " steps (from step %" PRId64 ") and %" PRId64
                  " events reproduced exactly (%d worker%s, %.1f s)\n",
                  r.steps_checked, r.start_step, r.events_checked, r.jobs, r.jobs == 1 ? "" : "s", elapsed());
    } else {
      std::printf("DIVERGED at step %" PRId64 " (t = %.3f s): %s\n", r.first_divergent_step,
                  r.first_divergent_step * r.dt, r.divergence.c_str());
      if (r.compared_checkpoint >= 0 && !r.differing_parts.empty()) {
        std::printf("  against the checkpoint at step %" PRId64 ", these parts differ:", r.compared_checkpoint);
        for (const auto& p : r.differing_parts) std::printf(" %s;", p.c_str());
        std::printf("\n");
      }
      code = 3;
    }
    for (const auto& n : r.compatibility.notes) std::printf("  note: %s\n", n.c_str());
    return code;
  } catch (const sim::InputError& e) {
    std::fprintf(stderr, "bad input: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
