#include "sim/scene.hpp"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "sim/budget.hpp"
#include "sim/input_file.hpp"
#include "sim/json_read.hpp"
#include "sim/mesh_io.hpp"
#include "sim/scene_embedded.hpp"

namespace sim {

const char* integrator_name(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::SymplecticEuler: return "symplectic_euler";
    case IntegratorKind::ImplicitEuler: return "implicit_euler";
    case IntegratorKind::Xpbd: return "xpbd";
  }
  return "?";
}

namespace {

constexpr double kMm = 1e-3;
constexpr double kBig = 1e6;  // mm: one kilometre bounds any sane coordinate

// Regular files only, size-checked before reading (sim/input_file.hpp).
std::string read_file(const std::string& path) { return read_input_file(path, budget::kMaxJsonFileBytes, "scene"); }

std::string dir_of(const std::string& path) {
  const size_t k = path.find_last_of('/');
  return k == std::string::npos ? "." : path.substr(0, k);
}

IntegratorParams parse_integrator(const jr::Node& n) {
  IntegratorParams p;
  n.only({"type", "cg_tolerance", "cg_max_iterations", "threads", "substeps", "iterations"});
  const std::string t = n.at("type").string();
  if (t == "symplectic_euler") p.kind = IntegratorKind::SymplecticEuler;
  else if (t == "implicit_euler") p.kind = IntegratorKind::ImplicitEuler;
  else if (t == "xpbd") p.kind = IntegratorKind::Xpbd;
  else n.at("type").fail("expected \"symplectic_euler\", \"implicit_euler\" or \"xpbd\", found \"" + t + "\"");
  p.cg_tolerance = jr::opt_number(n, "cg_tolerance", p.cg_tolerance, 1e-16, 1.0);
  p.cg_max_iterations = static_cast<int>(jr::opt_integer(n, "cg_max_iterations", p.cg_max_iterations, 1, 100000));
  p.threads = static_cast<int>(jr::opt_integer(n, "threads", p.threads, 0, 2));
  p.substeps = static_cast<int>(jr::opt_integer(n, "substeps", p.substeps, 1, 10000));
  p.iterations = static_cast<int>(jr::opt_integer(n, "iterations", p.iterations, 1, 10000));
  return p;
}

SpringMaterial parse_material(const jr::Node& n) {
  n.only({"stiffness_N_per_m", "damping_N_s_per_m"});
  return {n.at("stiffness_N_per_m").number(0, 1e9), jr::opt_number(n, "damping_N_s_per_m", 0, 0, 1e6)};
}

WallMaterial parse_wall(const jr::Node& n) {
  n.only({"youngs_modulus_kPa", "thickness_mm", "poisson_ratio", "density_kg_m3", "rayleigh_beta_ms"});
  WallMaterial m;
  m.present = true;
  m.youngs_modulus = n.at("youngs_modulus_kPa").number(1e-3, 1e7) * 1e3;
  m.thickness = n.at("thickness_mm").number(1e-3, 100) * kMm;
  m.poisson = jr::opt_number(n, "poisson_ratio", m.poisson, 0, 0.499);
  m.density = jr::opt_number(n, "density_kg_m3", m.density, 1, 1e5);
  m.beta = jr::opt_number(n, "rayleigh_beta_ms", m.beta * 1e3, 0, 1e4) * 1e-3;
  return m;
}

ContactSpec parse_contact(const jr::Node& n) {
  n.only({"stiffness_N_per_m", "damping_N_s_per_m", "thickness_mm", "self", "table_stiffness_N_per_m",
          "table_damping_N_s_per_m", "slip_speed_mm_s", "margin_mm"});
  ContactSpec c;
  c.present = true;
  c.stiffness = jr::opt_number(n, "stiffness_N_per_m", c.stiffness, 0, 1e9);
  c.damping = jr::opt_number(n, "damping_N_s_per_m", c.damping, 0, 1e6);
  c.thickness = n.has("thickness_mm") ? n.at("thickness_mm").number(0, 100) * kMm : -1;
  c.self = jr::opt_bool(n, "self", true);
  c.margin = jr::opt_number(n, "margin_mm", c.margin / kMm, 0, 100) * kMm;
  c.table_stiffness = jr::opt_number(n, "table_stiffness_N_per_m", c.table_stiffness, 0, 1e9);
  c.table_damping = jr::opt_number(n, "table_damping_N_s_per_m", c.table_damping, 0, 1e6);
  c.slip_speed = jr::opt_number(n, "slip_speed_mm_s", c.slip_speed / kMm, 1e-3, 1e6) * kMm;
  return c;
}

TubeParams parse_tube(const jr::Node& n) {
  n.only({"length_mm", "diameter_mm", "around", "along", "irregularity", "radius_noise", "seed", "capped", "capped_far",
          "bend", "bend_offset_mm", "bend_direction_deg", "section", "aspect", "lobes", "lobe_depth"});
  TubeParams t;
  t.length = n.at("length_mm").number(1, 1e4) * kMm;
  t.diameter = n.at("diameter_mm").number(1, 1e3) * kMm;
  t.segments_around = static_cast<int>(jr::opt_integer(n, "around", t.segments_around, 3, 4096));
  t.segments_along = static_cast<int>(jr::opt_integer(n, "along", t.segments_along, 1, 4096));
  if (int64_t{t.segments_around} * t.segments_along > budget::kMaxTubeVertices)
    n.fail("around x along = " + std::to_string(int64_t{t.segments_around} * t.segments_along) +
           " vertices, over the budget of " + std::to_string(budget::kMaxTubeVertices));
  t.irregularity = jr::opt_number(n, "irregularity", 0, 0, 1);
  t.radius_noise = jr::opt_number(n, "radius_noise", 0, 0, 0.5);
  t.seed = static_cast<uint64_t>(jr::opt_integer(n, "seed", 1, 0, INT64_MAX));
  t.capped = jr::opt_bool(n, "capped", false);
  t.capped_far = jr::opt_bool(n, "capped_far", false);
  if (t.capped && t.capped_far) n.at("capped_far").fail("\"capped\" already closes both ends");
  const std::string bend = jr::opt_string(n, "bend", "none");
  if (bend == "arc") t.bend = TubeParams::Bend::Arc;
  else if (bend == "s") t.bend = TubeParams::Bend::S;
  else if (bend != "none") n.at("bend").fail("expected \"none\", \"arc\" or \"s\", found \"" + bend + "\"");
  t.bend_offset = jr::opt_number(n, "bend_offset_mm", 0, -1e4, 1e4) * kMm;
  t.bend_direction_deg = jr::opt_number(n, "bend_direction_deg", 0, -360, 360);
  if (t.bend != TubeParams::Bend::None && t.bend_offset == 0) n.at("bend").fail("a bent tube needs a non-zero bend_offset_mm");
  if (std::fabs(t.bend_offset) > t.length) n.at("bend_offset_mm").fail("expected an offset no larger than length_mm");
  const std::string section = jr::opt_string(n, "section", "circle");
  if (section == "ellipse") t.section = TubeParams::Section::Ellipse;
  else if (section == "lobed") t.section = TubeParams::Section::Lobed;
  else if (section != "circle") n.at("section").fail("expected \"circle\", \"ellipse\" or \"lobed\", found \"" + section + "\"");
  t.aspect = jr::opt_number(n, "aspect", t.aspect, 0.1000001, 1);
  t.lobes = static_cast<int>(jr::opt_integer(n, "lobes", t.lobes, 2, 12));
  t.lobe_depth = jr::opt_number(n, "lobe_depth", t.lobe_depth, 0, 0.3);
  return t;
}

// Where a limb's mesh file comes from: the disk (blobs == nullptr), a session's copies of the files
// (imported), or a session's welded arrays (welded != nullptr: not imported).
struct MeshSource {
  const std::vector<MeshBlob>* blobs = nullptr;
  const std::vector<LimbMesh>* welded = nullptr;
};

void check_welded(const jr::Node& at, const TriMesh& m) {
  if (m.triangles.empty()) at.fail("the session's welded mesh holds no triangles");
  if (static_cast<int64_t>(m.vertices.size()) > budget::kMaxMeshElements ||
      static_cast<int64_t>(m.triangles.size()) > budget::kMaxMeshElements)
    at.fail("the session's welded mesh is over the budget of " + std::to_string(budget::kMaxMeshElements) + " elements");
  for (const Vec3& p : m.vertices)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      at.fail("the session's welded mesh has a non-finite vertex");
  for (const Tri& t : m.triangles)
    for (uint32_t v : t)
      if (v >= m.vertices.size()) at.fail("the session's welded mesh has a vertex index out of range");
}

LimbSpec parse_limb(const jr::Node& n, Scene& sc, const std::string& base_dir, const MeshSource& src, uint32_t index,
                    TriMesh* local_mesh) {
  const std::vector<MeshBlob>* blobs = src.blobs;
  n.only({"name", "mesh", "position_mm", "orientation_wxyz", "grid", "mass_g", "stretch", "bend", "pinned_layers",
          "antimesenteric_index", "particle_radius_mm", "wall"});
  LimbSpec l;
  l.name = n.at("name").string();
  const jr::Node mesh = n.at("mesh");
  mesh.only({"file", "units_mm", "tube"});
  if (mesh.has("file") == mesh.has("tube")) mesh.fail("expected exactly one of \"file\" or \"tube\"");
  if (mesh.has("tube")) {
    if (mesh.has("units_mm")) mesh.at("units_mm").fail("units_mm goes with \"file\", not with \"tube\"");
    l.generated = true;
    l.tube = parse_tube(mesh.at("tube"));
    *local_mesh = make_tube(l.tube);
  } else {
    l.mesh_file = mesh.at("file").string();
    l.mesh_scale = jr::opt_number(mesh, "units_mm", 1, 1e-6, 1e6) * kMm;
    const std::string full = !l.mesh_file.empty() && l.mesh_file[0] == '/' ? l.mesh_file : base_dir + "/" + l.mesh_file;
    std::string bytes;
    bool found = false;
    if (blobs) {
      for (const MeshBlob& b : *blobs)
        if (b.path == l.mesh_file) { bytes = b.bytes; found = true; break; }
      if (!found) mesh.at("file").fail("the session holds no copy of mesh \"" + l.mesh_file + "\"");
    } else {
      try {
        bytes = read_input_file(full, budget::kMaxMeshFileBytes, "mesh");
      } catch (const InputError& e) {
        mesh.at("file").fail("cannot use mesh file \"" + full + "\": " + e.what());
      }
    }
    bool have = false;
    for (const MeshBlob& b : sc.mesh_blobs) have = have || b.path == l.mesh_file;
    if (!have) sc.mesh_blobs.push_back({l.mesh_file, bytes});
    if (src.welded) {
      const LimbMesh* found_w = nullptr;
      for (const LimbMesh& w : *src.welded)
        if (w.limb == index) found_w = &w;
      if (!found_w) mesh.at("file").fail("the session holds no welded mesh for this limb");
      if (found_w->path != l.mesh_file)
        mesh.at("file").fail("the session's welded mesh of this limb is of \"" + found_w->path + "\", the scene names \"" +
                             l.mesh_file + "\"");
      check_welded(mesh.at("file"), found_w->mesh);
      *local_mesh = found_w->mesh;
    } else {
      *local_mesh = load_mesh_from_memory(bytes, full, l.mesh_scale);
    }
  }
  l.position = n.at("position_mm").vec3(-kBig, kBig) * kMm;
  l.orientation = n.has("orientation_wxyz") ? n.at("orientation_wxyz").quat() : Quat{};
  const jr::Node g = n.at("grid");
  g.only({"layers", "particles_per_layer", "rings", "construction"});
  // Default: the paper's straight grid (see README "Limb geometry": the medial-axis grid is opt-in
  // until the seam stops folding triangles over on it).
  const std::string construction = jr::opt_string(g, "construction", "straight");
  l.construction = GridConstruction::Straight;
  if (construction == "medial_axis") l.construction = GridConstruction::MedialAxis;
  else if (construction != "straight")
    g.at("construction").fail("expected \"medial_axis\" or \"straight\", found \"" + construction + "\"");
  l.layers = static_cast<int>(g.at("layers").integer(2, 1000));
  l.per_layer = static_cast<int>(g.at("particles_per_layer").integer(3, 1000));
  l.rings = static_cast<int>(jr::opt_integer(g, "rings", 2, 1, 16));
  if (2 * l.rings > l.per_layer)
    g.at("rings").fail("expected rings <= particles_per_layer / 2 (" + std::to_string(l.per_layer / 2) + ")");
  if (l.rings >= l.layers) g.at("rings").fail("expected rings < layers (" + std::to_string(l.layers) + ")");
  if (n.has("wall")) l.wall = parse_wall(n.at("wall"));
  l.mass_given = n.has("mass_g") || !l.wall.present;
  if (l.mass_given) l.mass = n.at("mass_g").number(1e-6, 1e6) * 1e-3;
  if (n.has("stretch")) l.stretch = parse_material(n.at("stretch"));
  else if (!l.wall.present) n.fail("expected \"stretch\" or \"wall\"");
  l.bend = n.has("bend") ? parse_material(n.at("bend")) : SpringMaterial{};
  if (n.has("pinned_layers")) {
    const jr::Node pl = n.at("pinned_layers");
    std::set<int> seen;
    for (size_t i = 0; i < pl.size(); ++i) {
      const int layer = static_cast<int>(pl.at(i).integer(0, l.layers - 1));
      if (!seen.insert(layer).second) pl.at(i).fail("layer listed twice");
      l.pinned_layers.push_back(layer);
    }
  }
  l.antimesenteric = static_cast<int>(jr::opt_integer(n, "antimesenteric_index", 0, 0, l.per_layer - 1));
  l.particle_radius = jr::opt_number(n, "particle_radius_mm", 2, 0, 1e3) * kMm;
  return l;
}

ToolSpec parse_tool(const jr::Node& n) {
  n.only({"name", "kind", "length_mm", "width_mm", "thickness_mm", "grasp_stiffness_N_per_m",
          "grasp_damping_N_s_per_m", "limb", "start_position_mm", "start_orientation_wxyz"});
  ToolSpec t;
  t.name = n.at("name").string();
  const std::string k = n.at("kind").string();
  if (k == "forceps") t.kind = ToolKind::Forceps;
  else if (k == "stapler_anvil") t.kind = ToolKind::StaplerAnvil;
  else if (k == "stapler_cartridge") t.kind = ToolKind::StaplerCartridge;
  else n.at("kind").fail("expected \"forceps\", \"stapler_anvil\" or \"stapler_cartridge\", found \"" + k + "\"");
  const double def_len = t.kind == ToolKind::Forceps ? 20 : 60;
  t.length = jr::opt_number(n, "length_mm", def_len, 1, 1000) * kMm;
  t.width = jr::opt_number(n, "width_mm", t.kind == ToolKind::Forceps ? 4 : 6, 0.1, 100) * kMm;
  t.thickness = jr::opt_number(n, "thickness_mm", 4, 0.1, 100) * kMm;
  t.grasp_stiffness = jr::opt_number(n, "grasp_stiffness_N_per_m", t.grasp_stiffness, 0, 1e9);
  t.grasp_damping = jr::opt_number(n, "grasp_damping_N_s_per_m", t.grasp_damping, 0, 1e6);
  t.limb = jr::opt_string(n, "limb", "");
  t.start_position = n.at("start_position_mm").vec3(-kBig, kBig) * kMm;
  t.start_orientation = n.has("start_orientation_wxyz") ? n.at("start_orientation_wxyz").quat() : Quat{};
  return t;
}

CameraSpec parse_camera(const jr::Node& n) {
  n.only({"name", "eye_mm", "target_mm", "up", "fov_y_deg"});
  CameraSpec c;
  c.name = n.at("name").string();
  c.eye = n.at("eye_mm").vec3(-kBig, kBig) * kMm;
  c.target = n.at("target_mm").vec3(-kBig, kBig) * kMm;
  if (n.has("up")) c.up = n.at("up").vec3(-1e3, 1e3);
  if (norm2(c.up) == 0) n.at("up").fail("expected a non-zero up vector");
  if (c.eye == c.target) n.at("target_mm").fail("target equals eye");
  c.fov_y_deg = jr::opt_number(n, "fov_y_deg", 45, 1, 170);
  return c;
}


Scene parse_scene_from(const std::string& json_text, const std::string& file, const std::string& base_dir,
                       const MeshSource& src) {
  const jr::json doc = jr::parse(json_text, file);
  const jr::Node r = jr::root(doc, file);
  r.only({"staplesim_scene", "name", "description", "seed", "dt_s", "integrator", "gravity_mm_s2", "table",
          "stability", "device", "limbs", "tools", "cameras", "contact", "damping_model"});
  Scene sc;
  sc.path = file;
  sc.json_text = json_text;
  if (r.at("staplesim_scene").integer(1, 1) != 1) r.fail("unsupported scene version");
  sc.name = r.at("name").string();
  sc.seed = static_cast<uint64_t>(jr::opt_integer(r, "seed", 1, 0, INT64_MAX));
  sc.dt = r.at("dt_s").number(1e-7, 0.1);
  sc.integrator = parse_integrator(r.at("integrator"));
  if (r.has("gravity_mm_s2")) sc.gravity = r.at("gravity_mm_s2").vec3(-1e6, 1e6) * kMm;
  if (r.has("table")) {
    const jr::Node t = r.at("table");
    t.only({"height_mm", "friction"});
    sc.table.present = true;
    sc.table.height = t.at("height_mm").number(-kBig, kBig) * kMm;
    sc.table.friction = jr::opt_number(t, "friction", 0.5, 0, 10);
  }
  if (r.has("stability")) {
    const jr::Node s = r.at("stability");
    s.only({"max_speed_mm_s", "max_stretch", "max_strain", "energy_check"});
    sc.stability.max_speed = jr::opt_number(s, "max_speed_mm_s", sc.stability.max_speed / kMm, 1, 1e9) * kMm;
    sc.stability.max_stretch = jr::opt_number(s, "max_stretch", sc.stability.max_stretch, 1.01, 1e6);
    sc.stability.max_strain = jr::opt_number(s, "max_strain", 0, 0, 1e6);
    sc.stability.energy_check = jr::opt_bool(s, "energy_check", false);
  }
  if (r.has("device")) {
    const jr::Node d = r.at("device");
    d.only({"rate_hz", "workspace_mm"});
    sc.device_rate_hz = jr::opt_number(d, "rate_hz", 1000, 1, 100000);
    if (d.has("workspace_mm")) {
      const jr::Node w = d.at("workspace_mm");
      w.only({"min", "max"});
      sc.workspace.present = true;
      sc.workspace.min = w.at("min").vec3(-kBig, kBig) * kMm;
      sc.workspace.max = w.at("max").vec3(-kBig, kBig) * kMm;
      for (int k = 0; k < 3; ++k)
        if (!(sc.workspace.min[k] < sc.workspace.max[k])) w.at("max").fail("expected max > min on every axis");
    }
  }
  if (r.has("contact")) sc.contact = parse_contact(r.at("contact"));
  if (r.has("damping_model")) {
    const std::string d = r.at("damping_model").string();
    if (d == "as_given") sc.damping_model = DampingModel::AsGiven;
    else if (d == "compensate_numerical") sc.damping_model = DampingModel::CompensateNumerical;
    else r.at("damping_model").fail("expected \"as_given\" or \"compensate_numerical\", found \"" + d + "\"");
  }
  const jr::Node limbs = r.at("limbs");
  if (limbs.size() == 0) limbs.fail("expected at least one limb");
  std::set<std::string> names;
  for (size_t i = 0; i < limbs.size(); ++i) {
    TriMesh local;
    LimbSpec l = parse_limb(limbs.at(i), sc, base_dir, src, static_cast<uint32_t>(i), &local);
    if (!names.insert(l.name).second) limbs.at(i).at("name").fail("limb name \"" + l.name + "\" used twice");
    // Place the mesh in the world once; the grid is built from the local mesh (axis = z).
    TriMesh world = local;
    for (Vec3& p : world.vertices) p = l.position + rotate(l.orientation, p);
    sc.rest_meshes.push_back(std::move(world));
    sc.local_meshes.push_back(std::move(local));
    sc.limbs.push_back(std::move(l));
  }
  {
    // Budgets (sim/budget.hpp), before the world allocates particles and links.
    int64_t particles = 0, links = 0;
    for (const LimbSpec& l : sc.limbs) {
      particles += int64_t{l.layers} * l.per_layer;
      links += int64_t{l.layers} * l.per_layer * 2 * l.rings;
    }
    if (particles > budget::kMaxParticles)
      limbs.fail("the limbs have " + std::to_string(particles) + " particles (layers x particles_per_layer), over the "
                 "budget of " + std::to_string(budget::kMaxParticles));
    if (links > budget::kMaxLinks)
      limbs.fail("the limbs have about " + std::to_string(links) + " links (2 x rings per particle), over the budget of " +
                 std::to_string(budget::kMaxLinks));
    const int64_t sweeps = int64_t{sc.integrator.substeps} * sc.integrator.iterations;
    if (sc.integrator.kind == IntegratorKind::Xpbd) {
      if (sweeps > budget::kMaxSubstepIterations)
        r.at("integrator").fail("substeps x iterations = " + std::to_string(sweeps) + ", over the budget of " +
                                std::to_string(budget::kMaxSubstepIterations) + " sweeps per step");
      if (sweeps * links > budget::kMaxLinkUpdatesPerStep)
        r.at("integrator").fail("substeps x iterations x links = " + std::to_string(sweeps * links) +
                                " link projections per step, over the budget of " +
                                std::to_string(budget::kMaxLinkUpdatesPerStep));
    }
  }
  if (r.has("tools")) {
    const jr::Node tools = r.at("tools");
    std::set<std::string> tnames;
    for (size_t i = 0; i < tools.size(); ++i) {
      ToolSpec t = parse_tool(tools.at(i));
      if (!tnames.insert(t.name).second) tools.at(i).at("name").fail("tool name \"" + t.name + "\" used twice");
      if (!t.limb.empty() && !names.count(t.limb)) tools.at(i).at("limb").fail("no limb named \"" + t.limb + "\"");
      sc.tools.push_back(std::move(t));
    }
  }
  if (r.has("cameras")) {
    const jr::Node cams = r.at("cameras");
    for (size_t i = 0; i < cams.size(); ++i) sc.cameras.push_back(parse_camera(cams.at(i)));
  }
  return sc;
}

}  // namespace

Scene parse_scene(const std::string& json_text, const std::string& file, const std::string& base_dir,
                  const std::vector<MeshBlob>* blobs) {
  return parse_scene_from(json_text, file, base_dir, MeshSource{blobs, nullptr});
}

Scene parse_scene_embedded(const std::string& json_text, const std::string& file_for_errors,
                           const std::vector<MeshBlob>& files, const std::vector<LimbMesh>& welded) {
  return parse_scene_from(json_text, file_for_errors, ".", MeshSource{&files, &welded});
}

std::vector<LimbMesh> file_limb_meshes(const Scene& sc) {
  std::vector<LimbMesh> out;
  for (size_t l = 0; l < sc.limbs.size(); ++l)
    if (!sc.limbs[l].generated && !sc.limbs[l].mesh_file.empty())
      out.push_back({static_cast<uint32_t>(l), sc.limbs[l].mesh_file, sc.local_meshes[l]});
  return out;
}

Scene load_scene(const std::string& path) { return parse_scene(read_file(path), path, dir_of(path)); }

}  // namespace sim
