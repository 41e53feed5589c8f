// PNG encoding with libpng at fixed settings (zlib level, strategy, filter, no timestamps or text
// chunks), so identical images always give identical bytes.
#pragma once
#include <string>

#include "replay/render.hpp"

namespace replay {

// Opaque images (every alpha 255, as the renderer produces) are written as 8-bit RGB, others as
// RGBA. Throws std::runtime_error on a malformed image or a libpng failure.
std::string encode_png(const Image& img);
// Writes encode_png(img) to path (via a temporary file and rename, so a reader never sees half a
// file). Throws std::runtime_error naming the path on failure.
void write_png(const std::string& path, const Image& img);
// Decodes an 8-bit RGB or RGBA PNG (as written above) back to RGBA; for tests and comparisons.
Image decode_png(const std::string& bytes);

}  // namespace replay
