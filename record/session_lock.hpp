// The exclusive lock of a session file being written (DESIGN.md section 5: a second writer on the
// same path is refused, exit 5). A lock file beside the session, `<path>.lock`, holding the
// writer's process id, locked with flock(LOCK_EX | LOCK_NB): the kernel releases the lock when the
// writer exits, however it exits (SIGKILL included), so a stale lock file never blocks anyone.
// Every writer of a session path takes it before touching the path (SessionWriter::create, also
// with overwrite, before it removes an old file; excerpt before it replaces `out`; attaching
// questionnaire answers), so `--overwrite` never replaces a file that is being written.
#pragma once
#include <string>

namespace record {

class SessionLock {
 public:
  SessionLock() = default;
  // Takes the lock of `session_path`; throws sim::EnvironmentError naming the file (and the
  // holder's process id when it wrote one) if another writer holds it or the lock file cannot be
  // created (sim::InputError when its directory does not exist).
  explicit SessionLock(const std::string& session_path);
  ~SessionLock();
  SessionLock(SessionLock&& o) noexcept;
  SessionLock& operator=(SessionLock&& o) noexcept;
  SessionLock(const SessionLock&) = delete;
  SessionLock& operator=(const SessionLock&) = delete;

  bool held() const { return fd_ >= 0; }
  // Removes the lock file and releases the lock (also done by the destructor).
  void release() noexcept;

  static std::string lock_path(const std::string& session_path) { return session_path + ".lock"; }

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace record
