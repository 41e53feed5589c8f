// EGL backend: Mesa's surfaceless platform (EGL_MESA_platform_surfaceless), desktop OpenGL API,
// a core-profile context via EGL_KHR_create_context, no surface at all (EGL_KHR_surfaceless_context):
// the GL code renders into its own FBO.
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "replay/render_gl.hpp"

namespace replay::detail {
namespace {

std::string egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    default: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "0x%04X", static_cast<unsigned>(e));
      return buf;
    }
  }
}

bool has_extension(const char* list, const char* ext) {
  if (!list) return false;
  const size_t n = std::strlen(ext);
  for (const char* p = list; (p = std::strstr(p, ext)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error("EGL: " + what + " (" + egl_error_name(eglGetError()) + ")");
}

class EglContext final : public GlContext {
 public:
  EglContext() {
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!has_extension(client, "EGL_MESA_platform_surfaceless"))
      throw std::runtime_error(std::string("EGL: the client does not offer EGL_MESA_platform_surfaceless "
                                           "(client extensions: ") + (client ? client : "none") + ")");
    auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!get_display) fail("eglGetPlatformDisplayEXT is missing");
    dpy_ = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (dpy_ == EGL_NO_DISPLAY) fail("no surfaceless display");
    EGLint major = 0, minor = 0;
    if (!eglInitialize(dpy_, &major, &minor)) fail("eglInitialize on the surfaceless display failed");
    initialized_ = true;
    const char* ext = eglQueryString(dpy_, EGL_EXTENSIONS);
    if (!has_extension(ext, "EGL_KHR_create_context") && !(major > 1 || minor >= 5))
      throw std::runtime_error("EGL: neither EGL 1.5 nor EGL_KHR_create_context: no core profile possible");
    if (!has_extension(ext, "EGL_KHR_surfaceless_context"))
      throw std::runtime_error("EGL: EGL_KHR_surfaceless_context is missing");
    if (!eglBindAPI(EGL_OPENGL_API)) fail("eglBindAPI(EGL_OPENGL_API) failed");

    EGLConfig cfg = nullptr;
    const bool configless = has_extension(ext, "EGL_KHR_no_config_context") || has_extension(ext, "EGL_MESA_configless_context");
    if (!configless) {
      const EGLint cattr[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0, EGL_NONE};
      EGLint n = 0;
      if (!eglChooseConfig(dpy_, cattr, &cfg, 1, &n) || n < 1) fail("no config with EGL_OPENGL_BIT");
    }
    const int versions[][2] = {{4, 5}, {4, 3}, {4, 1}, {3, 3}};
    for (const auto& v : versions) {
      const EGLint attr[] = {EGL_CONTEXT_MAJOR_VERSION_KHR, v[0], EGL_CONTEXT_MINOR_VERSION_KHR, v[1],
                             EGL_CONTEXT_OPENGL_PROFILE_MASK_KHR, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT_KHR,
                             EGL_NONE};
      ctx_ = eglCreateContext(dpy_, configless ? EGL_NO_CONFIG_KHR : cfg, EGL_NO_CONTEXT, attr);
      if (ctx_ != EGL_NO_CONTEXT) break;
    }
    if (ctx_ == EGL_NO_CONTEXT) fail("could not create a 3.3 core context");
    make_current();
  }
  ~EglContext() override {
    if (ctx_ != EGL_NO_CONTEXT) {
      if (eglGetCurrentContext() == ctx_) eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(dpy_, ctx_);
    }
    // The surfaceless display is shared by every EglContext of the process (EGL returns the same
    // handle) and eglTerminate would pull it from under the others, so it is left initialised;
    // Mesa reclaims it at exit.
    (void)initialized_;
  }
  Backend backend() const override { return Backend::Egl; }
  void make_current() override {
    // The bound API is per thread; bind ours again in case other code on this thread chose GLES.
    if (!eglBindAPI(EGL_OPENGL_API)) fail("eglBindAPI(EGL_OPENGL_API) failed");
    if (!eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx_)) fail("eglMakeCurrent (surfaceless) failed");
  }
  void release() override { eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT); }
  GlProc proc(const char* name) override { return reinterpret_cast<GlProc>(eglGetProcAddress(name)); }

 private:
  EGLDisplay dpy_ = EGL_NO_DISPLAY;
  EGLContext ctx_ = EGL_NO_CONTEXT;
  bool initialized_ = false;
};

}  // namespace

std::unique_ptr<GlContext> create_egl_context() { return std::make_unique<EglContext>(); }

}  // namespace replay::detail
