// Reading an input file whole (scene, trajectory, mesh), safely: only a regular file is opened (a
// FIFO would block forever, /dev/zero never ends), its size is checked against a budget before
// anything is allocated, and every failure names the file.
#pragma once
#include <cstdint>
#include <string>

namespace sim {

// Throws InputError(path, "", ...) when the path does not exist, is not a regular file (directory,
// FIFO, device, socket), is larger than max_bytes, or cannot be read; `what` names the kind of
// file in the message ("scene", "mesh", "trajectory").
std::string read_input_file(const std::string& path, int64_t max_bytes, const char* what);

// Throws the same errors without reading (for streams opened by the caller).
void check_input_file(const std::string& path, int64_t max_bytes, const char* what);

}  // namespace sim
