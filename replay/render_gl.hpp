// Internal to the renderer (not a public header): the seam between a context backend
// (render_osmesa.cpp, render_egl.cpp) and the shared GL drawing code (render_gl.cpp).
#pragma once
#include <memory>
#include <string>

#include "replay/render.hpp"

namespace replay::detail {

using GlProc = void (*)();

// A current-able OpenGL 3.3+ core context with no default framebuffer needed (we draw to an FBO).
class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual Backend backend() const = 0;
  virtual void make_current() = 0;  // throws std::runtime_error on failure
  virtual void release() = 0;       // make no context current on this thread
  virtual GlProc proc(const char* name) = 0;  // nullptr if unknown
};

// Each throws std::runtime_error with "<Backend>: what failed".
std::unique_ptr<GlContext> create_osmesa_context(int w, int h);
std::unique_ptr<GlContext> create_egl_context();

// The drawing code (render_gl.cpp) also implements replay::Renderer on top of these.

}  // namespace replay::detail
