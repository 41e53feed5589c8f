// Running the staplesim executable from tests: exit code, stdout and stderr.
#pragma once
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace clitest {

inline const std::string kSrc = STAPLESIM_SOURCE_DIR;
inline const std::string kBin = std::string(STAPLESIM_BINARY_DIR) + "/staplesim";

struct Result {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `staplesim ARGS` through the shell (args are passed verbatim), capturing both streams.
inline Result run(const std::string& args, const std::string& stdin_file = "") {
  static int counter = 0;
  const std::string base = testing::TempDir() + "/cli_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
  std::string cmd = kBin + " " + args + " >" + base + ".out 2>" + base + ".err";
  cmd += stdin_file.empty() ? " </dev/null" : " <" + stdin_file;
  const int st = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  return r;
}

inline int sh(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

// The shipped expert session, recorded once per build of the executable for all test binaries and
// the determinism tests (tests/tools/expert_session.sh; ctest's fixture `sessions.expert`).
// `db` is shared: copy it before changing it.
struct SharedSession {
  std::string db;          // the session file
  std::string record_out;  // what `staplesim record` printed
  std::string live_score;  // the score JSON `record --score` wrote (while the file was DB.tmp)
};
inline const SharedSession& expert_session() {
  static const SharedSession s = [] {
    SharedSession r;
    const std::string out = testing::TempDir() + "/expert_session_" + std::to_string(getpid()) + ".txt";
    const int code = sh("bash " + kSrc + "/tests/tools/expert_session.sh " + STAPLESIM_BINARY_DIR + " >" + out);
    EXPECT_EQ(code, 0) << "tests/tools/expert_session.sh failed";
    r.db = slurp(out);
    while (!r.db.empty() && (r.db.back() == '\n' || r.db.back() == '\r')) r.db.pop_back();
    r.record_out = slurp(r.db + ".out");
    r.live_score = r.db + ".live.score.json";
    return r;
  }();
  return s;
}

}  // namespace clitest
