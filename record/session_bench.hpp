// Synthetic sessions for measuring the size and write cost of the session format (bench/ wires it
// to `staplesim bench`; tests use the same generators). Nothing here is on the state path.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "record/session_types.hpp"
#include "record/session_writer.hpp"
#include "sim/input.hpp"

namespace record {

// A stand-in for sim::serialize_state of a scene with `particles` particles and `links` links, laid
// out like it (header, step, per particle x v inv_mass mass, tool states, warm starts, then the
// topology: links with rest length/stiffness/damping, quads): positions, velocities and warm starts
// move smoothly with `step`, the topology is fixed. 800 particles and 3300 links give ~204 KB.
std::string synthetic_state_blob(int particles, int links, int64_t step);
// `n` doubles that all change smoothly with `step` (worst case: nothing repeats between checkpoints).
std::string synthetic_smooth_doubles(size_t n, int64_t step);
// The grid sample of tool `tool` (0, 1, 2 ...) at `step` (dt = 1 ms) for a smooth synthetic hand
// motion. Not noisy: like the shipped trajectories (identity orientation, the device time on the end
// of the step's input window). Noisy: like a real device (every quaternion component turning, a
// device clock not aligned with the steps, a few micrometres of position noise).
sim::QuantizedSample synthetic_sample(int tool, int64_t step, bool noisy = false);

struct SizeBenchParams {
  std::string path;               // written (overwritten) and left in place
  int64_t steps = 60000;          // one simulated minute at dt = 1 ms
  int tools = 3;                  // samples per step (one per tool at 1 kHz; the default scene has 3)
  bool noisy_samples = false;     // synthetic_sample(..., noisy)
  int64_t checkpoint_every = 1000;
  bool all_dynamic_checkpoints = false;  // synthetic_smooth_doubles instead of synthetic_state_blob
  size_t checkpoint_doubles = 150 * 1024 / 8;  // with all_dynamic_checkpoints
  int particles = 800, links = 3300;           // otherwise (the default scene's counts)
  WriterOptions options;                       // overwrite is forced on
};

struct SizeBenchResult {
  uint64_t file_bytes = 0;
  double bytes_per_simulated_minute = 0;
  double write_seconds = 0;        // wall time of the whole write (create .. finish)
  double microseconds_per_step = 0;
  double checkpoint_seconds = 0;   // of which in add_checkpoint (encoding + commit)
  double finish_seconds = 0;       // of which in finish (VACUUM, WAL fold)
  uint64_t checkpoint_raw_bytes = 0;     // sum of decoded sizes
  uint64_t checkpoint_stored_bytes = 0;  // sum of encoded sizes
  TableCounts counts;
  std::vector<std::pair<std::string, uint64_t>> bytes_per_table;  // from the dbstat table, when built in
};

SizeBenchResult bench_session_size(const SizeBenchParams& p);

}  // namespace record
