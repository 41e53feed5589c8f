// A progress bar on stderr for long work, only when stderr is a terminal (DESIGN.md section 5).
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace cli {

class Progress {
 public:
  Progress(std::string what, int64_t total) : what_(std::move(what)), total_(total), tty_(isatty(2) != 0) {}
  void update(int64_t done) {
    if (!tty_ || total_ <= 0) return;
    const int pct = static_cast<int>(100 * std::min(done, total_) / total_);
    if (pct == last_) return;
    last_ = pct;
    const int w = 40, fill = pct * w / 100;
    std::fprintf(stderr, "\r%s [%.*s%*s] %3d%%", what_.c_str(), fill, "========================================",
                 w - fill, "", pct);
    std::fflush(stderr);
  }
  void done() {
    if (tty_ && last_ >= 0) std::fprintf(stderr, "\n");
  }

 private:
  std::string what_;
  int64_t total_;
  bool tty_;
  int last_ = -1;
};

}  // namespace cli
