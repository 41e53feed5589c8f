// Off-screen renderer for replay frames: triangle meshes and polylines in, an RGBA image out.
// Independent of the simulator: it takes plain arrays (positions in metres, triangles as index
// triples), so anything that can produce vertex positions can be drawn.
//
// Backends: both create an OpenGL 3.3+ *core* context on Mesa's software rasteriser (llvmpipe)
// and render into the same framebuffer object with the same GL code (render_gl.cpp); the GL entry
// points are loaded through the backend's GetProcAddress, libGL is never linked.
//   Egl    - EGL on the surfaceless platform (EGL_MESA_platform_surfaceless), no window system.
//   OSMesa - OSMesaCreateContextAttribs with a core profile (OSMesa was removed in Mesa 25.1).
//   Auto   - EGL first (the supported path going forward), OSMesa if EGL cannot give a context;
//            the error names why both failed.
//
// Determinism: the same Frame on the same build and Mesa gives the same bytes (tested), for any
// LP_NUM_THREADS: llvmpipe bins each screen tile to one thread, so the order of blending inside a
// pixel does not depend on scheduling. On Mesa 22.3 OSMesa and EGL give byte-identical images.
// On a machine with a GPU render node, surfaceless EGL loads the hardware driver and its pictures
// differ from llvmpipe's; set LIBGL_ALWAYS_SOFTWARE=1 to force llvmpipe there (gl_description()
// names the renderer in use). Rendering is not part of the state path; it never feeds back.
//
// A Renderer owns one GL context and may be used from one thread at a time. Several renderers may
// coexist in one process (each call to render() makes its own context current).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sim/mesh.hpp"
#include "sim/vec3.hpp"

namespace replay {

enum class Backend { Auto, OSMesa, Egl };
const char* to_string(Backend b);      // "auto", "osmesa", "egl"
Backend parse_backend(const std::string& s);  // inverse of to_string; throws std::invalid_argument

struct Camera {
  sim::Vec3 eye{0.0, -0.25, 0.12};
  sim::Vec3 target{0.0, 0.0, 0.0};
  sim::Vec3 up{0.0, 0.0, 1.0};
  double fov_y_deg = 40.0;  // vertical field of view
  // Clip planes in metres; <= 0 means "fit": derived each frame from the bounds of what is drawn.
  double z_near = 0.0, z_far = 0.0;
};

enum class Material {
  Tissue,     // pinkish diffuse with wrap lighting, subsurface-like red shift, soft specular; two-sided
  Metal,      // low diffuse, strong sharp specular, environment-like gradient; two-sided
  Table,      // matte, faint 10 mm grid drawn procedurally in world x/y
  Highlight,  // nearly unlit flat colour (e.g. the staple line as a ribbon)
};

struct DrawMesh {
  const std::vector<sim::Vec3>* positions = nullptr;  // metres; smooth normals computed per frame
  const std::vector<sim::Tri>* triangles = nullptr;   // counter-clockwise = outside
  std::array<float, 3> color{0.86f, 0.52f, 0.50f};    // linear-ish RGB in [0, 1]
  Material material = Material::Tissue;
};

struct DrawLines {
  const std::vector<sim::Vec3>* points = nullptr;  // metres
  bool strip = true;         // true: one polyline through all points; false: pairs (segments)
  std::array<float, 3> color{1.0f, 0.85f, 0.10f};
  float width_px = 3.0f;     // screen-space width in pixels (expanded to quads, not glLineWidth)
  bool depth_test = true;    // false: always on top (e.g. a selection highlight)
  // A line lying on a surface would lose half its width to the surface in the depth test (the
  // quad is flat, the surface tilts away). Each point is therefore moved toward the eye along its
  // view ray (so it projects to the same pixel) by the world size of this many pixels at its
  // depth: enough for surfaces tilted down to ~15 degrees to the view ray at the default width,
  // small against a tube (8 px is ~4 mm at 0.2 m with a 40 degree field at 240 rows).
  float depth_pull_px = 8.0f;
};

struct Frame {
  Camera camera;
  std::vector<DrawMesh> meshes;
  std::vector<DrawLines> lines;
  std::array<float, 3> background{0.11f, 0.12f, 0.14f};
  // Drawn on the CPU after read-back with a built-in 5x7 bitmap font, top-left, on a dark band.
  // '\n' starts a new line; lower case is drawn as upper case; unknown characters as '?'.
  std::string overlay_text;
  int overlay_scale = 2;  // pixels per font dot
};

// Top-down rows (row 0 is the top of the picture), 4 bytes per pixel, alpha 255.
struct Image {
  int w = 0, h = 0;
  std::vector<uint8_t> rgba;
  const uint8_t* px(int x, int y) const { return &rgba[(static_cast<size_t>(y) * w + x) * 4]; }
  uint8_t* px(int x, int y) { return &rgba[(static_cast<size_t>(y) * w + x) * 4]; }
};

struct RendererOptions {
  int msaa_samples = 4;  // 0 or 1 = none; otherwise clamped to what the context supports
};

class Renderer {
 public:
  // Throws std::runtime_error naming the backend and what failed (e.g. "OSMesa: could not create
  // a 3.3 core context"). Auto tries EGL, then OSMesa.
  static std::unique_ptr<Renderer> create(Backend backend, int w, int h, RendererOptions opt = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  Backend backend() const;         // the one actually in use (never Auto)
  int width() const;
  int height() const;
  int msaa_samples() const;        // samples actually used (1 = none)
  std::string gl_description() const;  // GL_VERSION / GL_RENDERER of the context, for logs

  // Throws std::invalid_argument for a malformed frame (null arrays, index out of range, NaN).
  Image render(const Frame& frame);

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Draws text into an image with the built-in 5x7 font (font5x7.cpp); used for Frame::overlay_text.
void draw_text(Image& img, int x, int y, const std::string& text, std::array<uint8_t, 3> color,
               int scale);
// Pixel size of text drawn with draw_text at this scale (width of the longest line, height).
std::array<int, 2> text_size(const std::string& text, int scale);

}  // namespace replay
