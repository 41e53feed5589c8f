// Excerpts of a session (DESIGN.md section 4; `staplesim excerpt DB --from T --to T --out DB2`): a
// small, self-contained session file that is the repro of a bug report.
//
// An excerpt of steps [from, to) starts at the checkpoint S at or before `from` (S <= from) and holds
// the restored state S as a self-contained checkpoint, the samples, rejected samples, events and
// hashes of steps S .. to - 1 and the checkpoints S .. to (checkpoint `to` is the state after step
// to - 1). Everything else of the file is kept as recorded: the scene JSON, the embedded meshes, the
// tools table and the meta table, build fingerprint included (the excerpt is the recording, not a
// re-simulation). The questionnaire answers are dropped (not part of a repro). Added meta keys:
//   excerpt_of                   path of the source session as given
//   excerpt_of_digest            '0x' + 16 hex digits: sim::Hasher digest of the source file's bytes
//   excerpt_from_step            S, the first step the excerpt replays (its first checkpoint)
//   excerpt_requested_from_step  `from` as asked (S <= from)
//   excerpt_to_step              `to`: the excerpt holds steps S .. to - 1
// and steps, count_* are set to what the excerpt holds (steps = `to`, the State::step it ends at).
//
// `replay DB2` (replay::verify) starts at the excerpt's first checkpoint and checks the hash of every
// step and every event up to its last hash.
//
// How: VACUUM INTO a temporary file next to `out` from a read-only connection to the source (the
// source is never written), the rows outside the window deleted in the copy, checkpoints whose delta
// base was deleted re-encoded (the first as a keyframe, the others against it when smaller), meta
// updated, VACUUM, validated with SessionReader, then renamed to `out`: a failure never leaves a
// half-written `out`.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>

#include "record/session_reader.hpp"
#include "record/session_types.hpp"

namespace record {

// A requested range that does not fit the session (from >= to, negative, outside the recorded
// steps). The arguments are wrong, not the file: the CLI exits with the usage code (1).
class ExcerptRangeError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The steps a session can replay: [first_step, end_step). first_step is its earliest checkpoint (0
// for a full recording; S for an excerpt), end_step is its last hash's step + 1.
struct SessionSpan {
  int64_t first_step = 0;
  int64_t end_step = 0;
};
SessionSpan session_span(const SessionReader& r);

struct ExcerptOptions {
  int64_t from_step = 0;  // first step of interest; the excerpt starts at the checkpoint at or before it
  int64_t to_step = 0;    // end (exclusive): the excerpt's last step is to_step - 1
  bool overwrite = false; // replace an existing `out` (else sim::InputError)
};

struct ExcerptResult {
  int64_t start_step = 0;  // S (checkpoint the excerpt starts from)
  int64_t end_step = 0;    // to_step
  TableCounts counts;      // of the excerpt
  uint64_t source_bytes = 0, excerpt_bytes = 0;
  uint64_t source_digest = 0;
  int64_t reencoded_checkpoints = 0;  // checkpoints whose base was outside the window
};

// Writes the excerpt of `source` to `out`. Throws ExcerptRangeError for a range that does not fit,
// sim::InputError for a bad source file (or an existing `out` without overwrite), std::runtime_error
// for a write failure (nothing is left at `out` then).
ExcerptResult write_excerpt(const std::string& source, const std::string& out, const ExcerptOptions& options);

}  // namespace record
