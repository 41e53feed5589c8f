#include "sim/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "sim/error.hpp"

namespace sim {

namespace {

const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string mib(int64_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

}  // namespace

void check_input_file(const std::string& path, int64_t max_bytes, const char* what) {
  struct stat st {};
  // stat, never open, first: opening a FIFO for reading blocks until a writer appears.
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) throw InputError(path, "", std::string(what) + " file not found");
    throw InputError(path, "", std::string("cannot read the ") + what + " file: " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode))
    throw InputError(path, "", std::string("the ") + what + " file is " + kind_of(st.st_mode) +
                                   ", expected a regular file");
  if (st.st_size > max_bytes)
    throw InputError(path, "", std::string("the ") + what + " file has " + std::to_string(st.st_size) +
                                   " bytes, more than the budget of " + mib(max_bytes));
}

std::string read_input_file(const std::string& path, int64_t max_bytes, const char* what) {
  check_input_file(path, max_bytes, what);
  // O_NONBLOCK: should the path have been swapped for a FIFO since the stat, open does not block.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw InputError(path, "", std::string("cannot open the ") + what + " file: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path, "", std::string("the ") + what + " file is " + kind_of(st.st_mode) + ", expected a regular file");
  }
  std::string out;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw InputError(path, "", std::string("read error in the ") + what + " file: " + std::strerror(err));
    }
    if (n == 0) break;
    if (static_cast<int64_t>(out.size()) + n > max_bytes) {
      ::close(fd);
      throw InputError(path, "", std::string("the ") + what + " file grew beyond the budget of " + mib(max_bytes));
    }
    out.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return out;
}

}  // namespace sim
