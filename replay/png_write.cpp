// libpng at fixed settings: zlib level 2, default strategy, the single "Sub" filter, no time or
// text chunks. Same image + same libpng/zlib => same bytes. Chosen by measurement on a 640x480
// replay frame (two tubes on a gridded table): level 2 + Sub encodes in ~5 ms to ~138 KB, where
// level 6 with adaptive filtering takes ~23 ms for ~116 KB and level 3 + Sub ~7 ms for ~124 KB.
//
// libpng reports errors with longjmp; the setjmp frames below hold only trivially destructible
// locals, and the C++ objects they fill are owned by the callers, which throw afterwards.
#include "replay/png_write.hpp"

#include <png.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace replay {
namespace {

struct IoState {
  std::string* out = nullptr;        // encoding
  const std::string* in = nullptr;   // decoding
  size_t pos = 0;
  char error[256] = {0};
};

void on_error(png_structp png, png_const_charp msg) {
  auto* st = static_cast<IoState*>(png_get_error_ptr(png));
  std::snprintf(st->error, sizeof st->error, "%s", msg ? msg : "unknown libpng error");
  png_longjmp(png, 1);
}
void on_warning(png_structp, png_const_charp) {}

void on_write(png_structp png, png_bytep data, png_size_t n) {
  static_cast<IoState*>(png_get_io_ptr(png))->out->append(reinterpret_cast<const char*>(data), n);
}
void on_flush(png_structp) {}

void on_read(png_structp png, png_bytep data, png_size_t n) {
  auto* st = static_cast<IoState*>(png_get_io_ptr(png));
  if (st->in->size() - st->pos < n) png_error(png, "unexpected end of data");
  std::memcpy(data, st->in->data() + st->pos, n);
  st->pos += n;
}

bool encode_rows(IoState* st, int w, int h, bool rgb, png_bytep* rows) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, st, on_error, on_warning);
  if (!png) {
    std::snprintf(st->error, sizeof st->error, "png_create_write_struct failed");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(st->error, sizeof st->error, "png_create_info_struct failed");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, st, on_write, on_flush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(w), static_cast<png_uint_32>(h), 8,
               rgb ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE,
               PNG_FILTER_TYPE_BASE);
  png_set_compression_level(png, 2);
  png_set_compression_mem_level(png, 8);
  png_set_compression_strategy(png, 0 /* Z_DEFAULT_STRATEGY */);
  png_set_compression_window_bits(png, 15);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

bool decode_rows(IoState* st, Image* img) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, st, on_error, on_warning);
  if (!png) {
    std::snprintf(st->error, sizeof st->error, "png_create_read_struct failed");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(st->error, sizeof st->error, "png_create_info_struct failed");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, st, on_read);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int depth = png_get_bit_depth(png, info), type = png_get_color_type(png, info);
  if (depth != 8 || (type != PNG_COLOR_TYPE_RGB && type != PNG_COLOR_TYPE_RGBA) || w == 0 || h == 0 || w > 16384 || h > 16384)
    png_error(png, "expected an 8-bit RGB or RGBA image of at most 16384x16384");
  if (type == PNG_COLOR_TYPE_RGB) png_set_add_alpha(png, 0xFF, PNG_FILLER_AFTER);
  png_read_update_info(png, info);
  img->w = static_cast<int>(w);
  img->h = static_cast<int>(h);
  img->rgba.resize(static_cast<size_t>(w) * h * 4);  // cannot throw in practice for <= 1 GiB
  for (png_uint_32 y = 0; y < h; ++y) png_read_row(png, &img->rgba[static_cast<size_t>(y) * w * 4], nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

}  // namespace

std::string encode_png(const Image& img) {
  if (img.w <= 0 || img.h <= 0 || img.rgba.size() != static_cast<size_t>(img.w) * img.h * 4)
    throw std::runtime_error("encode_png: image " + std::to_string(img.w) + "x" + std::to_string(img.h) + " with " +
                             std::to_string(img.rgba.size()) + " bytes is malformed (expected w*h*4)");
  bool opaque = true;
  for (size_t i = 3; i < img.rgba.size() && opaque; i += 4) opaque = img.rgba[i] == 255;
  std::vector<uint8_t> rgb;
  std::vector<png_bytep> rows(static_cast<size_t>(img.h));
  if (opaque) {
    rgb.resize(static_cast<size_t>(img.w) * img.h * 3);
    for (size_t i = 0, j = 0; i < img.rgba.size(); i += 4, j += 3) {
      rgb[j] = img.rgba[i];
      rgb[j + 1] = img.rgba[i + 1];
      rgb[j + 2] = img.rgba[i + 2];
    }
    for (int y = 0; y < img.h; ++y) rows[y] = &rgb[static_cast<size_t>(y) * img.w * 3];
  } else {
    for (int y = 0; y < img.h; ++y) rows[y] = const_cast<png_bytep>(&img.rgba[static_cast<size_t>(y) * img.w * 4]);
  }
  std::string out;
  out.reserve(img.rgba.size() / 4);
  IoState st;
  st.out = &out;
  if (!encode_rows(&st, img.w, img.h, opaque, rows.data())) throw std::runtime_error(std::string("encode_png: libpng: ") + st.error);
  return out;
}

void write_png(const std::string& path, const Image& img) {
  const std::string bytes = encode_png(img);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("write_png: cannot open '" + tmp + "' for writing");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.close();
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error("write_png: writing '" + tmp + "' failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("write_png: cannot rename '" + tmp + "' to '" + path + "': " + why);
  }
}

Image decode_png(const std::string& bytes) {
  if (bytes.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0)
    throw std::runtime_error("decode_png: not a PNG (bad signature)");
  Image img;
  IoState st;
  st.in = &bytes;
  if (!decode_rows(&st, &img)) throw std::runtime_error(std::string("decode_png: libpng: ") + st.error);
  return img;
}

}  // namespace replay
