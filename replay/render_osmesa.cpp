// OSMesa backend: an OpenGL core-profile context on llvmpipe without any window system.
// We never draw into OSMesa's own colour buffer (the GL code renders to an FBO), but
// OSMesaMakeCurrent needs one, so a small RGBA buffer is kept alive with the context.
#include <GL/osmesa.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "replay/render_gl.hpp"

namespace replay::detail {
namespace {

constexpr unsigned kGlUnsignedByte = 0x1401;  // GL_UNSIGNED_BYTE, without pulling in GL headers

class OsmesaContext final : public GlContext {
 public:
  OsmesaContext(int w, int h) : w_(w), h_(h), buffer_(static_cast<size_t>(w) * h * 4) {
    // Newest first: Mesa returns the highest version it supports for a requested minimum anyway,
    // but some builds refuse a request they cannot meet exactly, so step down to 3.3.
    const int versions[][2] = {{4, 5}, {4, 3}, {4, 1}, {3, 3}};
    for (const auto& v : versions) {
      const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
                             OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                             OSMESA_CONTEXT_MAJOR_VERSION, v[0], OSMESA_CONTEXT_MINOR_VERSION, v[1], 0};
      ctx_ = OSMesaCreateContextAttribs(attribs, nullptr);
      if (ctx_) break;
    }
    if (!ctx_) throw std::runtime_error("OSMesa: could not create a 3.3 core context (OSMesaCreateContextAttribs failed)");
    make_current();
  }
  ~OsmesaContext() override {
    if (OSMesaGetCurrentContext() == ctx_) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(ctx_);
  }
  Backend backend() const override { return Backend::OSMesa; }
  void make_current() override {
    if (!OSMesaMakeCurrent(ctx_, buffer_.data(), kGlUnsignedByte, w_, h_))
      throw std::runtime_error("OSMesa: OSMesaMakeCurrent failed for a " + std::to_string(w_) + "x" +
                               std::to_string(h_) + " buffer");
  }
  void release() override { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }
  GlProc proc(const char* name) override { return reinterpret_cast<GlProc>(OSMesaGetProcAddress(name)); }

 private:
  int w_, h_;
  std::vector<unsigned char> buffer_;
  OSMesaContext ctx_ = nullptr;
};

}  // namespace

std::unique_ptr<GlContext> create_osmesa_context(int w, int h) { return std::make_unique<OsmesaContext>(w, h); }

}  // namespace replay::detail
