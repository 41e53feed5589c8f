// SHA-256 (FIPS 180-4) for the session digests of score files.
#pragma once
#include <string>
#include <string_view>

namespace scoring {
std::string sha256_hex(std::string_view data);
// Of a file's bytes; throws sim::InputError when it cannot be read.
std::string sha256_file_hex(const std::string& path);
}  // namespace scoring
