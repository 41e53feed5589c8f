// Issue 18 (replay across architectures): the platform a session was recorded on is a fingerprint
// note shown next to the verdict, never a refusal; under emulation the verifier defaults to one
// worker; a divergence is reported the moment it is found. The real x86-64 <-> aarch64 check is the
// ctest determinism.cross_arch (tests/determinism_peer/cross_arch.sh); these run natively.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "record/fingerprint.hpp"
#include "record/session_reader.hpp"
#include "replay/session_replay.hpp"
#include "sim/serialize.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"

namespace {

using rrtest::short_session;

bool has_note(const replay::VerifyReport& r, const std::string& text) {
  for (const std::string& n : r.compatibility.notes)
    if (n.find(text) != std::string::npos) return true;
  return false;
}

// The same file as if an aarch64 build had recorded it: the layout hash is the serialised format
// alone, so it is verified without --force, and the architecture and CPU are noted.
TEST(CrossArch, OtherArchitectureIsANoteNotARefusal) {
  const rrtest::Recorded& s = short_session();
  const std::string db = rrtest::copy_of(s, "xarch_system");
  const std::string other = record::current_build().system == "Linux aarch64" ? "Linux x86_64" : "Linux aarch64";
  ASSERT_EQ(rrtest::sqlite_shell(db, "UPDATE meta SET value = '" + other + "' WHERE key = 'build_system'; "
                                     "UPDATE meta SET value = 'aarch64 fp asimd' WHERE key = 'build_cpu_features'; "
                                     "SELECT total_changes();", false),
            "2");
  EXPECT_EQ(record::SessionReader(db).session_meta().layout_hash, sim::layout_hash());
  const replay::VerifyReport r = replay::verify(db, {});
  EXPECT_FALSE(r.refused);
  EXPECT_TRUE(r.compatibility.problems.empty()) << r.compatibility.problems.front();
  EXPECT_TRUE(r.ok) << r.divergence;
  EXPECT_EQ(r.steps_checked, s.steps);
  EXPECT_TRUE(has_note(r, "architecture: recorded on " + other + ", verified on " + record::current_build().system));
  EXPECT_TRUE(has_note(r, "CPU features: recorded 'aarch64 fp asimd'"));
  // staplesim replay prints the notes next to a bit-for-bit verdict too.
  const auto t = clitest::run("replay " + db);
  EXPECT_EQ(t.code, 0) << t.out << t.err;
  EXPECT_NE(t.out.find("bit-for-bit: " + std::to_string(s.steps) + " steps"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("  note: architecture: recorded on " + other), std::string::npos) << t.out;
}

// STAPLESIM_EMULATED (the explicit form of what /proc/cpuinfo tells under qemu-user): the default
// worker count is one, and the note says why.
TEST(CrossArch, EmulatedVerifierUsesOneWorkerByDefault) {
  const rrtest::Recorded& s = short_session();
  ASSERT_EQ(setenv("STAPLESIM_EMULATED", "1", 1), 0);
  EXPECT_EQ(record::emulation(), "STAPLESIM_EMULATED=1");
  const replay::VerifyReport emu = replay::verify(s.db, {});
  unsetenv("STAPLESIM_EMULATED");
  ASSERT_GE(emu.segments, 3);
  EXPECT_TRUE(emu.ok);
  EXPECT_EQ(emu.jobs, 1);
  EXPECT_TRUE(has_note(emu, "this verifier runs emulated (STAPLESIM_EMULATED=1)"));
  replay::VerifyOptions two;
  two.jobs = 2;  // an explicit count is kept
  ASSERT_EQ(setenv("STAPLESIM_EMULATED", "1", 1), 0);
  const replay::VerifyReport forced = replay::verify(s.db, two);
  unsetenv("STAPLESIM_EMULATED");
  EXPECT_EQ(forced.jobs, 2);
  EXPECT_TRUE(forced.ok);
  if (record::emulation().empty()) {  // this test itself runs natively (it does in CI)
    const replay::VerifyReport native = replay::verify(s.db, {});
    const int hw = record::usable_cpus();
    EXPECT_EQ(native.jobs, std::min<int64_t>(hw, native.segments));
    EXPECT_FALSE(has_note(native, "emulated"));
  }
}

// One applied sample moved by 1 mm at step k: on_divergence is called once, with k and the same
// description the report ends with, and before verify() returns (here: before the last progress
// call, which verify() makes at the end only when nothing diverged, so none comes after it).
TEST(CrossArch, DivergenceIsReportedWhenFound) {
  const rrtest::Recorded& s = short_session();
  const std::string db = rrtest::copy_of(s, "xarch_diverge");
  const int64_t k = 1500;
  ASSERT_EQ(rrtest::sqlite_shell(db, "UPDATE samples SET pos_x_um = pos_x_um + 1000 WHERE step = " + std::to_string(k) +
                                         " AND seq = (SELECT max(seq) FROM samples WHERE step = " + std::to_string(k) +
                                         "); SELECT changes();", false),
            "1");
  std::vector<std::pair<int64_t, std::string>> found;
  int64_t progress_after = 0, last_done = 0;
  replay::VerifyOptions o;
  o.jobs = 1;
  o.on_divergence = [&](int64_t step, const std::string& what) { found.emplace_back(step, what); };
  o.progress = [&](int64_t done, int64_t) {
    last_done = done;
    if (!found.empty()) ++progress_after;
  };
  const replay::VerifyReport r = replay::verify(db, o);
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.first_divergent_step, k);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].first, k);
  EXPECT_EQ(found[0].second, r.divergence);
  EXPECT_EQ(progress_after, 0);
  EXPECT_EQ(last_done, 1000);  // steps 0 .. 999 passed and were reported as progress first
  EXPECT_EQ(r.compared_checkpoint, 2000);  // the parts were compared after the divergence was reported
}

}  // namespace
