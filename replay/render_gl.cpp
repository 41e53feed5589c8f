// Shared OpenGL 3.3 core drawing code for every backend, and replay::Renderer itself.
// Entry points are loaded through the backend's GetProcAddress into a function table (no libGL).
// Pipeline per frame: CPU smooth normals -> stream VBO/IBO per mesh -> MSAA FBO -> resolve blit
// -> glReadPixels -> flip to top-down rows -> CPU text overlay.
#include <GL/glcorearb.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "replay/render.hpp"
#include "replay/render_gl.hpp"

namespace replay {

// ---------------------------------------------------------------------------------------------
// GL function table
// ---------------------------------------------------------------------------------------------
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

namespace {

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

const char* backend_label(Backend b) { return b == Backend::Egl ? "EGL" : b == Backend::OSMesa ? "OSMesa" : "auto"; }

// ---------------------------------------------------------------------------------------------
// Shaders
// ---------------------------------------------------------------------------------------------
const char* kMeshVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
uniform mat4 u_viewproj;
out vec3 v_pos;
out vec3 v_nrm;
void main() {
  v_pos = a_pos;
  v_nrm = a_nrm;
  gl_Position = u_viewproj * vec4(a_pos, 1.0);
}
)";

// Lights are fixed relative to the camera (key from upper left, fill from the right, a hemisphere
// ambient), so any camera gives a readable picture. Two-sided: a back face (the inside of an open
// tube) flips its normal and is darkened a little as a cavity.
const char* kMeshFs = R"(#version 330 core
in vec3 v_pos;
in vec3 v_nrm;
uniform vec3 u_eye;
uniform vec3 u_color;
uniform int u_material;   // 0 tissue, 1 metal, 2 table, 3 highlight
uniform vec3 u_key;       // unit vectors toward the lights, world space
uniform vec3 u_fill;
uniform vec3 u_up;        // camera up (world), for the hemisphere ambient
out vec4 o_color;

vec3 wrap3(float ndl, vec3 w) { return clamp((vec3(ndl) + w) / (vec3(1.0) + w), 0.0, 1.0); }

void main() {
  vec3 n = normalize(v_nrm);
  vec3 V = normalize(u_eye - v_pos);
  float cavity = 1.0;
  if (!gl_FrontFacing) { n = -n; cavity = 0.72; }
  float hemi = 0.5 + 0.5 * dot(n, u_up);
  float ndk = dot(n, u_key);
  float ndf = dot(n, u_fill);
  vec3 Hk = normalize(u_key + V);
  vec3 Hf = normalize(u_fill + V);
  vec3 c;
  if (u_material == 0) {
    // Tissue: per-channel wrap (red light scatters further under the surface), a red-shifted
    // terminator band, moist soft specular and a faint rim sheen.
    vec3 diff = 0.80 * wrap3(ndk, vec3(0.55, 0.30, 0.25)) + 0.30 * wrap3(ndf, vec3(0.45, 0.25, 0.2));
    float band = clamp(1.0 - abs(ndk), 0.0, 1.0);
    vec3 sss = vec3(0.22, 0.04, 0.03) * band * band;
    vec3 amb = mix(vec3(0.10, 0.06, 0.06), vec3(0.20, 0.16, 0.16), hemi);
    float spec = 0.30 * pow(max(dot(n, Hk), 0.0), 48.0) * step(0.0, ndk)
               + 0.08 * pow(max(dot(n, Hf), 0.0), 24.0) * step(0.0, ndf);
    float rim = 0.10 * pow(1.0 - max(dot(n, V), 0.0), 3.0);
    c = (u_color * (diff + amb) + sss) * cavity + vec3(spec + rim) * cavity;
  } else if (u_material == 1) {
    // Metal: little diffuse, sharp bright highlights, a sky/floor gradient in the reflection.
    vec3 R = reflect(-V, n);
    float env = 0.5 + 0.5 * dot(R, u_up);
    vec3 envc = mix(vec3(0.10, 0.10, 0.11), vec3(0.85, 0.87, 0.90), env * env);
    float spec = 1.10 * pow(max(dot(n, Hk), 0.0), 90.0) + 0.35 * pow(max(dot(n, Hf), 0.0), 40.0);
    c = u_color * (0.22 * max(ndk, 0.0) + 0.10 * max(ndf, 0.0) + 0.06) + 0.45 * envc * u_color + vec3(spec);
    c *= cavity;
  } else if (u_material == 2) {
    // Table: matte, with a faint 10 mm grid in the plane's two dominant world axes.
    vec3 an = abs(n);
    vec2 uv = an.z >= an.x && an.z >= an.y ? v_pos.xy : (an.y >= an.x ? v_pos.xz : v_pos.yz);
    vec2 g = abs(fract(uv / 0.01 + 0.5) - 0.5) / max(fwidth(uv / 0.01), vec2(1e-6));
    float line = 1.0 - clamp(min(g.x, g.y), 0.0, 1.0);
    float diff = 0.70 * max(ndk, 0.0) + 0.25 * max(ndf, 0.0) + 0.25 * hemi;
    c = u_color * diff * (1.0 - 0.18 * line);
  } else {
    c = u_color * (0.85 + 0.15 * max(ndk, 0.0));
  }
  o_color = vec4(clamp(c, 0.0, 1.0), 1.0);
}
)";

const char* kLineVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
uniform mat4 u_viewproj;
void main() { gl_Position = u_viewproj * vec4(a_pos, 1.0); }
)";

// Expands each segment to a screen-space quad of u_width pixels, extended by half the width at
// both ends so consecutive segments of a polyline overlap at the joints. Segments with an end
// behind the eye are dropped (no near-plane clipping of lines).
const char* kLineGs = R"(#version 330 core
layout(lines) in;
layout(triangle_strip, max_vertices = 4) out;
uniform vec2 u_viewport;
uniform float u_width;
void main() {
  vec4 c0 = gl_in[0].gl_Position;
  vec4 c1 = gl_in[1].gl_Position;
  if (c0.w <= 0.0 || c1.w <= 0.0) return;
  vec2 s0 = c0.xy / c0.w * 0.5 * u_viewport;
  vec2 s1 = c1.xy / c1.w * 0.5 * u_viewport;
  vec2 d = s1 - s0;
  float len = length(d);
  d = len > 1e-6 ? d / len : vec2(1.0, 0.0);
  vec2 nrm = vec2(-d.y, d.x);
  float hw = 0.5 * u_width;
  vec2 toNdc = 2.0 / u_viewport;
  vec2 a0 = (s0 - d * hw) * toNdc, a1 = (s1 + d * hw) * toNdc;
  vec2 off = nrm * hw * toNdc;
  float z0 = c0.z / c0.w, z1 = c1.z / c1.w;
  gl_Position = vec4(a0 - off, z0, 1.0); EmitVertex();
  gl_Position = vec4(a0 + off, z0, 1.0); EmitVertex();
  gl_Position = vec4(a1 - off, z1, 1.0); EmitVertex();
  gl_Position = vec4(a1 + off, z1, 1.0); EmitVertex();
  EndPrimitive();
}
)";

const char* kLineFs = R"(#version 330 core
uniform vec3 u_color;
out vec4 o_color;
void main() { o_color = vec4(u_color, 1.0); }
)";

// ---------------------------------------------------------------------------------------------
// Camera math (double on the CPU, uploaded as float; column-major like GL)
// ---------------------------------------------------------------------------------------------
using Mat4 = std::array<double, 16>;  // m[col * 4 + row]

Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + rr] * b[c * 4 + k];
      r[c * 4 + rr] = s;
    }
  return r;
}

struct CameraBasis {
  sim::Vec3 f, s, u;  // forward, right, up (orthonormal)
};

CameraBasis basis(const Camera& cam) {
  const sim::Vec3 f = sim::normalized(cam.target - cam.eye);
  sim::Vec3 s = sim::cross(f, cam.up);
  if (sim::norm(s) < 1e-12) throw std::invalid_argument("render: camera up is parallel to the view direction");
  s = sim::normalized(s);
  return {f, s, sim::cross(s, f)};
}

Mat4 look_at(const Camera& cam, const CameraBasis& b) {
  const auto& [f, s, u] = b;
  return {s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
          -sim::dot(s, cam.eye), -sim::dot(u, cam.eye), sim::dot(f, cam.eye), 1};
}

Mat4 perspective(double fov_y_deg, double aspect, double n, double fa) {
  const double t = 1.0 / std::tan(fov_y_deg * 3.14159265358979323846 / 360.0);
  Mat4 m{};
  m[0] = t / aspect;
  m[5] = t;
  m[10] = (fa + n) / (n - fa);
  m[11] = -1;
  m[14] = 2 * fa * n / (n - fa);
  return m;
}

// ---------------------------------------------------------------------------------------------
// GL helpers
// ---------------------------------------------------------------------------------------------
GLuint compile(const Gl& gl, GLenum type, const char* src, const char* what) {
  GLuint sh = gl.CreateShader(type);
  gl.ShaderSource(sh, 1, &src, nullptr);
  gl.CompileShader(sh);
  GLint ok = 0;
  gl.GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    gl.GetShaderInfoLog(sh, sizeof log, nullptr, log);
    gl.DeleteShader(sh);
    throw std::runtime_error(std::string("render: compiling the ") + what + " shader failed: " + log);
  }
  return sh;
}

GLuint link(const Gl& gl, const char* vs, const char* gs, const char* fs, const char* what) {
  GLuint p = gl.CreateProgram();
  GLuint shaders[3] = {compile(gl, GL_VERTEX_SHADER, vs, what), gs ? compile(gl, GL_GEOMETRY_SHADER, gs, what) : 0,
                       compile(gl, GL_FRAGMENT_SHADER, fs, what)};
  for (GLuint s : shaders)
    if (s) gl.AttachShader(p, s);
  gl.LinkProgram(p);
  for (GLuint s : shaders)
    if (s) gl.DeleteShader(s);
  GLint ok = 0;
  gl.GetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    gl.GetProgramInfoLog(p, sizeof log, nullptr, log);
    gl.DeleteProgram(p);
    throw std::runtime_error(std::string("render: linking the ") + what + " program failed: " + log);
  }
  return p;
}

struct MeshBuffers {
  GLuint vao = 0, vbo = 0, ibo = 0;
};

void check_finite(const sim::Vec3& p, const char* what, size_t i, size_t k) {
  if (!sim::finite(p))
    throw std::invalid_argument("render: " + std::string(what) + " " + std::to_string(i) + " has a non-finite point at index " +
                                std::to_string(k));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Renderer
// ---------------------------------------------------------------------------------------------
struct Renderer::Impl {
  std::unique_ptr<detail::GlContext> ctx;
  Gl gl;
  Backend backend = Backend::Auto;
  int w = 0, h = 0, samples = 1;
  std::string description;
  GLuint fbo_ms = 0, rb_color_ms = 0, rb_depth_ms = 0;  // multisampled target (samples > 1)
  GLuint fbo = 0, rb_color = 0, rb_depth = 0;           // single-sample target, read back
  GLuint prog_mesh = 0, prog_line = 0;
  GLint um_viewproj = -1, um_eye = -1, um_color = -1, um_material = -1, um_key = -1, um_fill = -1, um_up = -1;
  GLint ul_viewproj = -1, ul_viewport = -1, ul_width = -1, ul_color = -1;
  std::vector<MeshBuffers> mesh_bufs;
  MeshBuffers line_buf;
  // Scratch, kept to avoid reallocating every frame.
  std::vector<sim::Vec3> normals;
  std::vector<float> verts;
  std::vector<float> line_verts;
  std::vector<uint8_t> readback;
  std::vector<size_t> draw_order;

  Impl(std::unique_ptr<detail::GlContext> c, int w_, int h_, int want_samples) : ctx(std::move(c)), w(w_), h(h_) {
    backend = ctx->backend();
    const char* name = backend_label(backend);
    ctx->make_current();
    gl.load(*ctx, name);
    const auto str = [&](GLenum e) {
      const GLubyte* s = gl.GetString(e);
      return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
    };
    description = std::string(name) + ": " + str(GL_VERSION) + " / " + str(GL_RENDERER);
    GLint major = 0, minor = 0, profile = 0;
    gl.GetIntegerv(GL_MAJOR_VERSION, &major);
    gl.GetIntegerv(GL_MINOR_VERSION, &minor);
    gl.GetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    if (major * 10 + minor < 33 || !(profile & GL_CONTEXT_CORE_PROFILE_BIT))
      throw std::runtime_error(std::string(name) + ": could not create a 3.3 core context (got " + description + ")");

    GLint max_samples = 1, max_rb = 0;
    gl.GetIntegerv(GL_MAX_SAMPLES, &max_samples);
    gl.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
    if (w > max_rb || h > max_rb)
      throw std::runtime_error(std::string(name) + ": image " + std::to_string(w) + "x" + std::to_string(h) +
                               " exceeds GL_MAX_RENDERBUFFER_SIZE " + std::to_string(max_rb));
    samples = std::clamp(want_samples, 1, std::max(1, static_cast<int>(max_samples)));

    const auto make_target = [&](GLuint& fb, GLuint& col, GLuint& dep, int ns) {
      gl.GenFramebuffers(1, &fb);
      gl.BindFramebuffer(GL_FRAMEBUFFER, fb);
      gl.GenRenderbuffers(1, &col);
      gl.BindRenderbuffer(GL_RENDERBUFFER, col);
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, ns, GL_RGBA8, w, h);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, col);
      gl.GenRenderbuffers(1, &dep);
      gl.BindRenderbuffer(GL_RENDERBUFFER, dep);
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, ns, GL_DEPTH_COMPONENT24, w, h);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, dep);
      const GLenum st = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
      if (st != GL_FRAMEBUFFER_COMPLETE)
        throw std::runtime_error(std::string(name) + ": framebuffer with " + std::to_string(ns) +
                                 " samples is incomplete (status " + std::to_string(st) + ")");
    };
    make_target(fbo, rb_color, rb_depth, 0);
    if (samples > 1) make_target(fbo_ms, rb_color_ms, rb_depth_ms, samples);

    prog_mesh = link(gl, kMeshVs, nullptr, kMeshFs, "mesh");
    prog_line = link(gl, kLineVs, kLineGs, kLineFs, "line");
    um_viewproj = gl.GetUniformLocation(prog_mesh, "u_viewproj");
    um_eye = gl.GetUniformLocation(prog_mesh, "u_eye");
    um_color = gl.GetUniformLocation(prog_mesh, "u_color");
    um_material = gl.GetUniformLocation(prog_mesh, "u_material");
    um_key = gl.GetUniformLocation(prog_mesh, "u_key");
    um_fill = gl.GetUniformLocation(prog_mesh, "u_fill");
    um_up = gl.GetUniformLocation(prog_mesh, "u_up");
    ul_viewproj = gl.GetUniformLocation(prog_line, "u_viewproj");
    ul_viewport = gl.GetUniformLocation(prog_line, "u_viewport");
    ul_width = gl.GetUniformLocation(prog_line, "u_width");
    ul_color = gl.GetUniformLocation(prog_line, "u_color");
    line_buf = make_buffers(false);
    if (const GLenum e = gl.GetError(); e != GL_NO_ERROR)
      throw std::runtime_error(std::string(name) + ": GL error " + std::to_string(e) + " while setting up the renderer");
  }

  ~Impl() {
    try {
      ctx->make_current();
    } catch (...) {
      return;  // the context is gone; its objects went with it
    }
    for (auto& b : mesh_bufs) free_buffers(b);
    free_buffers(line_buf);
    gl.DeleteProgram(prog_mesh);
    gl.DeleteProgram(prog_line);
    const GLuint fbs[] = {fbo, fbo_ms};
    const GLuint rbs[] = {rb_color, rb_depth, rb_color_ms, rb_depth_ms};
    gl.DeleteFramebuffers(2, fbs);
    gl.DeleteRenderbuffers(4, rbs);
    ctx->release();
  }

  MeshBuffers make_buffers(bool with_normals) {
    MeshBuffers b;
    gl.GenVertexArrays(1, &b.vao);
    gl.BindVertexArray(b.vao);
    gl.GenBuffers(1, &b.vbo);
    gl.BindBuffer(GL_ARRAY_BUFFER, b.vbo);
    const GLsizei stride = (with_normals ? 6 : 3) * sizeof(float);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, nullptr);
    gl.EnableVertexAttribArray(0);
    if (with_normals) {
      gl.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(3 * sizeof(float)));
      gl.EnableVertexAttribArray(1);
      gl.GenBuffers(1, &b.ibo);
      gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, b.ibo);  // recorded in the VAO
    }
    gl.BindVertexArray(0);
    return b;
  }
  void free_buffers(MeshBuffers& b) {
    if (b.vbo) gl.DeleteBuffers(1, &b.vbo);
    if (b.ibo) gl.DeleteBuffers(1, &b.ibo);
    if (b.vao) gl.DeleteVertexArrays(1, &b.vao);
    b = {};
  }

  static void validate(const Frame& f) {
    for (size_t i = 0; i < f.meshes.size(); ++i) {
      const DrawMesh& m = f.meshes[i];
      if (!m.positions || !m.triangles) throw std::invalid_argument("render: mesh " + std::to_string(i) + " has no positions or triangles");
      const size_t n = m.positions->size();
      for (size_t k = 0; k < m.triangles->size(); ++k)
        for (uint32_t v : (*m.triangles)[k])
          if (v >= n)
            throw std::invalid_argument("render: mesh " + std::to_string(i) + " triangle " + std::to_string(k) + " uses vertex " +
                                        std::to_string(v) + " of " + std::to_string(n));
      for (size_t k = 0; k < n; ++k) check_finite((*m.positions)[k], "mesh", i, k);
    }
    for (size_t i = 0; i < f.lines.size(); ++i) {
      const DrawLines& l = f.lines[i];
      if (!l.points) throw std::invalid_argument("render: line set " + std::to_string(i) + " has no points");
      if (!l.strip && l.points->size() % 2 != 0)
        throw std::invalid_argument("render: line set " + std::to_string(i) + " is in segment mode but has an odd number of points");
      if (!(l.width_px > 0.0f)) throw std::invalid_argument("render: line set " + std::to_string(i) + " needs width_px > 0");
      for (size_t k = 0; k < l.points->size(); ++k) check_finite((*l.points)[k], "line set", i, k);
    }
    const Camera& c = f.camera;
    if (!sim::finite(c.eye) || !sim::finite(c.target) || !sim::finite(c.up) || !(c.fov_y_deg > 0.0 && c.fov_y_deg < 179.0))
      throw std::invalid_argument("render: camera needs finite eye/target/up and 0 < fov_y_deg < 179");
    if (sim::norm(c.target - c.eye) <= 0.0) throw std::invalid_argument("render: camera eye and target coincide");
  }

  // Near/far from the view-space depth range of everything drawn (or the camera's own planes).
  static std::array<double, 2> clip_planes(const Frame& f, const CameraBasis& b) {
    if (f.camera.z_near > 0 && f.camera.z_far > f.camera.z_near) return {f.camera.z_near, f.camera.z_far};
    double dmax = -1e300;
    const auto visit = [&](const std::vector<sim::Vec3>& pts) {
      for (const auto& p : pts) dmax = std::max(dmax, sim::dot(p - f.camera.eye, b.f));
    };
    for (const auto& m : f.meshes) visit(*m.positions);
    for (const auto& l : f.lines) visit(*l.points);
    if (!(dmax > 0)) return {0.01, 10.0};
    double dmin = 1e300;
    const auto visit_min = [&](const std::vector<sim::Vec3>& pts) {
      for (const auto& p : pts) {
        const double d = sim::dot(p - f.camera.eye, b.f);
        if (d > 0) dmin = std::min(dmin, d);
      }
    };
    for (const auto& m : f.meshes) visit_min(*m.positions);
    for (const auto& l : f.lines) visit_min(*l.points);
    const double fa = dmax * 1.05 + 1e-3;
    const double n = std::max(dmin * 0.9, fa * 1e-4);  // points behind the eye are clipped anyway
    return {n, fa};
  }

  void upload_mesh(const DrawMesh& m, MeshBuffers& b) {
    const auto& P = *m.positions;
    const auto& T = *m.triangles;
    normals.assign(P.size(), sim::Vec3{});
    for (const auto& t : T) {
      const sim::Vec3 n = sim::cross(P[t[1]] - P[t[0]], P[t[2]] - P[t[0]]);  // |n| = 2 * area
      normals[t[0]] += n;
      normals[t[1]] += n;
      normals[t[2]] += n;
    }
    verts.resize(P.size() * 6);
    for (size_t i = 0; i < P.size(); ++i) {
      const double len = sim::norm(normals[i]);
      const sim::Vec3 n = len > 0 ? normals[i] / len : sim::Vec3{0, 0, 1};
      float* v = &verts[i * 6];
      v[0] = static_cast<float>(P[i].x);
      v[1] = static_cast<float>(P[i].y);
      v[2] = static_cast<float>(P[i].z);
      v[3] = static_cast<float>(n.x);
      v[4] = static_cast<float>(n.y);
      v[5] = static_cast<float>(n.z);
    }
    gl.BindVertexArray(b.vao);
    gl.BindBuffer(GL_ARRAY_BUFFER, b.vbo);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(verts.size() * sizeof(float)), verts.data(), GL_STREAM_DRAW);
    static_assert(sizeof(sim::Tri) == 3 * sizeof(uint32_t), "sim::Tri must be three packed uint32");
    gl.BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(T.size() * sizeof(sim::Tri)), T.data(), GL_STREAM_DRAW);
  }

  Image render(const Frame& f) {
    validate(f);
    ctx->make_current();
    const CameraBasis b = basis(f.camera);
    const auto [zn, zf] = clip_planes(f, b);
    const Mat4 vp = mul(perspective(f.camera.fov_y_deg, static_cast<double>(w) / h, zn, zf), look_at(f.camera, b));
    float vpf[16];
    for (int i = 0; i < 16; ++i) vpf[i] = static_cast<float>(vp[i]);
    // Light directions relative to the camera: key from upper left in front, fill from the right.
    const auto dir = [&](double r, double u, double back) {
      const sim::Vec3 d = sim::normalized(b.s * r + b.u * u - b.f * back);
      return std::array<float, 3>{static_cast<float>(d.x), static_cast<float>(d.y), static_cast<float>(d.z)};
    };
    const auto key = dir(-0.45, 0.65, 0.62), fill = dir(0.70, 0.10, 0.70);
    const float eye[3] = {static_cast<float>(f.camera.eye.x), static_cast<float>(f.camera.eye.y), static_cast<float>(f.camera.eye.z)};
    const float up[3] = {static_cast<float>(b.u.x), static_cast<float>(b.u.y), static_cast<float>(b.u.z)};

    gl.BindFramebuffer(GL_FRAMEBUFFER, samples > 1 ? fbo_ms : fbo);
    gl.Viewport(0, 0, w, h);
    gl.Disable(GL_BLEND);
    gl.Disable(GL_CULL_FACE);
    gl.Enable(GL_DEPTH_TEST);
    gl.DepthFunc(GL_LESS);
    gl.DepthMask(GL_TRUE);
    if (samples > 1) gl.Enable(GL_MULTISAMPLE);
    gl.ClearColor(f.background[0], f.background[1], f.background[2], 1.0f);
    gl.ClearDepth(1.0);
    gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    gl.UseProgram(prog_mesh);
    gl.UniformMatrix4fv(um_viewproj, 1, GL_FALSE, vpf);
    gl.Uniform3fv(um_eye, 1, eye);
    gl.Uniform3fv(um_key, 1, key.data());
    gl.Uniform3fv(um_fill, 1, fill.data());
    gl.Uniform3fv(um_up, 1, up);
    while (mesh_bufs.size() < f.meshes.size()) mesh_bufs.push_back(make_buffers(true));
    // Table planes last: they lie behind everything else, so the early depth test then skips
    // shading the floor under the tissue and tools (opaque, so the picture is the same).
    draw_order.clear();
    for (size_t i = 0; i < f.meshes.size(); ++i)
      if (f.meshes[i].material != Material::Table) draw_order.push_back(i);
    for (size_t i = 0; i < f.meshes.size(); ++i)
      if (f.meshes[i].material == Material::Table) draw_order.push_back(i);
    for (size_t i : draw_order) {
      const DrawMesh& m = f.meshes[i];
      if (m.triangles->empty()) continue;
      upload_mesh(m, mesh_bufs[i]);
      gl.Uniform3fv(um_color, 1, m.color.data());
      gl.Uniform1i(um_material, static_cast<int>(m.material));
      gl.DrawElements(GL_TRIANGLES, static_cast<GLsizei>(m.triangles->size() * 3), GL_UNSIGNED_INT, nullptr);
    }

    if (!f.lines.empty()) {
      gl.UseProgram(prog_line);
      gl.UniformMatrix4fv(ul_viewproj, 1, GL_FALSE, vpf);
      gl.Uniform2f(ul_viewport, static_cast<float>(w), static_cast<float>(h));
      gl.BindVertexArray(line_buf.vao);
      gl.BindBuffer(GL_ARRAY_BUFFER, line_buf.vbo);
      for (const DrawLines& l : f.lines) {
        const auto& pts = *l.points;
        if (pts.size() < 2) continue;
        line_verts.clear();
        // Scaling about the eye keeps every point on its view ray and reduces its view depth d by
        // d * factor; the world size of one pixel at depth d is d * 2 tan(fov/2) / h, so a pull
        // of k pixels is the factor below. Capped at 5 % so pulled points stay beyond the fitted
        // near plane (0.9 x the nearest depth).
        const double pull = std::clamp(static_cast<double>(l.depth_pull_px) * 2.0 *
                                           std::tan(f.camera.fov_y_deg * 3.14159265358979323846 / 360.0) / h,
                                       0.0, 0.05);
        const auto push = [&](const sim::Vec3& p0) {
          const sim::Vec3 p = f.camera.eye + (p0 - f.camera.eye) * (1.0 - pull);
          line_verts.push_back(static_cast<float>(p.x));
          line_verts.push_back(static_cast<float>(p.y));
          line_verts.push_back(static_cast<float>(p.z));
        };
        if (l.strip) {
          for (size_t k = 0; k + 1 < pts.size(); ++k) {
            push(pts[k]);
            push(pts[k + 1]);
          }
        } else {
          for (const auto& p : pts) push(p);
        }
        gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(line_verts.size() * sizeof(float)), line_verts.data(), GL_STREAM_DRAW);
        gl.Uniform1f(ul_width, l.width_px);
        gl.Uniform3fv(ul_color, 1, l.color.data());
        if (l.depth_test) gl.Enable(GL_DEPTH_TEST);
        else gl.Disable(GL_DEPTH_TEST);
        gl.DrawArrays(GL_LINES, 0, static_cast<GLsizei>(line_verts.size() / 3));
      }
      gl.Enable(GL_DEPTH_TEST);
    }
    gl.BindVertexArray(0);
    gl.UseProgram(0);

    if (samples > 1) {
      gl.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo_ms);
      gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo);
      gl.BlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
    gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
    gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
    readback.resize(static_cast<size_t>(w) * h * 4);
    gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, readback.data());
    if (const GLenum e = gl.GetError(); e != GL_NO_ERROR)
      throw std::runtime_error(std::string(backend_label(backend)) + ": GL error " + std::to_string(e) + " while rendering a frame");

    Image img;
    img.w = w;
    img.h = h;
    img.rgba.resize(readback.size());
    const size_t row = static_cast<size_t>(w) * 4;
    for (int y = 0; y < h; ++y) std::memcpy(&img.rgba[y * row], &readback[(h - 1 - y) * row], row);
    for (size_t i = 3; i < img.rgba.size(); i += 4) img.rgba[i] = 255;

    if (!f.overlay_text.empty()) {
      const int sc = std::max(1, f.overlay_scale);
      const auto [tw, th] = text_size(f.overlay_text, sc);
      const int pad = 3 * sc;
      // Darken a band behind the text to 40 % (integer math, deterministic), then the text.
      for (int y = 0; y < std::min(h, th + 2 * pad); ++y)
        for (int x = 0; x < std::min(w, tw + 2 * pad); ++x) {
          uint8_t* p = img.px(x, y);
          for (int c = 0; c < 3; ++c) p[c] = static_cast<uint8_t>(p[c] * 2 / 5);
        }
      draw_text(img, pad, pad, f.overlay_text, {240, 240, 235}, sc);
    }
    return img;
  }
};

const char* to_string(Backend b) { return b == Backend::Egl ? "egl" : b == Backend::OSMesa ? "osmesa" : "auto"; }

Backend parse_backend(const std::string& s) {
  if (s == "auto") return Backend::Auto;
  if (s == "egl") return Backend::Egl;
  if (s == "osmesa") return Backend::OSMesa;
  throw std::invalid_argument("render backend '" + s + "': expected auto, egl or osmesa");
}

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

std::unique_ptr<Renderer> Renderer::create(Backend backend, int w, int h, RendererOptions opt) {
  if (w <= 0 || h <= 0 || w > 16384 || h > 16384)
    throw std::invalid_argument("render: image size " + std::to_string(w) + "x" + std::to_string(h) + " out of range 1..16384");
  const auto make = [&](Backend b) {
    std::unique_ptr<detail::GlContext> ctx = b == Backend::Egl ? detail::create_egl_context() : detail::create_osmesa_context(w, h);
    return std::unique_ptr<Renderer>(new Renderer(std::make_unique<Impl>(std::move(ctx), w, h, opt.msaa_samples)));
  };
  if (backend != Backend::Auto) return make(backend);
  // Auto: EGL first (surfaceless EGL is Mesa's supported headless path; OSMesa is gone from
  // Mesa 25.1 on), OSMesa as the fallback on older systems without the surfaceless platform.
  try {
    return make(Backend::Egl);
  } catch (const std::exception& egl_error) {
    try {
      return make(Backend::OSMesa);
    } catch (const std::exception& osmesa_error) {
      throw std::runtime_error(std::string("render: no backend works; ") + egl_error.what() + "; " + osmesa_error.what());
    }
  }
}

Backend Renderer::backend() const { return impl_->backend; }
int Renderer::width() const { return impl_->w; }
int Renderer::height() const { return impl_->h; }
int Renderer::msaa_samples() const { return impl_->samples; }
std::string Renderer::gl_description() const { return impl_->description; }
Image Renderer::render(const Frame& frame) { return impl_->render(frame); }

}  // namespace replay
