// A staplesim child that keeps running while the test talks to it (stdin through a pipe).
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hostile_helpers.hpp"

namespace hostile {

class LiveProcess {
 public:
  explicit LiveProcess(const std::vector<std::string>& args, const std::string& err_file) {
    int p[2];
    if (pipe(p) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(p[0], 0);
      close(p[0]);
      close(p[1]);
      const int out = open("/dev/null", O_WRONLY);
      const int err = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(out, 1);
      dup2(err, 2);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(kBin.c_str()));
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(kBin.c_str(), argv.data());
      _exit(127);
    }
    close(p[0]);
    in_ = p[1];
    signal(SIGPIPE, SIG_IGN);
  }
  ~LiveProcess() {
    close_stdin();
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool write(const std::string& bytes) {
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(in_, bytes.data() + done, bytes.size() - done);
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }
  void close_stdin() {
    if (in_ >= 0) close(in_);
    in_ = -1;
  }
  void kill9() {
    if (pid_ > 0) kill(pid_, SIGKILL);
  }
  // Exit code (128 + signal when killed).
  int wait() {
    int st = 0;
    waitpid(pid_, &st, 0);
    reaped_ = true;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int in_ = -1;
  bool reaped_ = false;
};

// NDJSON samples of the scene's forceps at 1 kHz, device times (from_us, to_us], held still.
inline std::string forceps_samples(int64_t from_us, int64_t to_us) {
  std::string s;
  for (int64_t t = from_us + 1000 - from_us % 1000; t <= to_us; t += 1000)
    s += "{\"t_us\": " + std::to_string(t) + ", \"tool\": \"forceps\", \"position_mm\": [-60, 0, 80]}\n";
  return s;
}

// CPU time (clock ticks) the process has used so far, from /proc/PID/stat (-1 when gone).
inline long long cpu_ticks(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = all.rfind(')');
  if (close == std::string::npos) return -1;
  std::istringstream rest(all.substr(close + 2));
  std::string field;
  long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stoll(field);
    if (i == 15) stime = std::stoll(field);
  }
  return utime + stime;
}

// Waits until the process has used no CPU for 200 ms (it is blocked, e.g. on its input).
inline bool wait_idle(pid_t pid, double max_seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  long long last = cpu_ticks(pid);
  int still = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < max_seconds) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const long long now = cpu_ticks(pid);
    still = now == last ? still + 1 : 0;
    last = now;
    if (still >= 2) return true;
  }
  return false;
}

inline bool wait_for_file(const std::string& path, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  while (access(path.c_str(), F_OK) != 0) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace hostile
