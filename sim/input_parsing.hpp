// Internals shared by the input sources (sim/input_source.hpp): the JSON text reader that lets
// numbers beyond the double range through, the sample object reader (dense lists and stream lines)
// and the arrival-order step assignment (the frame rule at the top of sim/trajectory.cpp). The
// sources: keyframes (sim/trajectory_keyframes.cpp), dense sample lists
// (sim/trajectory_samples.cpp), live NDJSON streams (sim/sample_stream.cpp).
#pragma once
#include <cstdint>
#include <istream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "sim/input.hpp"
#include "sim/input_source.hpp"
#include "sim/json_read.hpp"
#include "sim/scene.hpp"

namespace sim::input_detail {

using json = nlohmann::json;
// A device time more than this after every earlier sample cannot be honoured (sim/trajectory.cpp).
constexpr int64_t kMaxLeadUs = 60'000'000;  // 60 s

// `text` with every number token beyond the double range (outside strings) replaced by a marker
// string that read_sample turns into +-infinity (nlohmann refuses such numbers).
std::string tame_overflow(const std::string& text);
// Parses JSON text; numbers beyond the double range become markers that read_sample turns into
// +-infinity. Throws json::parse_error / InputError as jr::parse does.
json parse_tolerant(const std::string& text, const std::string& file);

// A JSON number, or a marker of tame_overflow, as a double (+-infinity); false for anything else.
bool lenient_number(const json& j, double* v);

struct Problem {
  std::string path, what;
};
// Reads one sample object. Values are taken as they are (the world validates them); only the shape
// is checked here. Returns false with the problem (path relative to the object) on a bad shape.
bool read_sample(const json& j, HapticSample* s, Problem* pr);

// Smallest k >= 0 with step_end_time_us(dt, k) >= t.
int64_t first_step_for(double dt, int64_t t);

// Arrival-order step assignment shared by dense lists and streams.
struct Assigner {
  double dt = 1e-3;
  int64_t step = 0;   // step of the previous sample
  int64_t max_t = 0;  // latest device time so far (0 before the first sample)
  // Returns "" and the step, or why the time cannot be honoured.
  std::string assign(int64_t t, int64_t not_before, int64_t* k);
};

// The sources, from a parsed document's "tools" (keyframes) or "samples" (a dense list), or a
// stream (`owned`, if set, is the stream `in` refers to and is kept alive by the source).
std::unique_ptr<InputSource> parse_keyframes(const jr::Node& tools, const Scene& sc);
std::unique_ptr<InputSource> parse_sample_list(const jr::Node& list, const Scene& sc);
std::unique_ptr<InputSource> make_stream_source(std::istream& in, std::unique_ptr<std::istream> owned, const Scene& sc,
                                                const std::string& name);

}  // namespace sim::input_detail
