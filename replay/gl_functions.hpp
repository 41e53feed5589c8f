// The OpenGL 3.3 core entry points the renderer uses, loaded through the backend's GetProcAddress
// into a function table (no link against libGL). Internal to replay/.
#pragma once
#include <GL/glcorearb.h>

#include <stdexcept>
#include <string>

#include "replay/render_gl.hpp"

namespace replay::detail {

#define STAPLESIM_GL_FUNCS(X)                                                     \
  X(PFNGLGETSTRINGPROC, GetString)                                                \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                                            \
  X(PFNGLGETERRORPROC, GetError)                                                  \
  X(PFNGLVIEWPORTPROC, Viewport)                                                  \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                              \
  X(PFNGLCLEARDEPTHPROC, ClearDepth)                                              \
  X(PFNGLCLEARPROC, Clear)                                                        \
  X(PFNGLENABLEPROC, Enable)                                                      \
  X(PFNGLDISABLEPROC, Disable)                                                    \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                                                \
  X(PFNGLDEPTHMASKPROC, DepthMask)                                                \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                              \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                            \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                              \
  X(PFNGLDRAWBUFFERPROC, DrawBuffer)                                              \
  X(PFNGLFINISHPROC, Finish)                                                      \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                                    \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                                    \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)                    \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                      \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                              \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                                  \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                                  \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample)      \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                            \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                                    \
  X(PFNGLCREATESHADERPROC, CreateShader)                                          \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                          \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                        \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                            \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                                  \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                          \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                        \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                          \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                            \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                          \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                                \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                        \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                              \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                              \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                                  \
  X(PFNGLUNIFORM3FVPROC, Uniform3fv)                                              \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                                                \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                                \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                                \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                                    \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                                    \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                              \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                              \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                              \
  X(PFNGLBUFFERDATAPROC, BufferData)                                              \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                        \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                            \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)                    \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                                          \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)

struct Gl {
#define X(type, name) type name = nullptr;
  STAPLESIM_GL_FUNCS(X)
#undef X
  void load(detail::GlContext& ctx, const char* backend_name) {
#define X(type, name)                                                                                  \
  name = reinterpret_cast<type>(ctx.proc("gl" #name));                                                 \
  if (!name) throw std::runtime_error(std::string(backend_name) + ": GetProcAddress found no gl" #name);
    STAPLESIM_GL_FUNCS(X)
#undef X
  }
};

}  // namespace replay::detail
