// staplesim study end to end on a small synthetic study (3 cohorts x 2 participants x 2 attempts,
// sessions cut to 0.5 s): the outputs do not depend on the thread count; scoring session by
// session into score files and merging them (--from-scores; GNU parallel via
// scripts/study_parallel.sh where installed; the Slurm array script task by task) gives the same
// bytes as the local study; a participant whose cohort is removed is reported as excluded;
// report.html renders in headless chromium (skipped with a message where chromium is missing).
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "../cli/cli_helpers.hpp"

namespace fs = std::filesystem;
using clitest::kBin;
using clitest::kSrc;

namespace {

const std::string& root() {
  static const std::string r = [] {
    const std::string d = testing::TempDir() + "/study_cli_" + std::to_string(getpid());
    fs::remove_all(d);
    const auto res = clitest::run("synth-study --per-cohort 2 --attempts 2 --seconds 0.5 --jobs 2 --out " + d + "/synth");
    EXPECT_EQ(res.code, 0) << res.err;
    return d;
  }();
  return r;
}
std::string sessions() { return root() + "/synth/sessions"; }

// Every file under `a` equals the file of the same name under `b`, and both have the same files.
void expect_same_tree(const std::string& a, const std::string& b) {
  std::vector<std::string> fa, fb;
  for (const auto& e : fs::recursive_directory_iterator(a))
    if (e.is_regular_file()) fa.push_back(fs::relative(e.path(), a).string());
  for (const auto& e : fs::recursive_directory_iterator(b))
    if (e.is_regular_file()) fb.push_back(fs::relative(e.path(), b).string());
  std::sort(fa.begin(), fa.end());
  std::sort(fb.begin(), fb.end());
  EXPECT_EQ(fa, fb);
  EXPECT_GT(fa.size(), 5u);
  for (const std::string& f : fa)
    EXPECT_TRUE(clitest::slurp(a + "/" + f) == clitest::slurp(b + "/" + f)) << f << " differs";
}

const std::string& local_study() {
  static const std::string out = [] {
    const std::string o = root() + "/local";
    const auto r = clitest::run("study " + sessions() + " --jobs 2 --out " + o);
    EXPECT_EQ(r.code, 0) << r.err;
    return o;
  }();
  return out;
}

}  // namespace

TEST(StudyCli, SameBytesWithOneOrTwoThreads) {
  const std::string one = root() + "/one";
  const auto r = clitest::run("study " + sessions() + " --jobs 1 --out " + one);
  ASSERT_EQ(r.code, 0) << r.err;
  expect_same_tree(local_study(), one);
  const nlohmann::json j = nlohmann::json::parse(clitest::slurp(one + "/study.json"));
  EXPECT_EQ(j["sessions"].size(), 12u);
  EXPECT_EQ(j["cohorts"], (nlohmann::json{"novice", "intermediate", "expert"}));
  EXPECT_TRUE(j["sessions"][0]["synthetic"].get<bool>());
  ASSERT_FALSE(j["face_validity"].is_null());
  EXPECT_EQ(j["face_validity"]["participants"], 6);
  // Participants 5, 10, ... decline an item: with 2 per cohort nobody does, every answer set complete.
  EXPECT_EQ(j["face_validity"]["cronbach_alpha"]["complete_rows"], 6);
}

TEST(StudyCli, MergedScoreFilesEqualTheLocalStudy) {
  // Each session scored by its own process (what parallel and the Slurm array run), then merged.
  const std::string scores = root() + "/scores", merged = root() + "/merged";
  for (const auto& e : fs::directory_iterator(sessions())) {
    const auto r = clitest::run("study " + e.path().string() + " --scores-only --scores-out " + scores + " --jobs 1");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  const auto m = clitest::run("study --from-scores " + scores + " --out " + merged);
  ASSERT_EQ(m.code, 0) << m.err;
  expect_same_tree(local_study(), merged);
  // A score file carries the session's questionnaire.
  const auto j = nlohmann::json::parse(clitest::slurp(scores + "/novice-N01-a1.score.json"));
  EXPECT_EQ(j["questionnaire"]["instrument"], "face_validity");
}

TEST(StudyCli, GnuParallelRecipeEqualsTheLocalStudy) {
  if (clitest::sh("command -v parallel >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "GNU parallel is not installed (scripts/test_deps.sh installs it): recipe test skipped";
  const std::string out = root() + "/parallel";
  ASSERT_EQ(clitest::sh("STAPLESIM=" + kBin + " JOBS=2 bash " + kSrc + "/scripts/study_parallel.sh " + sessions() +
                        " " + out + " >" + root() + "/parallel.log 2>&1"),
            0)
      << clitest::slurp(root() + "/parallel.log");
  expect_same_tree(local_study(), out + "/study");
}

// The Slurm job array (scripts/study_slurm.sh) run task by task as Slurm runs it (its environment:
// SLURM_ARRAY_TASK_ID, LIST, OUT, CHUNK), without a cluster: the chunks cover every session once and
// the merge equals the local study byte for byte. The last chunk is short (12 sessions, 5 a task).
TEST(StudyCli, SlurmArrayRecipeEqualsTheLocalStudy) {
  const std::string dir = root() + "/slurm", list = dir + "/sessions.txt", scores = dir + "/scores";
  fs::create_directories(dir);
  ASSERT_EQ(clitest::sh("find " + sessions() + " -name '*.db' | LC_ALL=C sort > " + list), 0);
  const int chunk = 5, tasks = (12 + chunk - 1) / chunk;
  for (int t = 0; t <= tasks; ++t) {  // one task more than needed: it must find no sessions and succeed
    const std::string log = dir + "/task" + std::to_string(t) + ".log";
    ASSERT_EQ(clitest::sh("SLURM_ARRAY_TASK_ID=" + std::to_string(t) + " LIST=" + list + " OUT=" + scores +
                          " CHUNK=" + std::to_string(chunk) + " STAPLESIM=" + kBin + " bash " + kSrc +
                          "/scripts/study_slurm.sh >" + log + " 2>&1"),
              0)
        << clitest::slurp(log);
  }
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(scores)) files += e.path().extension() == ".json" ? 1 : 0;
  EXPECT_EQ(files, 12u);
  const auto m = clitest::run("study --from-scores " + scores + " --out " + dir + "/study");
  ASSERT_EQ(m.code, 0) << m.err;
  expect_same_tree(local_study(), dir + "/study");
}

TEST(StudyCli, ParticipantWithoutCohortIsReportedExcluded) {
  const std::string dir = root() + "/nocohort";
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(sessions())) fs::copy_file(e.path(), dir + "/" + e.path().filename().string());
  for (const char* f : {"novice-N01-a1.db", "novice-N01-a2.db"}) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir + "/" + f).c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE meta SET value = '' WHERE key = 'cohort'", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  const std::string out = root() + "/nocohort_study";
  const auto r = clitest::run("study " + dir + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("excluded novice-N01-a1.db (participant 'N01'): no cohort"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(clitest::slurp(out + "/study.json"));
  EXPECT_EQ(j["sessions"].size(), 10u);
  ASSERT_EQ(j["excluded"].size(), 2u);
  EXPECT_EQ(j["excluded"][0]["participant"], "N01");
  EXPECT_EQ(j["excluded"][0]["reason"], "no cohort");
  EXPECT_EQ(j["cohort_sizes"][0]["participants"], 1);
  EXPECT_NE(clitest::slurp(out + "/report.html").find("no cohort"), std::string::npos);
}

TEST(StudyCli, ReportRendersInHeadlessChromium) {
  std::string exe;
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(c)) exe = c;
  if (exe.empty()) GTEST_SKIP() << "chromium is not installed (scripts/test_deps.sh installs it): browser test skipped";
  const std::string page = fs::absolute(local_study() + "/report.html").string();
  const std::string html = clitest::slurp(page);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"));  // nothing fetched from outside
  const std::string dir = root() + "/chromium";
  fs::create_directories(dir);
  const std::string flags = " --headless --no-sandbox --disable-gpu --disable-background-networking "
                            "--disable-component-update --disable-sync --no-first-run --user-data-dir=" + dir + "/profile ";
  ASSERT_EQ(clitest::sh(exe + flags + "--dump-dom file://" + page + " >" + dir + "/dom.html 2>" + dir + "/dom.log"), 0)
      << clitest::slurp(dir + "/dom.log");
  const std::string dom = clitest::slurp(dir + "/dom.html");
  EXPECT_NE(dom.find("Table 2. Construct validity"), std::string::npos);
  EXPECT_NE(dom.find("Table 4. Face validity"), std::string::npos);
  EXPECT_NE(dom.find("<svg"), std::string::npos);
  EXPECT_NE(dom.find("SYNTHETIC"), std::string::npos);
  ASSERT_EQ(clitest::sh(exe + flags + "--screenshot=" + dir + "/report.png --window-size=1100,2000 file://" + page + " >" +
                        dir + "/shot.log 2>&1"),
            0);
  EXPECT_GT(fs::file_size(dir + "/report.png"), 20000u);  // a blank page compresses to a few KB
}
