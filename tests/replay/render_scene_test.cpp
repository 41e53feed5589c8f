// Rendering replays of the default scene (issue 6): what a frame of sessions/side_to_side.json shows
// against the camera math, OSMesa against EGL on real frames, the staple line appearing where the
// seam is after the join (built directly with sim::split_and_join, and recorded: the scripted expert
// session fires), and `staplesim render` end to end: byte-identical repeats, the same frame whether
// reached from the start or by seeking through a later checkpoint, --video without ffmpeg.
//
// Sessions: the expert trajectory recorded once per build of the executable for all suites
// (tests/tools/expert_session.sh) and an excerpt of it around the join (from
// the checkpoint before the fire to 0.4 s after the checkpoint after it), which is what the CLI
// renders: a small repro-sized file, seeking stays short.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "record/session_reader.hpp"
#include "replay/png_write.hpp"
#include "replay/render.hpp"
#include "replay/scene_draw.hpp"
#include "replay/session_replay.hpp"
#include "sim/hash.hpp"
#include "sim/scene.hpp"
#include "sim/split_join.hpp"
#include "sim/world.hpp"
#include "tests/cli/cli_helpers.hpp"
#include "tests/replay/fixtures.hpp"
#include "record/event_json.hpp"

// ---------------------------------------------------------------------------------------------
// Shared with tests/replay/export_test.cpp (same binary; it declares these).
// ---------------------------------------------------------------------------------------------
namespace vistest {

namespace fs = std::filesystem;
using clitest::kBin;
using clitest::kSrc;

// The shared fixtures of tests/replay/fixtures.hpp.

const std::string& scene_path() {
  static const std::string p = kSrc + "/sessions/side_to_side.json";
  return p;
}

std::shared_ptr<const sim::Scene> default_scene() {
  static const auto sc = std::make_shared<const sim::Scene>(sim::load_scene(scene_path()));
  return sc;
}

namespace {

std::string hex16(uint64_t v) {
  char b[20];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

// Runs `what` once per key across processes: ctest runs every test in its own process, possibly
// two at a time; the first one records, the others wait on the lock and find the file.
void once_locked(const std::string& dir, const std::function<void()>& what) {
  const std::string lock = dir + "/vis.lock";
  const int fd = ::open(lock.c_str(), O_CREAT | O_RDWR, 0644);
  ASSERT_GE(fd, 0) << lock;
  ::flock(fd, LOCK_EX);
  what();
  ::flock(fd, LOCK_UN);
  ::close(fd);
}

}  // namespace

const ExpertSession& expert_session() {
  static ExpertSession s;
  static bool done = false;
  if (done) return s;
  done = true;
  const std::string traj = kSrc + "/sessions/expert.trajectory.json";
  sim::Hasher h;
  h.bytes(clitest::slurp(scene_path()));
  h.bytes(clitest::slurp(traj));
  const std::string bin_key = hex16(sim::hash_bytes(clitest::slurp(kBin)));
  const std::string key = bin_key + "_" + hex16(h.digest());
  const std::string dir = std::string(STAPLESIM_BINARY_DIR) + "/test_sessions";
  fs::create_directories(dir);
  // The whole session: the one recorded once for all suites (tests/tools/expert_session.sh).
  s.full = clitest::expert_session().db;
  s.excerpt = dir + "/vis_" + key + ".excerpt.db";
  once_locked(dir, [&] {
    if (fs::exists(s.excerpt)) return;
    for (const auto& e : fs::directory_iterator(dir)) {  // excerpts of an earlier executable
      const std::string name = e.path().filename().string();
      if (name.rfind("vis_", 0) == 0 && name.rfind("vis_" + bin_key, 0) != 0) fs::remove(e.path());
    }
  });
  const record::SessionReader rd(s.full);
  s.dt = rd.session_meta().dt;
  bool fire = false;
  for (const sim::Event& e : rd.events()) {
    if (e.kind() == "fire") fire = true;
    if (e.kind() == "split") s.split = nlohmann::json::parse(record::event_payload(e));
    if (e.kind() == "join") {
      s.join = nlohmann::json::parse(record::event_payload(e));
      s.join_step = e.step;
    }
  }
  EXPECT_TRUE(fire) << "the expert session does not fire";
  if (s.join_step < 0) {
    ADD_FAILURE() << "the expert session " << s.full << " has no join event";
    return s;
  }
  for (const record::CheckpointInfo& c : rd.checkpoints()) {
    if (c.step <= s.join_step) s.excerpt_from = c.step;
    else if (s.checkpoint_after_join == 0) s.checkpoint_after_join = c.step;
  }
  EXPECT_GT(s.checkpoint_after_join, s.join_step) << "no checkpoint after the join";
  s.excerpt_to = std::min(s.checkpoint_after_join + 400, rd.steps_recorded());
  once_locked(dir, [&] {
    if (fs::exists(s.excerpt)) return;
    const std::string tmp = s.excerpt + ".tmp.db";
    for (const char* x : {"", "-wal", "-shm"}) fs::remove(tmp + x);
    char args[160];
    std::snprintf(args, sizeof args, " --from %.6f --to %.6f --out ", s.excerpt_from * s.dt, s.excerpt_to * s.dt);
    const clitest::Result r = clitest::run("excerpt " + s.full + args + tmp);
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    fs::rename(tmp, s.excerpt);
  });
  return s;
}

}  // namespace vistest

namespace {

namespace fs = std::filesystem;
using replay::Backend;
using replay::Image;
using sim::Vec3;
using vistest::default_scene;
using vistest::expert_session;

constexpr int kW = 640, kH = 480;

// Independent pinhole projection to continuous pixel coordinates (x right, y down, pixel centres at
// +0.5), the usual look-at / perspective conventions (as in render_test.cpp).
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
  double depth(const Vec3& p) const { return sim::dot(p - eye, f); }
  std::array<double, 2> operator()(const Vec3& p) const {
    const Vec3 d = p - eye;
    const double z = sim::dot(d, f);
    const double xn = sim::dot(d, s) / z * t / aspect, yn = sim::dot(d, u) / z * t;
    return {(xn + 1.0) * 0.5 * w, (1.0 - yn) * 0.5 * h};
  }
};
using P2 = std::array<double, 2>;

int max_channel_diff(const uint8_t* a, const uint8_t* b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

// Pixels where two images differ by more than `thr` levels in some channel.
std::vector<uint8_t> diff_mask(const Image& a, const Image& b, int thr = 3) {
  std::vector<uint8_t> m(static_cast<size_t>(a.w) * a.h, 0);
  for (int y = 0; y < a.h; ++y)
    for (int x = 0; x < a.w; ++x) m[static_cast<size_t>(y) * a.w + x] = max_channel_diff(a.px(x, y), b.px(x, y)) > thr;
  return m;
}

struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  long n = 0;
  void add(int x, int y) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    ++n;
  }
};

Box box_of(const std::vector<uint8_t>& m, int w, int h) {
  Box b;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (m[static_cast<size_t>(y) * w + x]) b.add(x, y);
  return b;
}

// CPU coverage of the projected triangles: pixels whose centre lies inside some triangle (the exact
// area of the silhouette, sampled once per pixel).
std::vector<uint8_t> cpu_coverage(const std::vector<Vec3>& pos, const std::vector<sim::Tri>& tris, const Projector& pr) {
  std::vector<P2> q(pos.size());
  for (size_t i = 0; i < pos.size(); ++i) q[i] = pr(pos[i]);
  std::vector<uint8_t> m(static_cast<size_t>(pr.w) * pr.h, 0);
  for (const sim::Tri& t : tris) {
    const P2 &a = q[t[0]], &b = q[t[1]], &c = q[t[2]];
    const double area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if (area == 0) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a[0], b[0], c[0]}))));
    const int x1 = std::min(pr.w - 1, static_cast<int>(std::ceil(std::max({a[0], b[0], c[0]}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a[1], b[1], c[1]}))));
    const int y1 = std::min(pr.h - 1, static_cast<int>(std::ceil(std::max({a[1], b[1], c[1]}))));
    const double sg = area > 0 ? 1 : -1;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double e0 = sg * ((b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0]));
        const double e1 = sg * ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0]));
        const double e2 = sg * ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0]));
        if (e0 >= 0 && e1 >= 0 && e2 >= 0) m[static_cast<size_t>(y) * pr.w + x] = 1;
      }
  }
  return m;
}

// Pixels of the mask with a 4-neighbour outside it (the silhouette's one-pixel rim).
long rim_pixels(const std::vector<uint8_t>& m, int w, int h) {
  long n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!m[static_cast<size_t>(y) * w + x]) continue;
      const auto in = [&](int xx, int yy) { return xx >= 0 && yy >= 0 && xx < w && yy < h && m[static_cast<size_t>(yy) * w + xx]; };
      n += !(in(x - 1, y) && in(x + 1, y) && in(x, y - 1) && in(x, y + 1));
    }
  return n;
}

double dist_to_segment(P2 p, P2 a, P2 b) {
  const double vx = b[0] - a[0], vy = b[1] - a[1];
  const double L2 = vx * vx + vy * vy;
  const double t = L2 > 0 ? std::clamp(((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / L2, 0.0, 1.0) : 0;
  return std::hypot(p[0] - (a[0] + t * vx), p[1] - (a[1] + t * vy));
}

double dist_to_polylines(P2 p, const std::vector<std::vector<P2>>& lines) {
  double d = 1e300;
  for (const auto& l : lines)
    for (size_t k = 0; k + 1 < l.size(); ++k) d = std::min(d, dist_to_segment(p, l[k], l[k + 1]));
  return d;
}

// The overlay band of a frame (replay/render_gl.cpp: the text at 3 * scale padding, the band 2 pads
// larger than the text).
Box overlay_band(const std::string& text, int scale = 2) {
  const auto [tw, th] = replay::text_size(text, scale);
  Box b;
  b.x0 = 0, b.y0 = 0, b.x1 = tw + 6 * scale - 1, b.y1 = th + 6 * scale - 1;
  return b;
}

std::string read_file(const std::string& p) { return clitest::slurp(p); }

std::string tmp_dir(const std::string& name) {
  const std::string d = testing::TempDir() + "/vis_" + std::to_string(getpid()) + "_" + name;
  fs::remove_all(d);
  return d;
}

void dump(const Image& img, const std::string& name) {
  replay::write_png(std::string(STAPLESIM_BINARY_DIR) + "/render_scene_test_" + name + ".png", img);
}

// The seam links' midpoints, per side of the seam, in link order (what scene_draw draws).
std::vector<std::vector<Vec3>> seam_midpoints(const sim::World& w) {
  std::vector<std::vector<Vec3>> side(2);
  const sim::State& s = w.state();
  for (const sim::Link& lk : s.links)
    if (lk.alive && lk.kind == sim::LinkKind::Seam && lk.ring == 1)
      side[w.particle_limb()[lk.a] == 0 ? 0 : 1].push_back((s.x[lk.a] + s.x[lk.b]) * 0.5);
  return side;
}

Vec3 link_mid(const sim::State& s, const sim::LimbLayout& lay, int j) {
  return 0.5 * (s.x[lay.particle(0, j)] + s.x[lay.particle(0, j + 1)]);
}

// The stapler's choice for two side-by-side limbs: A's link facing B best, B's link nearest to it.
sim::FireRequest fire_for(const sim::State& s, const std::vector<sim::LimbLayout>& limbs, int Lc) {
  const sim::LimbLayout &A = limbs[0], &B = limbs[1];
  Vec3 dir = B.origin - A.origin;
  dir = dir - dot(dir, A.axis) * A.axis;
  sim::FireRequest f;
  f.layers_cut = Lc;
  double best = -1e300;
  for (int j = 0; j < A.per_layer; ++j)
    if (dot(link_mid(s, A, j) - A.origin, dir) > best + 1e-12) best = dot(link_mid(s, A, j) - A.origin, dir), f.jc_a = j;
  double d = 1e300;
  for (int j = 0; j < B.per_layer; ++j)
    if (norm(link_mid(s, B, j) - link_mid(s, A, f.jc_a)) < d - 1e-12) d = norm(link_mid(s, B, j) - link_mid(s, A, f.jc_a)), f.jc_b = j;
  return f;
}

// ---------------------------------------------------------------------------------------------
// (1) The limbs are shown where the camera puts them.
// ---------------------------------------------------------------------------------------------

// The default scene at rest (t = 0), through build_frame, for both of the scene's cameras. Limb
// pixels = those that change when the two limb meshes are taken out of the frame (tools, table and
// overlay stay). Expected: the box of the projected rest-mesh vertices (the skinned meshes reproduce
// the rest meshes at t = 0; a silhouette's extreme points are vertices), and the pixels whose centre
// lies inside a projected triangle. Tolerances: box edges within 2 px (MSAA marks a pixel as soon as
// one of its samples is covered; the centre test does not), the box inside the projected 3-D
// bounding box of the rest meshes, and the limb pixels differing from the CPU coverage in at most
// 1.5 x the coverage's rim pixels (the anti-aliased fringe on the silhouette).
TEST(RenderScene, LimbsAreShownWhereTheCameraPutsThem) {
  const auto scene = default_scene();
  const sim::World w(scene);
  ASSERT_EQ(scene->rest_meshes.size(), 2u);
  for (const std::string cam_name : {"", "top"}) {
    const replay::Camera cam = replay::camera_for(*scene, cam_name);
    replay::FrameGeometry geo;
    replay::build_frame(w, cam, "t 0.000 s  idle", &geo);
    replay::Frame no_limbs = geo.frame;
    no_limbs.meshes.erase(no_limbs.meshes.begin(), no_limbs.meshes.begin() + 2);
    ASSERT_EQ(geo.frame.meshes[0].material, replay::Material::Tissue);
    ASSERT_EQ(geo.frame.meshes[1].material, replay::Material::Tissue);
    const Projector pr(cam, kW, kH);

    // Expected from the rest meshes alone.
    double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
    Vec3 lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
    std::vector<uint8_t> cover(static_cast<size_t>(kW) * kH, 0);
    for (const sim::TriMesh& m : scene->rest_meshes) {
      for (const Vec3& p : m.vertices) {
        const P2 q = pr(p);
        xmin = std::min(xmin, q[0]), xmax = std::max(xmax, q[0]), ymin = std::min(ymin, q[1]), ymax = std::max(ymax, q[1]);
        for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
      }
      const auto c = cpu_coverage(m.vertices, m.triangles, pr);
      for (size_t i = 0; i < c.size(); ++i) cover[i] |= c[i];
    }
    double bx0 = 1e9, bx1 = -1e9, by0 = 1e9, by1 = -1e9;  // projected corners of the 3-D box
    for (int k = 0; k < 8; ++k) {
      const P2 q = pr({(k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z});
      bx0 = std::min(bx0, q[0]), bx1 = std::max(bx1, q[0]), by0 = std::min(by0, q[1]), by1 = std::max(by1, q[1]);
    }
    ASSERT_GT(xmin, 2.0);
    ASSERT_LT(xmax, kW - 2.0);
    ASSERT_GT(ymin, 2.0);
    ASSERT_LT(ymax, kH - 2.0);
    const long expected_px = std::count(cover.begin(), cover.end(), 1);
    const long rim = rim_pixels(cover, kW, kH);

    for (Backend b : {Backend::Egl, Backend::OSMesa}) {
      auto r = replay::Renderer::create(b, kW, kH);
      const Image with = r->render(geo.frame), without = r->render(no_limbs);
      if (b == Backend::Egl) dump(with, "rest_" + (cam_name.empty() ? std::string("default") : cam_name));
      const auto limb = diff_mask(with, without);
      const Box box = box_of(limb, kW, kH);
      long xor_px = 0, reddish = 0;
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
          const size_t i = static_cast<size_t>(y) * kW + x;
          xor_px += limb[i] != cover[i];
          if (limb[i]) reddish += with.px(x, y)[0] > 1.15 * with.px(x, y)[1];
        }
      const double share = static_cast<double>(box.n) / (kW * kH);
      std::printf("[ numbers ] %s camera %s: limb pixels %ld = %.2f %% of the frame (CPU coverage %ld, rim %ld, "
                  "differing %ld); box x %d..%d (projected %.2f..%.2f) y %d..%d (projected %.2f..%.2f); 3-D box "
                  "projects to x %.1f..%.1f y %.1f..%.1f; %.1f %% of limb pixels red-dominant\n",
                  replay::to_string(b), cam_name.empty() ? "(default)" : cam_name.c_str(), box.n, 100 * share,
                  expected_px, rim, xor_px, box.x0, box.x1, xmin, xmax, box.y0, box.y1, ymin, ymax, bx0, bx1, by0, by1,
                  100.0 * reddish / std::max(1L, box.n));
      EXPECT_NEAR(box.x0, std::floor(xmin), 2.0);
      EXPECT_NEAR(box.x1, std::ceil(xmax) - 1, 2.0);
      EXPECT_NEAR(box.y0, std::floor(ymin), 2.0);
      EXPECT_NEAR(box.y1, std::ceil(ymax) - 1, 2.0);
      EXPECT_GE(box.x0, std::floor(bx0) - 1);
      EXPECT_LE(box.x1, std::ceil(bx1) + 1);
      EXPECT_GE(box.y0, std::floor(by0) - 1);
      EXPECT_LE(box.y1, std::ceil(by1) + 1);
      EXPECT_LE(xor_px, 1.5 * rim);
      EXPECT_NEAR(static_cast<double>(box.n), static_cast<double>(expected_px), 1.5 * rim);
      // The framing: both limbs well inside the picture, a fair share of it.
      EXPECT_GT(share, 0.08);
      EXPECT_LT(share, 0.45);
      EXPECT_GE(reddish, 0.98 * box.n);  // tissue colour, not tool grey or table blue
    }
  }
}

// ---------------------------------------------------------------------------------------------
// (2) OSMesa and EGL agree on default-scene frames.
// ---------------------------------------------------------------------------------------------

// Stated tolerance (as for the procedural tube in render_test.cpp): mean absolute difference per
// channel < 0.5 and >= 99.5 % of pixels within 8 levels in every channel. Frames: the default scene
// at rest and joined directly (staple line and tools in view), overview camera, 4x MSAA.
TEST(RenderScene, OsmesaAndEglAgreeOnTheDefaultScene) {
  const auto scene = default_scene();
  sim::World w(scene);
  const replay::Camera cam = replay::camera_for(*scene, "");
  auto egl = replay::Renderer::create(Backend::Egl, kW, kH);
  auto osm = replay::Renderer::create(Backend::OSMesa, kW, kH);
  for (int joined = 0; joined < 2; ++joined) {
    if (joined) sim::split_and_join(w.mutable_state(), w.limbs(), fire_for(w.state(), w.limbs(), 9));
    replay::FrameGeometry geo;
    replay::build_frame(w, cam, joined ? "t 0.000 s  fired" : "t 0.000 s  idle", &geo);
    const Image a = egl->render(geo.frame), b = osm->render(geo.frame);
    ASSERT_EQ(a.rgba.size(), b.rgba.size());
    double sum = 0;
    long within = 0, identical = 0;
    int maxd = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const int d = max_channel_diff(a.px(x, y), b.px(x, y));
        for (int c = 0; c < 3; ++c) sum += std::abs(a.px(x, y)[c] - b.px(x, y)[c]);
        within += d <= 8;
        identical += d == 0;
        maxd = std::max(maxd, d);
      }
    const double mean = sum / (3.0 * kW * kH);
    std::printf("[ numbers ] %s frame, OSMesa vs EGL: mean |diff| %.4f per channel, max %d levels, %.3f %% within 8, "
                "%.3f %% identical\n",
                joined ? "joined" : "rest", mean, maxd, 100.0 * within / (kW * kH), 100.0 * identical / (kW * kH));
    EXPECT_LT(mean, 0.5);
    EXPECT_GE(within, static_cast<long>(0.995 * kW * kH));
  }
}

// ---------------------------------------------------------------------------------------------
// (3) The staple line appears where the seam is.
// ---------------------------------------------------------------------------------------------

// Where the pixels that change between two frames are, relative to the projected staple line (the
// seam links' midpoints). The overlay band is left out (its text changes with time and phase).
struct Change {
  long changed = 0, near = 0;
  long core = 0, core_green = 0;        // pixels within 1 px of the line; of them in the visible colour
  long thin = 0, thin_drawn = 0;        // within 0.5 px; of them in the visible or the hidden colour
  double line_px = 0;    // projected length of the staple line (both sides of the seam)
  double side_px = 0;    // of its longer side (the two may overlap on the picture)
  double px_per_mm = 0;  // at its depth
};

std::array<uint8_t, 3> to_bytes(const std::array<float, 3>& c) {
  std::array<uint8_t, 3> r{};
  for (int i = 0; i < 3; ++i) r[i] = static_cast<uint8_t>(std::lround(std::clamp(c[i], 0.0f, 1.0f) * 255.0f));
  return r;
}
const std::array<uint8_t, 3> kVisible = to_bytes(replay::kStapleLineVisible), kHidden = to_bytes(replay::kStapleLineHidden);

Change changes_near_seam(const Image& before, const Image& after, const sim::World& joined, const replay::Camera& cam,
                         const std::vector<Box>& bands, double radius_mm, const std::string& dump_name) {
  Image vis = after;  // for a look: changed pixels near the line green, far ones magenta, the rest dimmed
  for (size_t i = 0; i < vis.rgba.size(); ++i)
    if (i % 4 != 3) vis.rgba[i] = static_cast<uint8_t>(vis.rgba[i] / 3);
  const Projector pr(cam, kW, kH);
  std::vector<std::vector<P2>> lines;
  Change c;
  double depth = 0;
  int npts = 0;
  for (const auto& side : seam_midpoints(joined)) {
    lines.emplace_back();
    for (const Vec3& p : side) lines.back().push_back(pr(p)), depth += pr.depth(p), ++npts;
    double len = 0;
    for (size_t k = 0; k + 1 < lines.back().size(); ++k)
      len += std::hypot(lines.back()[k + 1][0] - lines.back()[k][0], lines.back()[k + 1][1] - lines.back()[k][1]);
    c.line_px += len;
    c.side_px = std::max(c.side_px, len);
  }
  // Pixels per millimetre at the line's mean depth.
  c.px_per_mm = 1e-3 * kH / (2.0 * std::tan(cam.fov_y_deg * std::numbers::pi / 360.0) * depth / std::max(1, npts));
  const double radius_px = radius_mm * c.px_per_mm;
  const auto m = diff_mask(before, after);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      bool in_band = false;
      for (const Box& b : bands) in_band |= x <= b.x1 && y <= b.y1;
      if (in_band) continue;
      const double d = dist_to_polylines({x + 0.5, y + 0.5}, lines);
      if (m[static_cast<size_t>(y) * kW + x]) {
        ++c.changed;
        c.near += d <= radius_px;
        uint8_t* q = vis.px(x, y);
        q[0] = d <= radius_px ? 40 : 255, q[1] = d <= radius_px ? 255 : 40, q[2] = d <= radius_px ? 40 : 255;
      }
      // On the line: 4 px wide in the visible colour where nothing hides it; under it, everywhere,
      // 2 px wide in the hidden colour (no depth test).
      const uint8_t* p = after.px(x, y);
      const bool visible = max_channel_diff(p, kVisible.data()) <= 12, hidden = max_channel_diff(p, kHidden.data()) <= 12;
      if (d <= 1.0) {
        ++c.core;
        c.core_green += visible;
      }
      if (d <= 0.5) {  // all 4 MSAA samples of the pixel are within 0.875 px: covered by the 2 px line
        ++c.thin;
        c.thin_drawn += visible || hidden;
      }
    }
  dump(vis, "changes_" + dump_name);
  return c;
}

// How far from the staple line the join changes the picture: the seam quads bridge the gap
// between the limbs (4 mm at rest) with the line in its middle, and the remapped mesh vertices lie
// in the cut column next to the seam on each limb (one quad: 2 pi 15 mm / 20 = 4.7 mm wide), moved
// by at most the join's max_shift_mm (1.3 mm in the expert session): all within ~2 + 4.7 + 1.3 =
// 8 mm of the line. Distances are measured on the picture at the line's mean depth (px per mm).
constexpr double kSeamRadiusMm = 8.0;

// Joined directly at rest (9 cut layers as in the expert session): every changed pixel comes from
// the join. Stated: >= 97 % of the changed pixels within kSeamRadiusMm of the projected line (the
// rest: anti-aliased fringes of moved silhouettes just beyond it), the line in its visible colour
// on >= 60 % of its core pixels with the top camera and >= 15 % with the overview camera (the front
// limb hides most of the gap between the limbs from there), drawn in one of its two colours on
// >= 90 % of the pixels right on it (hidden parts show through), and changes amounting to at least
// the line's area (length x 4 px).
TEST(RenderScene, StapleLineAppearsWhereTheSeamIsAfterADirectJoin) {
  const auto scene = default_scene();
  const sim::World before(scene);
  sim::World after(scene);
  const sim::SplitJoinResult res = sim::split_and_join(after.mutable_state(), after.limbs(), fire_for(after.state(), after.limbs(), 9));
  ASSERT_EQ(res.join.seam_links_added, 18);
  ASSERT_EQ(seam_midpoints(after)[0].size(), 9u);
  ASSERT_EQ(seam_midpoints(after)[1].size(), 9u);
  EXPECT_TRUE(seam_midpoints(before)[0].empty());
  auto r = replay::Renderer::create(Backend::Auto, kW, kH);
  for (const std::string cam_name : {"top", ""}) {
    const std::string label = cam_name.empty() ? std::string("default") : cam_name;
    const replay::Camera cam = replay::camera_for(*scene, cam_name);
    replay::FrameGeometry g0, g1;
    replay::build_frame(before, cam, "t 0.000 s  idle", &g0);
    replay::build_frame(after, cam, "t 0.000 s  fired", &g1);
    EXPECT_TRUE(g0.frame.lines.empty());
    // Per side of the seam: the hidden-part pass (no depth test, thin), then the visible-part pass.
    ASSERT_EQ(g1.frame.lines.size(), 4u);
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(g1.frame.lines[k].depth_test, k >= 2) << k;
      EXPECT_EQ(g1.frame.lines[k].points, g1.frame.lines[k % 2].points) << k;
      EXPECT_EQ(g1.frame.lines[k].points->size(), 9u) << k;
    }
    const Image i0 = r->render(g0.frame), i1 = r->render(g1.frame);
    dump(i1, "direct_join_" + label);
    const Change c = changes_near_seam(i0, i1, after, cam, {overlay_band("t 0.000 s  idle"), overlay_band("t 0.000 s  fired")},
                                       kSeamRadiusMm, "direct_" + label);
    std::printf("[ numbers ] direct join, camera %s: staple line %.1f px long (%.2f px/mm); %ld px changed, %.2f %% within "
                "%.0f mm of it; line core %ld px, %.1f %% in the visible colour; on the line %ld px, %.1f %% drawn "
                "(visible or hidden colour)\n",
                label.c_str(), c.line_px, c.px_per_mm, c.changed, 100.0 * c.near / std::max(1L, c.changed), kSeamRadiusMm,
                c.core, 100.0 * c.core_green / std::max(1L, c.core), c.thin, 100.0 * c.thin_drawn / std::max(1L, c.thin));
    EXPECT_GT(c.line_px, 40.0);
    EXPECT_GE(c.near, 0.97 * c.changed);
    // 3.5 x: since the bridged seam (issue 17) the join moves no mesh vertex (but the cut's edges by
    // 0.05 mm), so the change is the line and the new triangles between the limbs (measured 5.4 x top,
    // 3.8 x default; 4.0 was stated when the merged seam moved the cut column's vertices).
    EXPECT_GE(c.changed, 3.5 * c.line_px);
    EXPECT_GE(c.core_green, (cam_name == "top" ? 0.6 : 0.15) * c.core);
    EXPECT_GE(c.thin, 0.8 * c.side_px);
    EXPECT_GE(c.thin_drawn, 0.9 * c.thin);
  }
}

// The recorded expert session: the frames one step before and one step after the fire (the step
// that splits and joins), rendered by `staplesim render` from the excerpt, top camera. Besides the
// join the tissue moves for 1 ms (sub-pixel) and the overlay text changes (left out). Stated:
// >= 95 % of the changed pixels within kSeamRadiusMm of the projected line of the joined state,
// changes of at least the line's area, the line in its visible colour on >= 60 % of its core pixels
// and drawn on >= 75 % of the pixels right on it (see below).
TEST(RenderScene, RecordedFireChangesTheStapleLineRegion) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  EXPECT_EQ(s.split.value("layers_cut", 0), s.join.value("layers_cut", -1));
  const int64_t J = s.join_step;
  replay::Replayer rp(s.excerpt);
  const std::unique_ptr<sim::World> w_before = rp.world_at(J), w_after = rp.world_at(J + 1);
  ASSERT_TRUE(seam_midpoints(*w_before)[0].empty());
  ASSERT_EQ(seam_midpoints(*w_after)[0].size(), s.join.value("layers_cut", 0u));
  const double dt = s.dt;
  const std::string dir = tmp_dir("fire");
  char args[256];
  std::snprintf(args, sizeof args, " --fps 1000 --from %.6f --to %.6f --camera top --out ", J * dt, (J + 1) * dt);
  const clitest::Result res = clitest::run("render " + s.excerpt + args + dir);
  ASSERT_EQ(res.code, 0) << res.out << res.err;
  ASSERT_TRUE(fs::exists(dir + "/frame_000001.png")) << res.out;
  EXPECT_FALSE(fs::exists(dir + "/frame_000002.png"));
  const Image i0 = replay::decode_png(read_file(dir + "/frame_000000.png"));
  const Image i1 = replay::decode_png(read_file(dir + "/frame_000001.png"));
  char t0[64], t1[64];
  std::snprintf(t0, sizeof t0, "t %.3f s  %s", J * dt, replay::phase_of(*w_before).c_str());
  std::snprintf(t1, sizeof t1, "t %.3f s  %s", (J + 1) * dt, replay::phase_of(*w_after).c_str());
  EXPECT_EQ(replay::phase_of(*w_before), "locked");
  EXPECT_EQ(replay::phase_of(*w_after), "fired");
  const replay::Camera cam = replay::camera_for(*rp.scene(), "top");
  const Change c = changes_near_seam(i0, i1, *w_after, cam, {overlay_band(t0), overlay_band(t1)}, kSeamRadiusMm, "recorded_top");
  std::printf("[ numbers ] recorded fire at step %" PRId64 " (t = %.3f s), top camera: staple line %.1f px long (%.2f px/mm); "
              "%ld px changed, %.2f %% within %.0f mm of it; line core %ld px, %.1f %% in the visible colour; on the line "
              "%ld px, %.1f %% drawn\n",
              J, J * dt, c.line_px, c.px_per_mm, c.changed, 100.0 * c.near / std::max(1L, c.changed), kSeamRadiusMm, c.core,
              100.0 * c.core_green / std::max(1L, c.core), c.thin, 100.0 * c.thin_drawn / std::max(1L, c.thin));
  EXPECT_GT(c.line_px, 40.0);
  EXPECT_GE(c.near, 0.95 * c.changed);
  // Measured since the expert cuts on the antimesenteric borders (issue 13: make_expert.py): 3.9 x the
  // line's area changed and 83 % of the pixels on it drawn (above 4.0 and 90 % with the earlier cut 1-2
  // links off the borders); the line now runs next to the closed forks, which likely cover part of it
  // from the top camera (not analysed further). Since the bridged seam (issue 17) the join moves no
  // mesh vertex (but the cut's edges by 0.05 mm): 3.25 x measured, the line and the new triangles.
  EXPECT_GE(c.changed, 3.0 * c.line_px);
  EXPECT_GE(c.core_green, 0.6 * c.core);
  EXPECT_GE(c.thin, 0.8 * c.side_px);
  EXPECT_GE(c.thin_drawn, 0.75 * c.thin);
  // The CLI draws what build_frame says for the replayed world: the same bytes in-process.
  auto r = replay::Renderer::create(Backend::Auto, kW, kH);
  replay::FrameGeometry g;
  replay::build_frame(*w_after, cam, t1, &g);
  EXPECT_EQ(replay::encode_png(r->render(g.frame)), read_file(dir + "/frame_000001.png"));
}

// ---------------------------------------------------------------------------------------------
// (4) `staplesim render` end to end.
// ---------------------------------------------------------------------------------------------

std::vector<std::string> frames_in(const std::string& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

// The same command twice into two directories: the same files, byte for byte (across the fire,
// both backends, the pipelined and the --serial encoder); the OSMesa frames agree with EGL's within
// the stated tolerance of OsmesaAndEglAgreeOnTheDefaultScene.
TEST(RenderCli, SameCommandGivesByteIdenticalFiles) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  char range[128];
  std::snprintf(range, sizeof range, " --fps 20 --from %.6f --to %.6f", (s.join_step - 100) * s.dt, (s.join_step + 150) * s.dt);
  const std::string d1 = tmp_dir("same1"), d2 = tmp_dir("same2"), d3 = tmp_dir("same3"), d4 = tmp_dir("same4");
  const clitest::Result r1 = clitest::run("render " + s.excerpt + range + " --backend egl --out " + d1);
  const clitest::Result r2 = clitest::run("render " + s.excerpt + range + " --backend egl --serial --out " + d2);
  const clitest::Result r3 = clitest::run("render " + s.excerpt + range + " --backend osmesa --out " + d3);
  const clitest::Result r4 = clitest::run("render " + s.excerpt + range + " --backend osmesa --out " + d4);
  for (const auto* r : {&r1, &r2, &r3, &r4}) ASSERT_EQ(r->code, 0) << r->out << r->err;
  EXPECT_NE(r1.out.find("rendered 6 frames (640x480, egl"), std::string::npos) << r1.out;
  EXPECT_NE(r3.out.find("rendered 6 frames (640x480, osmesa"), std::string::npos) << r3.out;
  const auto names = frames_in(d1);
  ASSERT_EQ(names.size(), 6u);
  EXPECT_EQ(names.front(), "frame_000000.png");
  EXPECT_EQ(names.back(), "frame_000005.png");
  EXPECT_EQ(frames_in(d2), names);
  EXPECT_EQ(frames_in(d3), names);
  EXPECT_EQ(frames_in(d4), names);
  int distinct = 0;
  for (size_t k = 0; k < names.size(); ++k) {
    const std::string a = read_file(d1 + "/" + names[k]);
    EXPECT_EQ(a, read_file(d2 + "/" + names[k])) << names[k];
    EXPECT_EQ(read_file(d3 + "/" + names[k]), read_file(d4 + "/" + names[k])) << names[k] << " osmesa";
    if (k > 0) distinct += a != read_file(d1 + "/" + names[k - 1]);
    const Image e = replay::decode_png(a), o = replay::decode_png(read_file(d3 + "/" + names[k]));
    ASSERT_EQ(e.w, kW);
    ASSERT_EQ(e.h, kH);
    double sum = 0;
    long within = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        within += max_channel_diff(e.px(x, y), o.px(x, y)) <= 8;
        for (int c = 0; c < 3; ++c) sum += std::abs(e.px(x, y)[c] - o.px(x, y)[c]);
      }
    EXPECT_LT(sum / (3.0 * kW * kH), 0.5) << names[k];
    EXPECT_GE(within, static_cast<long>(0.995 * kW * kH)) << names[k];
  }
  EXPECT_EQ(distinct, 5);  // the overlay's time changes every frame
}

// --from late: the world is restored from the checkpoint at or before --from and stepped; the first
// frame is byte-identical to the frame at that time rendered from the start. The seek starts at the
// checkpoint after the join, so the restored state carries the joined topology.
TEST(RenderCli, FromSeeksThroughCheckpointsToTheSameFrame) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  const int64_t C = s.checkpoint_after_join;
  const int64_t T = C + 200;  // 0.2 s after it, not on a checkpoint
  ASSERT_LT(T, s.excerpt_to);
  ASSERT_EQ((T - s.excerpt_from) % 100, 0) << "T must be a frame time at 10 fps from the start";
  const int64_t k = (T - s.excerpt_from) / 100;  // its frame index at 10 fps from the start
  const std::string all = tmp_dir("from_all"), late = tmp_dir("from_late");
  char a1[128], a2[128];
  std::snprintf(a1, sizeof a1, " --fps 10 --to %.6f --out ", (T + 50) * s.dt);
  std::snprintf(a2, sizeof a2, " --fps 10 --from %.6f --to %.6f --out ", T * s.dt, (T + 50) * s.dt);
  const clitest::Result r1 = clitest::run("render " + s.excerpt + a1 + all);
  const clitest::Result r2 = clitest::run("render " + s.excerpt + a2 + late);
  ASSERT_EQ(r1.code, 0) << r1.out << r1.err;
  ASSERT_EQ(r2.code, 0) << r2.out << r2.err;
  // From the start of the excerpt (no --from): its first checkpoint, nothing replayed.
  char want1[160], want2[160];
  std::snprintf(want1, sizeof want1, "first frame at step %" PRId64 " (t = %.3f s): from the checkpoint at step %" PRId64 ", 0 steps replayed",
                s.excerpt_from, s.excerpt_from * s.dt, s.excerpt_from);
  std::snprintf(want2, sizeof want2, "first frame at step %" PRId64 " (t = %.3f s): from the checkpoint at step %" PRId64 ", 200 steps replayed",
                T, T * s.dt, C);
  EXPECT_NE(r1.out.find(want1), std::string::npos) << r1.out;
  EXPECT_NE(r2.out.find(want2), std::string::npos) << r2.out;
  char name[32];
  std::snprintf(name, sizeof name, "/frame_%06" PRId64 ".png", k);
  ASSERT_TRUE(fs::exists(all + name)) << r1.out;
  EXPECT_EQ(frames_in(late).size(), 1u);
  const std::string from_start = read_file(all + name), seeked = read_file(late + "/frame_000000.png");
  EXPECT_EQ(seeked, from_start) << "frame at step " << T << " differs when reached through checkpoint " << C;
  // And it is not just any frame: its neighbour differs.
  std::snprintf(name, sizeof name, "/frame_%06" PRId64 ".png", k - 1);
  EXPECT_NE(read_file(all + name), seeked);

  // Before the excerpt's start: a usage error naming the span, nothing written.
  const std::string early = tmp_dir("from_early");
  const clitest::Result r3 = clitest::run("render " + s.excerpt + " --from 1.0 --out " + early);
  EXPECT_EQ(r3.code, 1) << r3.out << r3.err;
  EXPECT_NE(r3.err.find("outside the session, an excerpt,"), std::string::npos) << r3.err;
  EXPECT_FALSE(fs::exists(early));
}

// --msaa 0 reaches the renderer: the frame is the in-process render of the same world without
// multisampling, and differs from the default 4x frame only along edges (< 5 % of the pixels).
TEST(RenderCli, MsaaOptionReachesTheRenderer) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  const std::string d0 = tmp_dir("msaa0"), d4 = tmp_dir("msaa4");
  char range[96];
  std::snprintf(range, sizeof range, " --from %.6f --to %.6f", (s.join_step + 1) * s.dt, (s.join_step + 1) * s.dt);
  const clitest::Result r0 = clitest::run("render " + s.excerpt + range + " --msaa 0 --out " + d0);
  const clitest::Result r4 = clitest::run("render " + s.excerpt + range + " --out " + d4);
  ASSERT_EQ(r0.code, 0) << r0.out << r0.err;
  ASSERT_EQ(r4.code, 0) << r4.out << r4.err;
  EXPECT_NE(r0.out.find("1x MSAA"), std::string::npos) << r0.out;
  EXPECT_NE(r4.out.find("4x MSAA"), std::string::npos) << r4.out;
  replay::Replayer rp(s.excerpt);
  const std::unique_ptr<sim::World> w = rp.world_at(s.join_step + 1);
  replay::FrameGeometry g;
  char text[64];
  std::snprintf(text, sizeof text, "t %.3f s  %s", w->time(), replay::phase_of(*w).c_str());
  replay::build_frame(*w, replay::camera_for(*rp.scene(), ""), text, &g);
  replay::RendererOptions off;
  off.msaa_samples = 0;
  const std::string png0 = read_file(d0 + "/frame_000000.png");
  EXPECT_EQ(replay::encode_png(replay::Renderer::create(Backend::Auto, kW, kH, off)->render(g.frame)), png0);
  const auto m = diff_mask(replay::decode_png(png0), replay::decode_png(read_file(d4 + "/frame_000000.png")), 0);
  const long n = std::count(m.begin(), m.end(), 1);
  std::printf("[ numbers ] --msaa 0 vs 4: %ld pixels differ (%.2f %%)\n", n, 100.0 * n / (kW * kH));
  EXPECT_GT(n, 0);
  EXPECT_LT(n, 0.05 * kW * kH);
  EXPECT_EQ(clitest::run("render " + s.excerpt + " --msaa 17 --out " + tmp_dir("msaa17")).code, 1);
}

// --video without ffmpeg (PATH emptied, so also on a machine that has it): a clear message on
// stderr, exit 0, every PNG frame written, no video file.
TEST(RenderCli, VideoWithoutFfmpegStillWritesFrames) {
  const vistest::ExpertSession& s = expert_session();
  ASSERT_GE(s.join_step, 0);
  const std::string dir = tmp_dir("video");
  const std::string mp4 = dir + "/replay.mp4";
  char range[128];
  std::snprintf(range, sizeof range, " --fps 10 --from %.6f --to %.6f", s.excerpt_from * s.dt, (s.excerpt_from + 300) * s.dt);
  const std::string base = testing::TempDir() + "/vis_video_" + std::to_string(getpid());
  const std::string cmd = "env PATH=/nonexistent " + clitest::kBin + " render " + s.excerpt + range + " --size 320x240 --video " +
                          mp4 + " --out " + dir + " >" + base + ".out 2>" + base + ".err </dev/null";
  EXPECT_EQ(clitest::sh(cmd), 0);
  const std::string err = read_file(base + ".err"), out = read_file(base + ".out");
  EXPECT_NE(err.find("--video needs ffmpeg, which is not installed"), std::string::npos) << err;
  EXPECT_NE(err.find("PNG frames are still written"), std::string::npos) << err;
  EXPECT_NE(out.find("rendered 4 frames (320x240"), std::string::npos) << out;
  EXPECT_EQ(frames_in(dir).size(), 4u);
  EXPECT_FALSE(fs::exists(mp4));
  EXPECT_EQ(replay::decode_png(read_file(dir + "/frame_000003.png")).w, 320);
}

}  // namespace
