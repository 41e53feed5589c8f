// staplesim export DB --time T --out FILE.obj|.ply: the skinned meshes (and, with --grid, the
// particle grid as line segments) at a time of a recorded session, through assimp's exporter.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>

#include "cli/command.hpp"
#include "cli/time_option.hpp"
#include "replay/session_replay.hpp"
#include "sim/mesh_io.hpp"
#include "sim/step_clock.hpp"

namespace {

struct ExportOptions {
  std::string db, out;
  double time = -1;
  bool grid = false;
};

int run(const ExportOptions& o) {
  replay::Replayer rp(o.db);
  const double dt = rp.scene()->dt;
  const double end = rp.recorded_steps() * dt;
  const double t = o.time < 0 ? end : o.time;
  if (t > end + 1e-12) {
    std::fprintf(stderr, "staplesim export: --time %.3f s is after the end of the session (%.3f s)\n", t, end);
    return cli::kUsage;
  }
  auto w = rp.world_at(sim::StepClock(dt).step_at(t));
  const sim::Scene& sc = w->scene();
  std::vector<sim::TriMesh> meshes(sc.limbs.size() + 1);
  std::vector<sim::NamedMesh> named;
  for (size_t l = 0; l < sc.limbs.size(); ++l) {
    w->skinned_vertices(l, meshes[l].vertices);
    meshes[l].triangles = w->state().meshes[l].triangles;
    named.push_back({sc.limbs[l].name, &meshes[l]});
  }
  std::vector<std::array<uint32_t, 2>> edges;
  if (o.grid) {
    sim::TriMesh& g = meshes.back();
    g.vertices = w->state().x;
    // The lattice as the paper draws it: the alive ring-1 stretch links (in-layer, cross-layer,
    // seam); the quads' shear diagonals (sim/shear.hpp) would hide it.
    for (const sim::Link& lk : w->state().links)
      if (lk.alive && lk.ring == 1 && lk.kind != sim::LinkKind::Shear) edges.push_back({lk.a, lk.b});
    named.push_back({"particle_grid", &g, &edges});
  }
  sim::save_mesh(o.out, named, 1e3);  // millimetres
  std::printf("exported %zu meshes at t = %.3f s (step %lld) to %s (millimetres)\n", named.size(), w->time(),
              static_cast<long long>(w->step_count()), o.out.c_str());
  return cli::kOk;
}

cli::Registrar reg({"export", "write the skinned meshes of a session at a time (.obj or .ply)", [](CLI::App& app) {
                      auto o = std::make_shared<ExportOptions>();
                      app.add_option("db", o->db, "session database")->required()->check(CLI::ExistingFile);
                      app.add_option("--time", o->time, "time in seconds (default: the end of the session)")
                          ->check(cli::time_seconds());
                      app.add_option("--out", o->out, "output file, .obj or .ply")->required();
                      app.add_flag("--grid", o->grid, "also write the particle grid (ring-1 stretch links; shear diagonals left out) as lines");
                      return [o] { return run(*o); };
                    }});

}  // namespace
