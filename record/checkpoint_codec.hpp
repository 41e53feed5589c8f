// Checkpoint encodings (schemas/session.sql, table checkpoints). The serialised state is opaque
// bytes here; the encodings only assume that most of it is 8-byte words (doubles, counts) and that
// much of it (the topology) repeats from one checkpoint to the next.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>

namespace record {

inline constexpr std::string_view kEncRaw = "raw";
inline constexpr std::string_view kEncZlib = "zlib";
inline constexpr std::string_view kEncShuffleZlib = "shuffle8+zlib";
inline constexpr std::string_view kEncXorShuffleZlib = "xor+shuffle8+zlib";

// Encodes `bytes`; `base` (the decoded bytes of the base checkpoint) is required by, and only used
// by, kEncXorShuffleZlib and must have the same length as `bytes`. Throws std::invalid_argument for
// an unknown encoding or a missing/mismatched base.
std::string encode_checkpoint(std::string_view encoding, std::string_view bytes, const std::string* base = nullptr);

// Decodes what encode_checkpoint produced. `size` is the decoded length recorded beside it. Bad
// input (unknown encoding, corrupt stream, wrong length, missing base) throws sim::InputError(file,
// field, ...).
std::string decode_checkpoint(std::string_view encoding, std::string_view stored, uint64_t size,
                              const std::string* base, const std::string& file, const std::string& field);

// Regroups bytes by their position within 8-byte words (all bytes 0, then all bytes 1, ...); a
// trailing partial word is kept at the end. unshuffle8 is the inverse.
std::string shuffle8(std::string_view bytes);
std::string unshuffle8(std::string_view bytes);

// 64-bit digest of a byte string (sim::Hasher), stored beside checkpoints and meshes.
uint64_t bytes_digest(std::string_view bytes);

}  // namespace record
