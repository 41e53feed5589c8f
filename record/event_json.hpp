// The record boundary of the typed events (sim/event.hpp): an event's payload as JSON text for the
// events table (and the CLI's --json output), and an events row read back into the same struct.
// Payload keys are the struct's field names (nested structs flattened), sorted; real numbers are
// written in shortest round-trip form (they were rounded when the event was made, so they read as
// e.g. 0.509) and rounded again to their resolution when read, so a row written by an older build
// (version 2 files: unrounded values, a "timing_us" field that is now ignored) reads as the event
// this build makes.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>

#include "sim/event.hpp"

namespace record {

// JSON object text, keys sorted (nlohmann::json::dump()); bytes of a tool name that are not UTF-8
// are replaced (U+FFFD).
std::string event_payload(const sim::Event& e);

// An events row as the event it records. Throws sim::InputError(file, "events row at step <step>",
// ...) for an unknown kind, a payload that is not a JSON object, or a field missing or of the wrong
// type (fields the kind does not have are ignored).
sim::Event event_from_row(int64_t step, std::string_view kind, const std::string& payload, const std::string& file);

}  // namespace record
