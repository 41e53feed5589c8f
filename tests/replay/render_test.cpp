// Off-screen renderer: determinism, backend agreement, geometry of the picture against the camera
// math, line highlight locality, depth test, overlay font, PNG round trip.
// The scene is a procedural open tube along x (radius 15 mm, length 120 mm, 48 x 40 quads =
// 3840 triangles) seen from the front, above and a little to the side at 320x240.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <unistd.h>
#include <string>
#include <vector>

#include "replay/png_write.hpp"
#include "replay/render.hpp"

namespace {

using replay::Backend;
using replay::Image;
using sim::Vec3;

constexpr int kW = 320, kH = 240;
constexpr double kR = 0.015, kLen = 0.12;
constexpr int kAround = 48, kAlong = 40;

struct Tube {
  std::vector<Vec3> pos;
  std::vector<sim::Tri> tri;
};

// Open cylinder along x centred at the origin; counter-clockwise seen from outside.
Tube make_tube(double radius, double length, int around, int along, Vec3 offset = {}) {
  Tube t;
  for (int i = 0; i <= along; ++i) {
    const double x = -0.5 * length + length * i / along;
    for (int j = 0; j < around; ++j) {
      const double a = 2.0 * std::numbers::pi * j / around;
      t.pos.push_back(Vec3{x, radius * std::cos(a), radius * std::sin(a)} + offset);
    }
  }
  const auto v = [&](int i, int j) { return static_cast<uint32_t>(i * around + (j % around)); };
  for (int i = 0; i < along; ++i)
    for (int j = 0; j < around; ++j) {
      t.tri.push_back({v(i, j), v(i, j + 1), v(i + 1, j)});
      t.tri.push_back({v(i + 1, j), v(i, j + 1), v(i + 1, j + 1)});
    }
  return t;
}

replay::Camera test_camera() {
  replay::Camera c;
  c.eye = {0.03, -0.16, 0.09};
  c.target = {0.0, 0.0, 0.0};
  c.up = {0.0, 0.0, 1.0};
  c.fov_y_deg = 40.0;
  return c;
}

// Independent pinhole projection to continuous pixel coordinates (x right, y down, pixel centres
// at +0.5), following the usual look-at / perspective conventions.
struct Projector {
  Vec3 eye, f, s, u;
  double t, aspect;
  int w, h;
  Projector(const replay::Camera& c, int w_, int h_) : eye(c.eye), w(w_), h(h_) {
    f = sim::normalized(c.target - c.eye);
    s = sim::normalized(sim::cross(f, c.up));
    u = sim::cross(s, f);
    t = 1.0 / std::tan(c.fov_y_deg * std::numbers::pi / 360.0);
    aspect = static_cast<double>(w) / h;
  }
  std::array<double, 2> operator()(const Vec3& p) const {
    const Vec3 d = p - eye;
    const double z = sim::dot(d, f);
    const double xn = sim::dot(d, s) / z * t / aspect, yn = sim::dot(d, u) / z * t;
    return {(xn + 1.0) * 0.5 * w, (1.0 - yn) * 0.5 * h};
  }
};

using P2 = std::array<double, 2>;

std::vector<P2> convex_hull(std::vector<P2> p) {
  std::sort(p.begin(), p.end());
  const auto cr = [](const P2& o, const P2& a, const P2& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  };
  std::vector<P2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cr(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, lo = k + 1; i-- > 0;) {
    while (k >= lo && cr(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

double polygon_area(const std::vector<P2>& q) {
  double a = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    const P2& p0 = q[i];
    const P2& p1 = q[(i + 1) % q.size()];
    a += p0[0] * p1[1] - p1[0] * p0[1];
  }
  return 0.5 * std::abs(a);
}

double polygon_perimeter(const std::vector<P2>& q) {
  double l = 0;
  for (size_t i = 0; i < q.size(); ++i) l += std::hypot(q[(i + 1) % q.size()][0] - q[i][0], q[(i + 1) % q.size()][1] - q[i][1]);
  return l;
}

double dist_to_segment(P2 p, P2 a, P2 b) {
  const double vx = b[0] - a[0], vy = b[1] - a[1];
  const double L2 = vx * vx + vy * vy;
  double t = L2 > 0 ? ((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / L2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p[0] - (a[0] + t * vx), p[1] - (a[1] + t * vy));
}

int max_channel_diff(const uint8_t* a, const uint8_t* b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

std::array<uint8_t, 3> to_bytes(const std::array<float, 3>& c) {
  std::array<uint8_t, 3> r{};
  for (int i = 0; i < 3; ++i) r[i] = static_cast<uint8_t>(std::lround(std::clamp(c[i], 0.0f, 1.0f) * 255.0f));
  return r;
}

void dump(const Image& img, const std::string& name) {
  replay::write_png(std::string(STAPLESIM_BINARY_DIR) + "/render_test_" + name + ".png", img);
}

class RenderTest : public ::testing::Test {
 protected:
  Tube tube = make_tube(kR, kLen, kAround, kAlong);
  replay::Frame frame() const {
    replay::Frame f;
    f.camera = test_camera();
    f.meshes.push_back({&tube.pos, &tube.tri, {0.86f, 0.52f, 0.50f}, replay::Material::Tissue});
    return f;
  }
};

// (e) Both backends must come up on this machine (Debian 12, Mesa 22.3 llvmpipe): no skip.
TEST_F(RenderTest, EachBackendCreatesACoreContext) {
  for (Backend b : {Backend::OSMesa, Backend::Egl}) {
    std::unique_ptr<replay::Renderer> r;
    ASSERT_NO_THROW(r = replay::Renderer::create(b, kW, kH)) << replay::to_string(b);
    EXPECT_EQ(r->backend(), b);
    EXPECT_EQ(r->width(), kW);
    EXPECT_EQ(r->height(), kH);
    EXPECT_NE(r->gl_description().find("Core Profile"), std::string::npos) << r->gl_description();
    EXPECT_GE(r->msaa_samples(), 1);
    std::printf("[ info ] %s, %d samples\n", r->gl_description().c_str(), r->msaa_samples());
  }
  // Auto prefers EGL (see render.hpp); EGL works here, so Auto must pick it.
  EXPECT_EQ(replay::Renderer::create(Backend::Auto, kW, kH)->backend(), Backend::Egl);
  EXPECT_EQ(replay::parse_backend("osmesa"), Backend::OSMesa);
  EXPECT_EQ(replay::parse_backend(replay::to_string(Backend::Egl)), Backend::Egl);
  EXPECT_THROW(replay::parse_backend("vulkan"), std::invalid_argument);
}

// (a) Same frame twice, and again on a fresh renderer: identical PNG bytes, for both backends.
TEST_F(RenderTest, SameFrameGivesIdenticalPngBytes) {
  for (Backend b : {Backend::OSMesa, Backend::Egl}) {
    auto r = replay::Renderer::create(b, kW, kH);
    const replay::Frame f = frame();
    const std::string p1 = replay::encode_png(r->render(f));
    const std::string p2 = replay::encode_png(r->render(f));
    EXPECT_EQ(p1, p2) << replay::to_string(b);
    r.reset();
    const std::string p3 = replay::encode_png(replay::Renderer::create(b, kW, kH)->render(f));
    EXPECT_EQ(p1, p3) << replay::to_string(b) << " fresh renderer";
    EXPECT_GT(p1.size(), 1000u);
  }
}

// Several renderers may live side by side, also of different backends, and be used in turn on one
// thread: each render() makes its own context current.
TEST_F(RenderTest, InterleavedRenderersStayIndependent) {
  const replay::Frame f = frame();
  replay::Frame g = frame();
  g.camera.eye = {0.0, -0.12, 0.20};
  auto egl = replay::Renderer::create(Backend::Egl, kW, kH);
  auto egl2 = replay::Renderer::create(Backend::Egl, 160, 120);
  auto osm = replay::Renderer::create(Backend::OSMesa, kW, kH);
  const std::string e1 = replay::encode_png(egl->render(f));
  const std::string o1 = replay::encode_png(osm->render(g));
  const std::string s1 = replay::encode_png(egl2->render(g));
  const std::string e2 = replay::encode_png(egl->render(f));
  const std::string s2 = replay::encode_png(egl2->render(g));
  const std::string o2 = replay::encode_png(osm->render(g));
  EXPECT_EQ(e1, e2);
  EXPECT_EQ(o1, o2);
  EXPECT_EQ(s1, s2);
  EXPECT_NE(e1, o1);  // different cameras
  EXPECT_EQ(replay::decode_png(s1).w, 160);
  osm.reset();  // destroying one leaves the others working
  EXPECT_EQ(replay::encode_png(egl->render(f)), e1);
}

// (b) OSMesa and EGL run the same GL code on the same rasteriser. Stated tolerance: mean absolute
// difference per channel < 1.0 and >= 99 % of pixels within 8 levels in every channel. (Measured
// on Mesa 22.3.6 llvmpipe: the images are byte-identical; the tolerance leaves room for Mesa
// versions whose two front ends configure the rasteriser slightly differently.)
TEST_F(RenderTest, OsmesaAndEglAgree) {
  const replay::Frame f = frame();
  const Image a = replay::Renderer::create(Backend::OSMesa, kW, kH)->render(f);
  const Image b = replay::Renderer::create(Backend::Egl, kW, kH)->render(f);
  ASSERT_EQ(a.rgba.size(), b.rgba.size());
  double sum = 0;
  long within = 0, identical = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const int d = max_channel_diff(a.px(x, y), b.px(x, y));
      for (int c = 0; c < 3; ++c) sum += std::abs(a.px(x, y)[c] - b.px(x, y)[c]);
      within += d <= 8;
      identical += d == 0;
    }
  const double mean = sum / (3.0 * kW * kH);
  std::printf("[ info ] OSMesa vs EGL: mean |diff| %.4f per channel, %.3f %% within 8, %.3f %% identical\n", mean,
              100.0 * within / (kW * kH), 100.0 * identical / (kW * kH));
  EXPECT_LT(mean, 1.0);
  EXPECT_GE(within, static_cast<long>(0.99 * kW * kH));
}

// (c) The tube covers what the camera math says: bounding box within 2 px of the projected mesh
// vertices' box, and coverage close to the area of their convex hull (the polygonal tube is a
// convex prism, so its silhouette is exactly that hull; the open ends show the two-sided inside).
// Tolerance on coverage: [area - 0.1 * perimeter, area + 0.7 * perimeter] pixels, since with
// MSAA every pixel with any covered sample counts as covered (measured: area + 0.36 * perimeter).
TEST_F(RenderTest, SilhouetteMatchesProjection) {
  const replay::Frame f = frame();
  const Projector proj(f.camera, kW, kH);
  std::vector<P2> pts;
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  for (const Vec3& p : tube.pos) {
    const P2 q = proj(p);
    pts.push_back(q);
    xmin = std::min(xmin, q[0]), xmax = std::max(xmax, q[0]);
    ymin = std::min(ymin, q[1]), ymax = std::max(ymax, q[1]);
  }
  ASSERT_GT(xmin, 2.0);  // the framing keeps the tube inside the picture
  ASSERT_LT(xmax, kW - 2.0);
  ASSERT_GT(ymin, 2.0);
  ASSERT_LT(ymax, kH - 2.0);
  const auto hull = convex_hull(pts);
  const double area = polygon_area(hull), perim = polygon_perimeter(hull);

  for (Backend b : {Backend::OSMesa, Backend::Egl}) {
    const Image img = replay::Renderer::create(b, kW, kH)->render(f);
    if (b == Backend::Egl) dump(img, "tube");
    const auto bg = to_bytes(f.background);
    long covered = 0;
    int bx0 = kW, bx1 = -1, by0 = kH, by1 = -1;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        if (max_channel_diff(img.px(x, y), bg.data()) > 3) {
          ++covered;
          bx0 = std::min(bx0, x), bx1 = std::max(bx1, x);
          by0 = std::min(by0, y), by1 = std::max(by1, y);
        }
    std::printf("[ info ] %s: covered %ld px (hull area %.1f, perimeter %.1f); box x %d..%d (proj %.2f..%.2f) y %d..%d (proj %.2f..%.2f)\n",
                replay::to_string(b), covered, area, perim, bx0, bx1, xmin, xmax, by0, by1, ymin, ymax);
    // Pixel i spans [i, i+1): the first covered column is floor(xmin), the last ceil(xmax) - 1.
    EXPECT_NEAR(bx0, std::floor(xmin), 2.0);
    EXPECT_NEAR(bx1, std::ceil(xmax) - 1, 2.0);
    EXPECT_NEAR(by0, std::floor(ymin), 2.0);
    EXPECT_NEAR(by1, std::ceil(ymax) - 1, 2.0);
    EXPECT_GE(covered, area - 0.1 * perim);
    EXPECT_LE(covered, area + 0.7 * perim);
    // Sanity on the share itself: the framing puts the tube on roughly a fifth to a half of the picture.
    EXPECT_GT(covered, 0.15 * kW * kH);
    EXPECT_LT(covered, 0.5 * kW * kH);
  }
}

// (d) A highlight polyline along the top of the tube changes the pixels along its projection and
// (almost) nowhere else; its core pixels carry the unlit highlight colour. A line on the far side
// is hidden by the depth test, and shows when depth_test is off.
TEST_F(RenderTest, HighlightLineIsLocal) {
  std::vector<Vec3> top, back;
  for (int k = 0; k <= 8; ++k) {
    const double x = -0.04 + 0.01 * k;
    top.push_back({x, 0.0, kR});
    back.push_back({x, kR, 0.0});  // faces away from the camera (eye y < 0)
  }
  const float width = 4.0f;
  const replay::Frame base = frame();
  replay::Frame with_top = base, with_back = base, back_on_top = base;
  with_top.lines.push_back({&top, true, {1.0f, 0.85f, 0.10f}, width, true});
  with_back.lines.push_back({&back, true, {1.0f, 0.85f, 0.10f}, width, true});
  back_on_top.lines.push_back({&back, true, {1.0f, 0.85f, 0.10f}, width, false});

  const Projector proj(base.camera, kW, kH);
  const P2 a = proj(top.front()), b = proj(top.back());
  const double len = std::hypot(b[0] - a[0], b[1] - a[1]);
  const auto hl = to_bytes({1.0f, 0.85f, 0.10f});

  for (Backend be : {Backend::OSMesa, Backend::Egl}) {
    auto r = replay::Renderer::create(be, kW, kH);
    const Image i0 = r->render(base), i1 = r->render(with_top), i2 = r->render(with_back), i3 = r->render(back_on_top);
    if (be == Backend::Egl) dump(i1, "tube_line");
    long changed = 0, inside = 0, core = 0, core_hl = 0, changed_back = 0, changed_back_on_top = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const P2 c{x + 0.5, y + 0.5};
        const double d = dist_to_segment(c, a, b);
        if (max_channel_diff(i0.px(x, y), i1.px(x, y)) > 3) {
          ++changed;
          inside += d <= 0.5 * width + 1.5;
        }
        if (d <= 0.5 * width - 1.0) {
          ++core;
          core_hl += max_channel_diff(i1.px(x, y), hl.data()) <= 2;
        }
        changed_back += max_channel_diff(i0.px(x, y), i2.px(x, y)) > 3;
        changed_back_on_top += max_channel_diff(i0.px(x, y), i3.px(x, y)) > 3;
      }
    // Quad with square caps, plus the half-pixel anti-aliased fringe on each long side.
    const double expected = (len + width) * (width + 1.0);
    std::printf("[ info ] %s: line %.1f px long; changed %ld px (expected ~%.0f), %ld inside the band; core %ld, %ld of them highlight;"
                " far-side line changed %ld px with depth test, %ld without\n",
                replay::to_string(be), len, changed, expected, inside, core, core_hl, changed_back, changed_back_on_top);
    EXPECT_GE(changed, 0.85 * expected);
    EXPECT_LE(changed, 1.15 * expected);
    EXPECT_GE(inside, 0.98 * changed);
    EXPECT_GE(core_hl, 0.95 * core);
    EXPECT_GT(core, 0.5 * len);
    EXPECT_LE(changed_back, 0.01 * changed);
    EXPECT_GE(changed_back_on_top, 0.7 * expected);
  }
}

// Overlay text: drawn on the CPU into the top-left band only, and the font draws exactly its dots.
TEST_F(RenderTest, OverlayTextStaysInItsBand) {
  replay::Frame f = frame();
  auto r = replay::Renderer::create(Backend::Auto, kW, kH);
  const Image i0 = r->render(f);
  f.overlay_text = "t = 12.345 s\nphase: fire";
  f.overlay_scale = 2;
  const Image i1 = r->render(f);
  if (r->backend() == Backend::Egl) dump(i1, "tube_overlay");
  const auto [tw, th] = replay::text_size(f.overlay_text, 2);
  EXPECT_EQ(tw, (12 * 6 - 1) * 2);  // 12 characters in the longest line, 5 dots + 1 gap each
  EXPECT_EQ(th, (9 + 7) * 2);       // two lines, 9-dot line pitch
  const int pad = 6, bw = tw + 2 * pad, bh = th + 2 * pad;
  long outside = 0, text_px = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool in_band = x < bw && y < bh;
      const bool diff = max_channel_diff(i0.px(x, y), i1.px(x, y)) != 0;
      if (!in_band) outside += diff;
      text_px += in_band && i1.px(x, y)[0] == 240 && i1.px(x, y)[1] == 240 && i1.px(x, y)[2] == 235;
    }
  EXPECT_EQ(outside, 0);
  EXPECT_GT(text_px, 200);

  // '|' is a single column of 7 dots: at scale 3 exactly 7 * 9 pixels, in columns x0+6 .. x0+8.
  Image blank{20, 30, std::vector<uint8_t>(20 * 30 * 4, 0)};
  replay::draw_text(blank, 1, 2, "|", {255, 255, 255}, 3);
  long n = 0;
  for (int y = 0; y < blank.h; ++y)
    for (int x = 0; x < blank.w; ++x)
      if (blank.px(x, y)[0] == 255) {
        ++n;
        EXPECT_TRUE(x >= 7 && x <= 9 && y >= 2 && y < 23) << x << "," << y;
      }
  EXPECT_EQ(n, 63);
}

// Segment mode (e.g. particle-grid lines): pairs of points, nothing drawn between the pairs.
TEST_F(RenderTest, SegmentModeDrawsOnlyThePairs) {
  // Two short segments on the top of the tube with a 30 mm gap between them, always on top.
  const std::vector<Vec3> seg{{-0.04, 0.0, kR}, {-0.015, 0.0, kR}, {0.015, 0.0, kR}, {0.04, 0.0, kR}};
  replay::Frame f0 = frame(), f1 = frame();
  f1.lines.push_back({&seg, false, {0.2f, 0.9f, 1.0f}, 2.0f, false});
  auto r = replay::Renderer::create(Backend::Auto, kW, kH);
  const Image i0 = r->render(f0), i1 = r->render(f1);
  const Projector proj(f0.camera, kW, kH);
  const auto changed_near = [&](const Vec3& p) {
    const P2 c = proj(p);
    return max_channel_diff(i0.px(static_cast<int>(c[0]), static_cast<int>(c[1])),
                            i1.px(static_cast<int>(c[0]), static_cast<int>(c[1]))) > 3;
  };
  EXPECT_TRUE(changed_near({-0.0275, 0.0, kR}));  // middle of the first segment
  EXPECT_TRUE(changed_near({0.0275, 0.0, kR}));   // middle of the second
  EXPECT_FALSE(changed_near({0.0, 0.0, kR}));     // middle of the gap
  std::vector<Vec3> odd{{0, 0, 0}, {0.01, 0, 0}, {0.02, 0, 0}};
  f1.lines[0].points = &odd;
  EXPECT_THROW(r->render(f1), std::invalid_argument);
}

// Two-sided lighting: looking into the open end from slightly above, the far inside wall (a back
// face whose flipped normal points up, toward the key light) is lit, a little darker than the
// outside (cavity factor), and far from the ambient-only level a one-sided shader would give.
TEST_F(RenderTest, InsideOfOpenTubeIsLit) {
  replay::Frame f = frame();
  f.camera.eye = {0.20, 0.0, 0.03};
  f.camera.target = {0.0, 0.0, 0.0};
  const Projector proj(f.camera, kW, kH);
  const P2 inside = proj({0.5 * kLen, 0.0, 0.0});        // centre of the near opening
  const P2 outside = proj({0.5 * kLen - 0.01, 0.0, kR});  // top of the outer wall near the end
  const auto mean_rgb = [](const Image& img, P2 c) {
    std::array<double, 3> m{};
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx)
        for (int k = 0; k < 3; ++k) m[k] += img.px(static_cast<int>(c[0]) + dx, static_cast<int>(c[1]) + dy)[k] / 25.0;
    return m;
  };
  for (Backend b : {Backend::OSMesa, Backend::Egl}) {
    const Image img = replay::Renderer::create(b, kW, kH)->render(f);
    if (b == Backend::Egl) dump(img, "tube_inside");
    const auto in = mean_rgb(img, inside), out = mean_rgb(img, outside);
    std::printf("[ info ] %s: inside wall rgb %.1f %.1f %.1f, outer wall rgb %.1f %.1f %.1f\n", replay::to_string(b), in[0], in[1],
                in[2], out[0], out[1], out[2]);
    EXPECT_GT(in[0], 0.35 * out[0]);
    EXPECT_LT(in[0], out[0]);
    EXPECT_GT(in[0], in[1] * 1.3);  // still tissue-coloured (red dominant), not background grey
  }
}

// Everything a replay frame uses: table, tube, highlight line, overlay.
struct FullScene {
  Tube tube = make_tube(kR, kLen, kAround, kAlong);
  std::vector<Vec3> table_pos{{-0.2, -0.2, -kR}, {0.2, -0.2, -kR}, {0.2, 0.2, -kR}, {-0.2, 0.2, -kR}};
  std::vector<sim::Tri> table_tri{{0, 1, 2}, {0, 2, 3}};
  std::vector<Vec3> line{{-0.04, 0.0, kR}, {0.0, 0.0, kR}, {0.04, 0.0, kR}};
  replay::Frame frame() const {
    replay::Frame f;
    f.camera = test_camera();
    f.meshes.push_back({&table_pos, &table_tri, {0.55f, 0.57f, 0.60f}, replay::Material::Table});
    f.meshes.push_back({&tube.pos, &tube.tri, {0.86f, 0.52f, 0.50f}, replay::Material::Tissue});
    f.lines.push_back({&line, true, {1.0f, 0.85f, 0.10f}, 3.0f, true});
    f.overlay_text = "t = 1.250 s  phase: fire";
    return f;
  }
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string child_png_path(const std::string& threads, Backend b) {
  return std::string(STAPLESIM_BINARY_DIR) + "/render_test_threads" + threads + "_" + replay::to_string(b) + ".png";
}

// Run only as a child of ByteIdenticalForAnyLlvmpipeThreadCount (LP_NUM_THREADS is read when
// llvmpipe starts, so each thread count needs a fresh process).
TEST(RenderChild, DISABLED_WriteFullScene) {
  const char* threads = std::getenv("LP_NUM_THREADS");
  ASSERT_NE(threads, nullptr);
  const FullScene sc;
  for (Backend b : {Backend::OSMesa, Backend::Egl})
    replay::write_png(child_png_path(threads, b), replay::Renderer::create(b, kW, kH)->render(sc.frame()));
}

// llvmpipe bins screen tiles to threads; the result must not depend on how many there are.
TEST(RenderDeterminism, ByteIdenticalForAnyLlvmpipeThreadCount) {
  const FullScene sc;
  const std::string ref = replay::encode_png(replay::Renderer::create(Backend::Egl, kW, kH)->render(sc.frame()));
  char exe[4096] = {0};
  ASSERT_GT(readlink("/proc/self/exe", exe, sizeof exe - 1), 0);
  for (const std::string threads : {"0", "1", "3", "8"}) {
    for (Backend b : {Backend::OSMesa, Backend::Egl}) std::remove(child_png_path(threads, b).c_str());
    const std::string cmd = "LP_NUM_THREADS=" + threads + " '" + exe +
                            "' --gtest_also_run_disabled_tests --gtest_filter=RenderChild.DISABLED_WriteFullScene >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    for (Backend b : {Backend::OSMesa, Backend::Egl})
      EXPECT_TRUE(read_file(child_png_path(threads, b)) == ref) << "LP_NUM_THREADS=" << threads << " " << replay::to_string(b);
  }
}

TEST_F(RenderTest, MalformedFrameIsRejected) {
  auto r = replay::Renderer::create(Backend::Auto, 64, 48);
  replay::Frame f = frame();
  std::vector<sim::Tri> bad = tube.tri;
  bad.back()[2] = static_cast<uint32_t>(tube.pos.size());
  f.meshes[0].triangles = &bad;
  try {
    r->render(f);
    FAIL() << "index out of range accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("uses vertex"), std::string::npos) << e.what();
  }
  f.meshes[0].triangles = &tube.tri;
  f.camera.up = sim::normalized(f.camera.target - f.camera.eye);
  EXPECT_THROW(r->render(f), std::invalid_argument);
  EXPECT_THROW(replay::Renderer::create(Backend::Egl, 0, 10), std::invalid_argument);
}

TEST(PngTest, RoundTripAndDeterministicBytes) {
  Image img{7, 5, {}};
  for (int i = 0; i < 7 * 5; ++i) img.rgba.insert(img.rgba.end(), {uint8_t(i * 7), uint8_t(255 - i), uint8_t(i * i), 255});
  const std::string a = replay::encode_png(img), b = replay::encode_png(img);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.substr(1, 3), "PNG");
  EXPECT_EQ(static_cast<unsigned char>(a[25]), 2u);  // IHDR colour type 2 = RGB for an opaque image
  const Image d = replay::decode_png(a);
  EXPECT_EQ(d.w, 7);
  EXPECT_EQ(d.h, 5);
  EXPECT_EQ(d.rgba, img.rgba);

  img.rgba[3] = 128;  // not opaque: written as RGBA, alpha kept
  const std::string c = replay::encode_png(img);
  EXPECT_EQ(static_cast<unsigned char>(c[25]), 6u);
  EXPECT_EQ(replay::decode_png(c).rgba, img.rgba);

  EXPECT_THROW(replay::decode_png("not a png"), std::runtime_error);
  EXPECT_THROW(replay::decode_png(a.substr(0, a.size() / 2)), std::runtime_error);
  Image broken{4, 4, std::vector<uint8_t>(10)};
  EXPECT_THROW(replay::encode_png(broken), std::runtime_error);

  const std::string path = std::string(STAPLESIM_BINARY_DIR) + "/render_test_small.png";
  replay::write_png(path, img);
  std::ifstream in(path, std::ios::binary);
  const std::string back((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(back, c);
  EXPECT_THROW(replay::write_png("/nonexistent-dir/x.png", img), std::runtime_error);
}

}  // namespace
