// Shared OpenGL 3.3 core drawing code for every backend, and replay::Renderer itself. The GL
// function table is replay/gl_functions.hpp, the shader programs replay/gl_programs.cpp, the camera
// matrices replay/camera_math.cpp.
// Pipeline per frame: CPU smooth normals -> stream VBO/IBO per mesh -> MSAA FBO -> resolve blit
// -> glReadPixels -> flip to top-down rows -> CPU text overlay.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "replay/camera_math.hpp"
#include "replay/gl_functions.hpp"
#include "replay/gl_programs.hpp"
#include "replay/render.hpp"
#include "replay/render_gl.hpp"

namespace replay {

namespace {

using detail::Gl;
using detail::Mat4;
using detail::CameraBasis;

const char* backend_label(Backend b) { return b == Backend::Egl ? "EGL" : b == Backend::OSMesa ? "OSMesa" : "auto"; }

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

    prog_mesh = detail::mesh_program(gl);
    prog_line = detail::line_program(gl);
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
    const CameraBasis b = detail::basis(f.camera);
    const auto [zn, zf] = clip_planes(f, b);
    const Mat4 vp = detail::mul(detail::perspective(f.camera.fov_y_deg, static_cast<double>(w) / h, zn, zf),
                                detail::look_at(f.camera, b));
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
