// Running staplesim on hostile inputs: a child process with a 1 GB address-space limit and a
// 10 s wall-clock limit, its exit code, streams, time, and the sha256 of input files before/after.
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace hostile {

inline const std::string kSrc = STAPLESIM_SOURCE_DIR;
inline const std::string kBin = std::string(STAPLESIM_BINARY_DIR) + "/staplesim";
inline const std::string kScene = kSrc + "/sessions/side_to_side.json";
inline const std::string kTrajectory = kSrc + "/sessions/expert.trajectory.json";

struct Result {
  int code = -1;         // exit code; 128 + signal when killed by one
  bool timed_out = false;
  double seconds = 0;
  std::string out, err;
};

inline std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void spit(const std::string& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// A fresh directory for one test (under the gtest temp dir, named by test and pid).
inline std::string temp_dir(const std::string& name) {
  const std::string d = testing::TempDir() + "/hostile_" + name + "_" + std::to_string(getpid());
  std::string cmd = "rm -rf '" + d + "' && mkdir -p '" + d + "'";
  if (std::system(cmd.c_str()) != 0) ADD_FAILURE() << "cannot create " << d;
  return d;
}

// The limits of one hostile run (the "none taking more than 10 s or 1 GB"). An ASan build
// reserves terabytes of address space: STAPLESIM_TEST_NO_AS_LIMIT=1 leaves the memory limit off.
inline constexpr double kWallLimitS = 10;
inline constexpr rlim_t kMemLimit = rlim_t{1} << 30;

// Runs staplesim with `args` (no shell), stdin from `stdin_bytes` (through a file), optional extra
// setup in the child (e.g. RLIMIT_FSIZE).
inline Result run(const std::vector<std::string>& args, const std::string& stdin_bytes = "",
                  rlim_t file_size_limit = RLIM_INFINITY) {
  static int counter = 0;
  const std::string base = testing::TempDir() + "/hostile_run_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
  spit(base + ".in", stdin_bytes);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int in = open((base + ".in").c_str(), O_RDONLY);
    const int out = open((base + ".out").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open((base + ".err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(in, 0);
    dup2(out, 1);
    dup2(err, 2);
    const char* no_as = std::getenv("STAPLESIM_TEST_NO_AS_LIMIT");
    if (!(no_as && std::string(no_as) == "1")) {
      rlimit as{kMemLimit, kMemLimit};
      setrlimit(RLIMIT_AS, &as);
    }
    rlimit cpu{30, 30};
    setrlimit(RLIMIT_CPU, &cpu);
    if (file_size_limit != RLIM_INFINITY) {
      signal(SIGXFSZ, SIG_IGN);  // a write beyond the limit fails with EFBIG instead of killing
      rlimit fs{file_size_limit, file_size_limit};
      setrlimit(RLIMIT_FSIZE, &fs);
    }
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kBin.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(kBin.c_str(), argv.data());
    _exit(127);
  }
  Result r;
  int st = 0;
  for (;;) {
    const pid_t w = waitpid(pid, &st, WNOHANG);
    if (w == pid) break;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r.seconds > kWallLimitS) {
      r.timed_out = true;
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  for (const char* s : {".in", ".out", ".err"}) std::remove((base + s).c_str());
  return r;
}

inline std::string sha256(const std::string& path) {
  const std::string cmd = "sha256sum '" + path + "' 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return "";
  char buf[128] = {};
  const size_t n = fread(buf, 1, 64, p);
  pclose(p);
  return std::string(buf, n);
}

// SQL on a (copied) session file, as a hostile editor would do it: CHECK constraints ignored.
inline void sql(const std::string& db_path, const std::string& statements) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const std::string all = "PRAGMA ignore_check_constraints = ON; PRAGMA journal_mode = DELETE; " + statements;
  const int rc = sqlite3_exec(db, all.c_str(), nullptr, nullptr, &err);
  const std::string msg = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << statements << ": " << msg;
}

inline std::string sql_text(const std::string& db_path, const std::string& query) {
  sqlite3* db = nullptr;
  std::string out;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, query.c_str(), -1, &st, nullptr) == SQLITE_OK) {
      while (sqlite3_step(st) == SQLITE_ROW) {
        if (!out.empty()) out += "\n";
        const unsigned char* t = sqlite3_column_text(st, 0);
        out += t ? reinterpret_cast<const char*>(t) : "NULL";
      }
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out;
}

// A short, valid session recorded once per build directory (1.5 s of the expert trajectory),
// shared by the tests of all processes (made under a lock, renamed into place).
inline std::string base_session() {
  const std::string path = std::string(STAPLESIM_BINARY_DIR) + "/hostile_base_session.db";
  const std::string lock = path + ".make-lock";
  const int fd = open(lock.c_str(), O_RDWR | O_CREAT, 0644);
  flock(fd, LOCK_EX);
  struct stat st {};
  if (stat(path.c_str(), &st) != 0 || stat(kBin.c_str(), &st) != 0 ||
      [&] {
        struct stat a {}, b {};
        stat(path.c_str(), &a);
        stat(kBin.c_str(), &b);
        return a.st_mtime < b.st_mtime;  // older than the executable: make it again
      }()) {
    const std::string tmp = path + ".tmp" + std::to_string(getpid());
    std::remove(tmp.c_str());
    const Result r = run({"record", "--scene", kScene, "--input", kTrajectory, "--seconds", "1.5", "--out", tmp});
    // Only a complete recording is installed (on a loaded machine the 10 s limit of run() can kill
    // it; a cut file would be used by every later test process): the next caller tries again.
    if (r.code != 0 || r.timed_out) {
      ADD_FAILURE() << "recording the base session failed (exit " << r.code << (r.timed_out ? ", timed out" : "")
                    << "): " << r.err;
      for (const char* x : {"", "-wal", "-shm", "-journal"}) std::remove((tmp + x).c_str());
    } else {
      std::rename(tmp.c_str(), path.c_str());
    }
  }
  flock(fd, LOCK_UN);
  close(fd);
  return path;
}

inline std::string copy_of(const std::string& src, const std::string& dst) {
  spit(dst, slurp(src));
  return dst;
}

}  // namespace hostile
