#include "record/checkpoint_codec.hpp"

#include <zlib.h>

#include <stdexcept>

#include "sim/error.hpp"
#include "sim/hash.hpp"

namespace record {

namespace {

// Largest decoded checkpoint a reader accepts: far above any real state (~0.2 MB for the default
// scene), low enough that a forged size cannot make the reader allocate without bound.
constexpr uint64_t kMaxDecodedSize = uint64_t{1} << 30;
constexpr int kZlibLevel = 6;

std::string deflate_bytes(std::string_view in) {
  uLongf n = compressBound(static_cast<uLong>(in.size()));
  std::string out(n, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()),
                           static_cast<uLong>(in.size()), kZlibLevel);
  if (rc != Z_OK) throw std::runtime_error("zlib compress2 failed: " + std::to_string(rc));
  out.resize(n);
  return out;
}

std::string inflate_bytes(std::string_view in, uint64_t size, const std::string& file, const std::string& field) {
  std::string out(size, '\0');
  uLongf n = static_cast<uLongf>(size);
  uLong src = static_cast<uLong>(in.size());
  const int rc = uncompress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()), &src);
  if (rc == Z_BUF_ERROR && n == size)
    throw sim::InputError(file, field, "zlib stream decodes to more than the recorded size " + std::to_string(size));
  if (rc != Z_OK)
    throw sim::InputError(file, field,
                          std::string("corrupt zlib stream (") + (rc == Z_DATA_ERROR ? "data error" : zError(rc)) + ")");
  if (n != size || src != in.size())
    throw sim::InputError(file, field,
                          "zlib stream decodes to " + std::to_string(n) + " bytes, recorded size is " +
                              std::to_string(size));
  return out;
}

void xor_into(std::string& a, const std::string& b) {
  for (size_t i = 0; i < a.size(); ++i) a[i] = static_cast<char>(a[i] ^ b[i]);
}

}  // namespace

std::string shuffle8(std::string_view in) {
  const size_t words = in.size() / 8;
  std::string out(in.size(), '\0');
  for (size_t lane = 0; lane < 8; ++lane)
    for (size_t w = 0; w < words; ++w) out[lane * words + w] = in[w * 8 + lane];
  for (size_t i = words * 8; i < in.size(); ++i) out[i] = in[i];
  return out;
}

std::string unshuffle8(std::string_view in) {
  const size_t words = in.size() / 8;
  std::string out(in.size(), '\0');
  for (size_t lane = 0; lane < 8; ++lane)
    for (size_t w = 0; w < words; ++w) out[w * 8 + lane] = in[lane * words + w];
  for (size_t i = words * 8; i < in.size(); ++i) out[i] = in[i];
  return out;
}

uint64_t bytes_digest(std::string_view bytes) {
  sim::Hasher h;
  h.bytes(bytes);
  return h.digest();
}

std::string encode_checkpoint(std::string_view encoding, std::string_view bytes, const std::string* base) {
  if (encoding == kEncRaw) return std::string(bytes);
  if (encoding == kEncZlib) return deflate_bytes(bytes);
  if (encoding == kEncShuffleZlib) return deflate_bytes(shuffle8(bytes));
  if (encoding == kEncXorShuffleZlib) {
    if (!base || base->size() != bytes.size())
      throw std::invalid_argument("checkpoint encoding xor+shuffle8+zlib needs a base of the same length");
    std::string d(bytes);
    xor_into(d, *base);
    return deflate_bytes(shuffle8(d));
  }
  throw std::invalid_argument("unknown checkpoint encoding '" + std::string(encoding) + "'");
}

std::string decode_checkpoint(std::string_view encoding, std::string_view stored, uint64_t size,
                              const std::string* base, const std::string& file, const std::string& field) {
  if (size > kMaxDecodedSize)
    throw sim::InputError(file, field, "recorded size " + std::to_string(size) + " bytes is implausibly large");
  if (encoding == kEncRaw) {
    if (stored.size() != size)
      throw sim::InputError(file, field,
                            "raw state has " + std::to_string(stored.size()) + " bytes, recorded size is " +
                                std::to_string(size));
    return std::string(stored);
  }
  if (encoding == kEncZlib) return inflate_bytes(stored, size, file, field);
  if (encoding == kEncShuffleZlib) return unshuffle8(inflate_bytes(stored, size, file, field));
  if (encoding == kEncXorShuffleZlib) {
    if (!base) throw sim::InputError(file, field, "encoding xor+shuffle8+zlib without a base checkpoint");
    if (base->size() != size)
      throw sim::InputError(file, field,
                            "base checkpoint has " + std::to_string(base->size()) + " bytes, this one " +
                                std::to_string(size));
    std::string d = unshuffle8(inflate_bytes(stored, size, file, field));
    xor_into(d, *base);
    return d;
  }
  throw sim::InputError(file, field,
                        "unknown checkpoint encoding '" + std::string(encoding) +
                            "' (known: raw, zlib, shuffle8+zlib, xor+shuffle8+zlib)");
}

}  // namespace record
