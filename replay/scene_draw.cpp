#include "replay/scene_draw.hpp"

#include <algorithm>
#include <cmath>

#include "sim/error.hpp"
#include "sim/tool_geometry.hpp"

namespace replay {

namespace {

// Rendering does not feed the state: libm is fine here.
void add_box(const sim::Box& b, std::vector<sim::Vec3>& p, std::vector<sim::Tri>& t) {
  const uint32_t base = static_cast<uint32_t>(p.size());
  for (int k = 0; k < 8; ++k) {
    const sim::Vec3 local{(k & 1) ? 2 * b.half.x : 0.0, (k & 2) ? b.half.y : -b.half.y, (k & 4) ? b.half.z : -b.half.z};
    p.push_back(b.origin + sim::rotate(b.q, local));
  }
  // Faces counter-clockwise seen from outside.
  const int f[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  for (const auto& q : f) {
    t.push_back({base + q[0], base + q[1], base + q[2]});
    t.push_back({base + q[0], base + q[2], base + q[3]});
  }
}

void add_capsule(const sim::Capsule& c, std::vector<sim::Vec3>& p, std::vector<sim::Tri>& t) {
  // A cylinder with hemispherical-ish end fans: 12 around, enough at a few millimetres.
  const int n = 12;
  const sim::Vec3 ax = c.b - c.a;
  const double len = sim::norm(ax);
  const sim::Vec3 d = len > 0 ? ax / len : sim::Vec3{1, 0, 0};
  const sim::Vec3 any = std::fabs(d.z) < 0.9 ? sim::Vec3{0, 0, 1} : sim::Vec3{1, 0, 0};
  const sim::Vec3 u = sim::normalized(sim::cross(d, any)), v = sim::cross(d, u);
  const uint32_t base = static_cast<uint32_t>(p.size());
  for (int end = 0; end < 2; ++end)
    for (int k = 0; k < n; ++k) {
      const double a = 2 * M_PI * k / n;
      p.push_back((end ? c.b : c.a) + (u * std::cos(a) + v * std::sin(a)) * c.radius);
    }
  const uint32_t tip_a = static_cast<uint32_t>(p.size());
  p.push_back(c.a - d * c.radius);
  p.push_back(c.b + d * c.radius);
  for (int k = 0; k < n; ++k) {
    const uint32_t k1 = (k + 1) % n;
    t.push_back({base + k, base + n + k, base + n + k1});
    t.push_back({base + k, base + n + k1, base + k1});
    t.push_back({tip_a, base + k, base + k1});
    t.push_back({tip_a + 1, base + n + k1, base + n + k});
  }
}

}  // namespace

Camera camera_for(const sim::Scene& sc, const std::string& name) {
  Camera cam;
  const sim::CameraSpec* spec = nullptr;
  for (const sim::CameraSpec& c : sc.cameras)
    if (name.empty() || c.name == name) { spec = &c; break; }
  if (!name.empty() && !spec) {
    std::string known;
    for (const sim::CameraSpec& c : sc.cameras) known += (known.empty() ? "" : ", ") + c.name;
    throw sim::InputError(sc.path, "cameras", "no camera named \"" + name + "\" (the scene has: " +
                                                   (known.empty() ? "none" : known) + ")");
  }
  if (spec) {
    cam.eye = spec->eye;
    cam.target = spec->target;
    cam.up = spec->up;
    cam.fov_y_deg = spec->fov_y_deg;
    return cam;
  }
  // Default: frame the rest meshes from the front-left, above.
  sim::Vec3 lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
  for (const sim::TriMesh& m : sc.rest_meshes)
    for (const sim::Vec3& p : m.vertices)
      for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
  const sim::Vec3 c = (lo + hi) * 0.5;
  const double r = 0.5 * sim::norm(hi - lo);
  cam.target = c;
  cam.eye = c + sim::normalized(sim::Vec3{-0.55, -0.75, 0.65}) * (r / std::tan(0.5 * cam.fov_y_deg * M_PI / 180) * 1.1);
  return cam;
}

std::string phase_of(const sim::World& w) {
  const sim::State& s = w.state();
  uint32_t all = 0;
  for (const sim::ToolState& t : s.tools) all |= t.flags;
  if (all & sim::kToolFired) return "fired";
  if (all & sim::kToolLocked) return "locked";
  if (all & sim::kToolInserted) return "inserting";
  if (all & sim::kToolGrasping) return "grasping";
  return "idle";
}

void build_frame(const sim::World& w, const Camera& cam, const std::string& overlay, FrameGeometry* g) {
  const sim::Scene& sc = w.scene();
  const sim::State& s = w.state();
  const size_t nl = sc.limbs.size();
  g->positions.assign(nl, {});
  g->triangles.assign(nl, {});
  g->lines.clear();
  for (size_t l = 0; l < nl; ++l) {
    w.skinned_vertices(l, g->positions[l]);
    g->triangles[l] = s.meshes[l].triangles;
  }
  // Tools.
  std::vector<sim::Vec3> tp;
  std::vector<sim::Tri> tt;
  for (size_t t = 0; t < sc.tools.size(); ++t) {
    const sim::ToolColliders col = sim::tool_colliders(sc.tools[t], s.tools[t]);
    for (const sim::Box& b : col.boxes) add_box(b, tp, tt);
    for (const sim::Capsule& c : col.capsules) add_capsule(c, tp, tt);
  }
  // Table: a square under the limbs.
  std::vector<sim::Vec3> table;
  std::vector<sim::Tri> table_tris;
  if (sc.table.present) {
    const double z = sc.table.height, e = 0.3;
    const sim::Vec3 c = cam.target;
    table = {{c.x - e, c.y - e, z}, {c.x + e, c.y - e, z}, {c.x + e, c.y + e, z}, {c.x - e, c.y + e, z}};
    table_tris = {{0, 1, 2}, {0, 2, 3}};
  }
  // Staple line: the seam links of the join, as two polylines (one per side of the seam) through
  // their midpoints, in layer order.
  std::vector<sim::Vec3> side[2];
  for (const sim::Link& lk : s.links) {
    if (!lk.alive || lk.kind != sim::LinkKind::Seam || lk.ring != 1) continue;
    const int which = w.particle_limb()[lk.a] == 0 ? 0 : 1;
    side[which].push_back((s.x[lk.a] + s.x[lk.b]) * 0.5);
  }
  g->positions.push_back(std::move(tp));
  g->triangles.push_back(std::move(tt));
  g->positions.push_back(std::move(table));
  g->triangles.push_back(std::move(table_tris));
  for (auto& sd : side)
    if (sd.size() >= 2) g->lines.push_back(sd);

  Frame& f = g->frame;
  f = Frame{};
  f.camera = cam;
  const std::array<float, 3> tissue[2] = {{0.86f, 0.52f, 0.50f}, {0.80f, 0.47f, 0.52f}};
  for (size_t l = 0; l < nl; ++l)
    f.meshes.push_back({&g->positions[l], &g->triangles[l], tissue[l % 2], Material::Tissue});
  if (!g->triangles[nl].empty()) f.meshes.push_back({&g->positions[nl], &g->triangles[nl], {0.75f, 0.77f, 0.80f}, Material::Metal});
  if (!g->triangles[nl + 1].empty())
    f.meshes.push_back({&g->positions[nl + 1], &g->triangles[nl + 1], {0.35f, 0.42f, 0.45f}, Material::Table});
  // The staple line lies in the former common wall, between the limbs: from most views tissue hides
  // much of it. It is drawn twice: first thin and dark without the depth test (the hidden parts show
  // through, "x-ray"), then wide and bright with it (the visible parts).
  for (const auto& ln : g->lines) {
    DrawLines d;
    d.points = &ln;
    d.color = kStapleLineHidden;
    d.width_px = 2.0f;
    d.depth_test = false;
    f.lines.push_back(d);
  }
  for (const auto& ln : g->lines) {
    DrawLines d;
    d.points = &ln;
    d.color = kStapleLineVisible;
    d.width_px = 4.0f;
    f.lines.push_back(d);
  }
  f.overlay_text = overlay;
}

}  // namespace replay
