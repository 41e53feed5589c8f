// Where input frames come from: a trajectory file (keyframes interpolated to the device rate, or a
// dense sample list) or a live stream of NDJSON samples (a device bridge on stdin). Frames follow
// the rule of sim/world.hpp step_end_time_us: step k gets every sample with device time in
// (end(k-1), end(k)], in arrival order.
#pragma once
#include <cstdint>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include "sim/input.hpp"
#include "sim/scene.hpp"

namespace sim {

// A line of a live stream that was not a sample at all (not JSON, missing fields): never reaches
// the world, but the recorder keeps it with its reason.
struct MalformedLine {
  int64_t step = 0;      // the step during which it arrived
  std::string raw;
  std::string reason;
};

class InputSource {
 public:
  virtual ~InputSource() = default;
  // Fills `out` with the samples of step k (k increases by one per call). Returns false when the
  // source has ended and holds nothing more for this or any later step.
  virtual bool next(int64_t k, InputFrame& out) = 0;
  // Device time of the last sample of a scripted source (-1 for a live stream).
  virtual int64_t end_time_us() const = 0;
  // Malformed lines seen since the last call.
  virtual std::vector<MalformedLine> take_malformed() { return {}; }
};

// Throws InputError naming the file and JSON path.
std::unique_ptr<InputSource> open_trajectory(const std::string& path, const Scene& sc);
std::unique_ptr<InputSource> open_trajectory_text(const std::string& json_text, const std::string& name,
                                                  const Scene& sc);
// Reads newline-delimited JSON samples (schemas/sample.schema.json) as they arrive.
std::unique_ptr<InputSource> open_sample_stream(std::istream& in, const Scene& sc, const std::string& name);

}  // namespace sim
