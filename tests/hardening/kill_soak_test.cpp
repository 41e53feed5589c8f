// Kill-and-replay soak (issue 15): 20 SIGKILLs at seeded random points of `record --input` (10)
// and `record --stdin` (10). Every killed file must pass PRAGMA integrity_check, keep status
// 'recording', and replay bit for bit everything it committed. For --stdin the test knows how many
// steps the simulation had taken when it was killed (it feeds the samples and waits until the
// recorder blocks on its input), so the steps lost per kill (taken, not committed) are printed.
#include <cstdint>
#include <random>

#include <nlohmann/json.hpp>

#include "live_process.hpp"

namespace {

using namespace hostile;

struct KillOutcome {
  int64_t committed = 0;  // meta.steps
  bool verified = false;
};

KillOutcome check_killed(const std::string& db, const std::string& label) {
  KillOutcome k;
  EXPECT_EQ(sql_text(db, "PRAGMA integrity_check"), "ok") << label;
  EXPECT_EQ(sql_text(db, "SELECT value FROM meta WHERE key = 'status'"), "recording") << label;
  k.committed = std::stoll("0" + sql_text(db, "SELECT value FROM meta WHERE key = 'steps'"));
  const Result rep = run({"replay", db, "--json"});
  EXPECT_EQ(rep.code, 0) << label << ": " << rep.err;
  k.verified = rep.code == 0;
  if (rep.code == 0) {
    const auto j = nlohmann::json::parse(rep.out, nullptr, false);
    // Every committed step is checked (a killed file may hold the hash of one step more).
    const int64_t checked = j.is_object() ? j.value("steps_checked", int64_t{-1}) : -1;
    EXPECT_GE(checked, k.committed) << label;
    EXPECT_LE(checked, k.committed + 1) << label;
  }
  return k;
}

TEST(KillSoak, TwentySigkillsEveryFileIsIntactAndVerifiesWhatItCommitted) {
  const std::string dir = temp_dir("soak");
  std::mt19937 rng(20261216);  // seeded: the same kill points every run
  int verified = 0;
  std::vector<int64_t> lost;
  std::printf("[ soak     ] kill  source  at            committed  lost (taken - committed)\n");
  for (int i = 0; i < 20; ++i) {
    const bool live = i % 2 == 1;
    const std::string db = dir + "/k" + std::to_string(i) + ".db";
    const std::string label = (live ? "--stdin kill " : "--input kill ") + std::to_string(i);
    if (!live) {
      // Killed after a random wall-clock time of recording the expert trajectory.
      const int delay_ms = std::uniform_int_distribution<int>(300, 2500)(rng);
      LiveProcess p({"record", "--scene", kScene, "--input", kTrajectory, "--out", db}, dir + "/e" + std::to_string(i));
      ASSERT_TRUE(wait_for_file(db, 20)) << label;  // the delay counts from the file's creation
      std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
      p.kill9();
      EXPECT_EQ(p.wait(), 128 + SIGKILL) << label;
      const KillOutcome k = check_killed(db, label);
      verified += k.verified;
      std::printf("[ soak     ] %4d  input   %5d ms      %9lld  (unknown: scripted input runs ahead)\n", i, delay_ms,
                  static_cast<long long>(k.committed));
    } else {
      // Fed samples up to a random device time T, then the stream pauses: the recorder has taken
      // the steps whose input window ended before T (it waits for a later sample) and is killed.
      const int64_t t_us = std::uniform_int_distribution<int64_t>(150, 2500)(rng) * 1000;
      LiveProcess p({"record", "--scene", kScene, "--stdin", "--out", db}, dir + "/e" + std::to_string(i));
      ASSERT_TRUE(p.write(forceps_samples(0, t_us))) << label;
      // Wait until the recorder has taken every step it can (it then blocks on its input, idle).
      ASSERT_TRUE(wait_for_file(db, 20)) << label;
      EXPECT_TRUE(wait_idle(p.pid(), 30)) << label;
      p.kill9();
      EXPECT_EQ(p.wait(), 128 + SIGKILL) << label;
      const KillOutcome k = check_killed(db, label);
      verified += k.verified;
      // Step k ends at (k + 1) ms; it is taken once a sample later than that has arrived: the
      // last sample at T ms lets steps 0 .. T/1000 - 2 run.
      const int64_t taken = t_us / 1000 - 1;
      lost.push_back(taken - k.committed);
      std::printf("[ soak     ] %4d  stdin   t = %5.3f s   %9lld  %lld\n", i, t_us * 1e-6,
                  static_cast<long long>(k.committed), static_cast<long long>(taken - k.committed));
      EXPECT_GE(taken - k.committed, -1) << label << ": committed more steps than were taken";
      // Idle, the writer has committed everything handed over: at most the recorder's batch that
      // was not handed over yet (fewer than batch_steps = 100 steps) is lost.
      EXPECT_LE(taken - k.committed, 100) << label;
    }
  }
  EXPECT_EQ(verified, 20);
  int64_t worst = 0, sum = 0;
  for (int64_t l : lost) {
    worst = std::max(worst, l);
    sum += l;
  }
  std::printf("[ soak     ] 20 kills, %d files intact and verified; --stdin steps lost per kill: mean %.1f, max %lld\n",
              verified, lost.empty() ? 0.0 : static_cast<double>(sum) / lost.size(), static_cast<long long>(worst));
  std::system(("rm -rf '" + dir + "'").c_str());
}

}  // namespace
