#include "record/session_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "sim/error.hpp"

namespace record {

SessionLock::SessionLock(const std::string& session_path) : path_(lock_path(session_path)) {
  // A holder removes the lock file when it releases: the file we locked may have been unlinked
  // between our open and our flock, so retry until the locked file is the one at the path.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0) {
      const int err = errno;
      const std::string why = "cannot create the lock file " + path_ + ": " + std::strerror(err);
      // A directory that does not exist is a wrong path (exit 2); a read-only, full or forbidden
      // file system is the machine's failure (exit 5).
      if (err == ENOENT || err == ENOTDIR || err == ENAMETOOLONG || err == ELOOP) throw sim::InputError(session_path, "", why);
      throw sim::EnvironmentError(session_path + ": " + why);
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      char buf[32] = {};
      const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
      ::close(fd);
      std::string who;
      if (n > 0) {
        std::string pid(buf, static_cast<size_t>(n));
        while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
        if (!pid.empty() && pid.find_first_not_of("0123456789") == std::string::npos) who = " (process " + pid + ")";
      }
      if (err == EWOULDBLOCK)
        throw sim::EnvironmentError(session_path + ": the session is being written by another recorder" + who +
                                    " (lock " + path_ + " held); refusing to write it");
      throw sim::EnvironmentError(session_path + ": cannot lock " + path_ + ": " + std::strerror(err));
    }
    struct stat a {}, b {};
    if (::fstat(fd, &a) == 0 && ::stat(path_.c_str(), &b) == 0 && a.st_ino == b.st_ino && a.st_dev == b.st_dev) {
      const std::string pid = std::to_string(::getpid()) + "\n";
      if (::ftruncate(fd, 0) == 0) {
        const ssize_t w = ::pwrite(fd, pid.data(), pid.size(), 0);
        (void)w;  // the pid is only for the message of a refused writer
      }
      fd_ = fd;
      return;
    }
    ::close(fd);
  }
  throw sim::EnvironmentError(session_path + ": cannot lock " + path_ + " (it keeps being replaced)");
}

SessionLock::~SessionLock() { release(); }

SessionLock::SessionLock(SessionLock&& o) noexcept : fd_(std::exchange(o.fd_, -1)), path_(std::move(o.path_)) {}

SessionLock& SessionLock::operator=(SessionLock&& o) noexcept {
  if (this != &o) {
    release();
    fd_ = std::exchange(o.fd_, -1);
    path_ = std::move(o.path_);
  }
  return *this;
}

void SessionLock::release() noexcept {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());  // while still locked: nobody can hold a lock on the removed file
  ::close(fd_);
  fd_ = -1;
}

}  // namespace record
