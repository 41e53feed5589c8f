// `staplesim mesh tube`: generates a tube mesh (sim/tube.hpp) and writes it in millimetres.
#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>

#include "cli/command.hpp"
#include "sim/mesh_io.hpp"
#include "sim/tube.hpp"

namespace {

struct TubeOptions {
  double length_mm = 120;
  double diameter_mm = 30;
  int around = 48;
  int along = 64;
  double irregularity = 0;
  double radius_noise = 0;
  uint64_t seed = 1;
  bool capped = false;
  bool capped_far = false;
  std::string bend = "none";
  double bend_offset_mm = 0;
  double bend_direction_deg = 0;
  std::string section = "circle";
  double aspect = 0.7;
  int lobes = 3;
  double lobe_depth = 0.1;
  std::string out;
  bool json = false;
};

int run_tube(const TubeOptions& o) {
  sim::TubeParams p;
  p.length = o.length_mm * 1e-3;
  p.diameter = o.diameter_mm * 1e-3;
  p.segments_around = o.around;
  p.segments_along = o.along;
  p.irregularity = o.irregularity;
  p.radius_noise = o.radius_noise;
  p.seed = o.seed;
  p.capped = o.capped;
  p.capped_far = o.capped_far;
  p.bend = o.bend == "arc" ? sim::TubeParams::Bend::Arc : o.bend == "s" ? sim::TubeParams::Bend::S : sim::TubeParams::Bend::None;
  p.bend_offset = o.bend_offset_mm * 1e-3;
  p.bend_direction_deg = o.bend_direction_deg;
  p.section = o.section == "ellipse" ? sim::TubeParams::Section::Ellipse
              : o.section == "lobed" ? sim::TubeParams::Section::Lobed
                                     : sim::TubeParams::Section::Circle;
  p.aspect = o.aspect;
  p.lobes = o.lobes;
  p.lobe_depth = o.lobe_depth;
  if (o.capped && o.capped_far) {
    std::fprintf(stderr, "error: --capped already closes both ends; --capped-far closes the far end only\n");
    return cli::kUsage;
  }
  if (p.bend != sim::TubeParams::Bend::None && (o.bend_offset_mm == 0 || std::fabs(o.bend_offset_mm) > o.length_mm)) {
    std::fprintf(stderr, "error: --bend %s needs a non-zero --bend-offset-mm no larger than --length-mm\n", o.bend.c_str());
    return cli::kUsage;
  }
  const sim::TriMesh m = sim::make_tube(p);
  sim::save_mesh(o.out, {{"tube", &m}}, 1e3);  // files are in mm

  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::numeric_limits<double>::infinity();
    hi[k] = -lo[k];
  }
  for (const sim::Vec3& v : m.vertices)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], v[k] * 1e3);
      hi[k] = std::max(hi[k], v[k] * 1e3);
    }
  if (o.json) {
    nlohmann::json j = {{"file", o.out},
                        {"vertices", m.vertices.size()},
                        {"triangles", m.triangles.size()},
                        {"bbox_min_mm", {lo[0], lo[1], lo[2]}},
                        {"bbox_max_mm", {hi[0], hi[1], hi[2]}}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("wrote %s: %zu vertices, %zu triangles\n", o.out.c_str(), m.vertices.size(), m.triangles.size());
    std::printf("bbox (mm): x [%.3f, %.3f]  y [%.3f, %.3f]  z [%.3f, %.3f]\n", lo[0], hi[0], lo[1], hi[1], lo[2],
                hi[2]);
  }
  return cli::kOk;
}

const cli::Registrar reg{cli::Command{
    "mesh", "generate meshes",
    [](CLI::App& sub) -> std::function<int()> {
      sub.require_subcommand(1);
      auto o = std::make_shared<TubeOptions>();
      CLI::App* tube = sub.add_subcommand("tube", "an open (or capped) tube along +z, optionally bent, elliptic or lobed, written in millimetres");
      tube->add_option("--length-mm", o->length_mm, "length along z, mm")->check(CLI::PositiveNumber)->capture_default_str();
      tube->add_option("--diameter-mm", o->diameter_mm, "diameter, mm")->check(CLI::PositiveNumber)->capture_default_str();
      tube->add_option("--around", o->around, "vertices per ring")->check(CLI::Range(3, 32768))->capture_default_str();
      tube->add_option("--along", o->along, "segments along (rings - 1)")->check(CLI::Range(1, 32768))->capture_default_str();
      tube->add_option("--irregularity", o->irregularity, "ring spacing and angular jitter, 0..1 (1 = half a cell)")
          ->check(CLI::Range(0.0, 1.0))
          ->capture_default_str();
      tube->add_option("--radius-noise", o->radius_noise, "smooth relative radial noise, 0..0.5 (0.02 = 2 %)")
          ->check(CLI::Range(0.0, 0.499))
          ->capture_default_str();
      tube->add_option("--seed", o->seed, "seed of the jitter and noise")->capture_default_str();
      tube->add_flag("--capped", o->capped, "close both ends with a fan around a centre vertex");
      tube->add_flag("--capped-far", o->capped_far, "close the far end (z = length) only");
      tube->add_option("--bend", o->bend, "bent axis: none, arc (sagitta = offset) or s (far end offset)")
          ->check(CLI::IsMember({"none", "arc", "s"}))
          ->capture_default_str();
      tube->add_option("--bend-offset-mm", o->bend_offset_mm, "offset of the bent axis (along +x, or --bend-direction-deg), mm")->capture_default_str();
      tube->add_option("--bend-direction-deg", o->bend_direction_deg, "direction of the bend about +z from +x, degrees")
          ->check(CLI::Range(-360.0, 360.0))
          ->capture_default_str();
      tube->add_option("--section", o->section, "cross-section: circle, ellipse or lobed")
          ->check(CLI::IsMember({"circle", "ellipse", "lobed"}))
          ->capture_default_str();
      tube->add_option("--aspect", o->aspect, "ellipse: minor / major axis (major = diameter, in the bend plane)")
          ->check(CLI::Range(0.1000001, 1.0))
          ->capture_default_str();
      tube->add_option("--lobes", o->lobes, "lobed: number of lobes")->check(CLI::Range(2, 12))->capture_default_str();
      tube->add_option("--lobe-depth", o->lobe_depth, "lobed: relative depth, r = r0 (1 + depth cos(lobes angle))")
          ->check(CLI::Range(0.0, 0.3))
          ->capture_default_str();
      tube->add_option("--out", o->out, "output file, .obj or .ply")->required();
      tube->add_flag("--json", o->json, "print the summary as JSON");
      return [o, tube]() { return tube->parsed() ? run_tube(*o) : static_cast<int>(cli::kUsage); };
    }}};

}  // namespace
