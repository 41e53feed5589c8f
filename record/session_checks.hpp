// Internal to record/: the integrity checks of an untrusted session file, apart from the table
// readers (record/session_reader.cpp). Every integer the readers later compute with is checked here
// against the others once, at open, with checked arithmetic: meta.steps and meta.status, the
// hash_runs rows (counts, lengths, contiguity), checkpoint steps, sizes and delta bases, the step
// ranges of samples, rejected_samples and events, and the row counts meta records at finish. A file
// whose tables disagree is refused with sim::InputError naming the table and row.
#pragma once
#include <cstdint>
#include <string>

#include "record/sqlite_db.hpp"

namespace record::detail {

// Bounds a session may have (far above any real one; they keep all step and byte arithmetic of the
// readers and of replay inside int64 and inside memory).
inline constexpr int64_t kMaxSessionSteps = int64_t{1} << 40;      // 35 years at 1 kHz
inline constexpr int64_t kMaxCheckpointBytes = int64_t{1} << 28;   // one decoded state (256 MiB)

// What the checks established (the replayable extent of the file).
struct SessionExtent {
  int64_t first_step = 0;  // the earliest checkpoint (0 for a full recording, S for an excerpt)
  int64_t end_step = 0;    // the last hash's step + 1 (first_step when there is no hash)
  int64_t steps = 0;       // meta.steps
  std::string status;      // meta.status
};

// Opens an untrusted session file read-only (defensive: no functions from its schema, no writes)
// after checking what must hold before any table is read (record/session_open.cpp); `version` gets
// its format version. Throws sim::InputError naming the file and what is wrong.
Db open_session_file(const std::string& path, int* version);

// Runs every check in one read transaction (a consistent snapshot even while a writer commits).
SessionExtent check_session_tables(const Db& db, const std::string& path);

// a + b, a * b, a - b; throw sim::InputError(path, field, what + " overflows") on int64 overflow.
int64_t checked_add(int64_t a, int64_t b, const std::string& path, const std::string& field, const std::string& what);
int64_t checked_sub(int64_t a, int64_t b, const std::string& path, const std::string& field, const std::string& what);
int64_t checked_mul(int64_t a, int64_t b, const std::string& path, const std::string& field, const std::string& what);

}  // namespace record::detail
