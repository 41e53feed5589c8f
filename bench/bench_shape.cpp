// staplesim bench shape (issue 12): does the tissue keep its shape? Per limb and layer the lumen
// area (against rest) and height/width over 10 s at rest on the table and through the shipped
// expert session; the smallest wall-wall (same limb) and limb-limb particle-quad distance; the
// smallest quad corner angle and the inverted quads; the energy drift at rest (relative to m g L).
// "before" is the default scene with the old model (no wall material: ring-1 springs 10 N/m,
// ring-2 chords 2 N/m, 25 g per limb, no shear links, no hinges, no tissue contact, table by
// projection), "after" the shipped scene.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <sstream>

#include "bench/bench.hpp"
#include "common/data_dir.hpp"
#include "sim/step_loop.hpp"
#include "sim/input_source.hpp"
#include "sim/shape_metrics.hpp"
#include "sim/tissue_contact.hpp"
#include "sim/world.hpp"

namespace {

struct Summary {
  std::string name;
  double min_area_ratio = 1e9;   // smallest layer lumen area / its rest area, any limb, any time
  int min_area_limb = -1, min_area_layer = -1;
  double min_hw = 1e9;           // smallest height / width of a layer
  double min_corner_deg = 180;
  int max_inverted = 0;
  double min_wall_gap = std::numeric_limits<double>::infinity();  // m, same limb
  double min_limb_gap = std::numeric_limits<double>::infinity();  // m, other limb
  double t_wall_gap = -1, t_limb_gap = -1;  // s: when the smallest gaps were sampled
  double max_energy_growth = -1e9;  // (E(t) - E(0)) / m g L, largest
  bool stable = true;
  int layers_cut = -1;
  int capped_steps = 0;
  double cg_iterations = 0;
  double us_per_step = 0, contact_us = 0;
  std::vector<std::vector<double>> final_area_ratio;  // [limb][layer] at the end
};

sim::Scene old_model(const sim::Scene& base) {
  sim::Scene sc = base;
  for (auto& l : sc.limbs) {
    l.wall.present = false;
    l.mass_given = true;
    l.mass = 0.025;
    l.rings = 2;
    l.stretch = {10, 0.01};
    l.bend = {2, 0.002};
  }
  sc.contact.present = false;
  sc.stability.max_strain = 0;
  sc.stability.energy_check = false;
  return sc;
}

void measure(const sim::World& w, const std::vector<std::vector<sim::LayerShape>>& rest, Summary& s, bool gaps,
             double t, bool print) {
  for (size_t l = 0; l < w.limbs().size(); ++l) {
    const auto sh = sim::layer_shapes(w.state(), w.limbs()[l]);
    s.final_area_ratio.resize(w.limbs().size());
    s.final_area_ratio[l].resize(sh.size());
    for (size_t i = 0; i < sh.size(); ++i) {
      const double ratio = sh[i].area / rest[l][i].area;
      s.final_area_ratio[l][i] = ratio;
      if (ratio < s.min_area_ratio) {
        s.min_area_ratio = ratio;
        s.min_area_limb = static_cast<int>(l);
        s.min_area_layer = static_cast<int>(i);
      }
      if (sh[i].width > 0) s.min_hw = std::min(s.min_hw, sh[i].height / sh[i].width);
    }
  }
  const sim::QuadShape q = sim::quad_shape(w.state(), w.limbs());
  s.min_corner_deg = std::min(s.min_corner_deg, q.min_corner_deg);
  s.max_inverted = std::max(s.max_inverted, q.inverted);
  if (gaps) {
    const sim::SurfaceGaps g = sim::surface_gaps(w.state(), w.particle_limb());
    if (g.same_limb < s.min_wall_gap) { s.min_wall_gap = g.same_limb; s.t_wall_gap = t; }
    if (g.other_limb < s.min_limb_gap) { s.min_limb_gap = g.other_limb; s.t_limb_gap = t; }
  }
  if (print)
    std::fprintf(stderr, "    %-22s t=%5.1f s  min area %.2f  h/w %.2f  corner %.1f deg  inverted %d\n", s.name.c_str(), t,
                 s.min_area_ratio, s.min_hw, s.min_corner_deg, s.max_inverted);
}

Summary run_case(const std::string& name, const std::shared_ptr<const sim::Scene>& sc, double seconds,
                 sim::InputSource* src) {
  Summary s;
  s.name = name;
  sim::World w(sc);
  std::vector<std::vector<sim::LayerShape>> rest;
  for (const auto& lay : w.limbs()) rest.push_back(sim::layer_shapes(w.state(), lay));
  const double e0 = w.mechanical_energy();
  const int64_t steps = static_cast<int64_t>(seconds / sc->dt + 0.5);
  const int64_t every = static_cast<int64_t>(0.1 / sc->dt + 0.5);
  double us = 0, cus = 0;
  int64_t timed = 0;
  // Through the one step loop; a step's time is the wall clock from the end of the previous
  // callback (measurements excluded) to this one.
  auto t_prev = std::chrono::steady_clock::now();
  sim::CallbackObserver obs([&](const sim::World& wr, const sim::InputFrame&, const sim::StepResult& r) {
    us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t_prev).count();
    const int64_t k = wr.step_count() - 1;
    cus += r.timings.contact_us;
    ++timed;
    if (r.integrator.capped) ++s.capped_steps;
    s.cg_iterations += r.integrator.iterations;
    for (const sim::Event& e : r.events)
      if (const auto* sp = e.as<sim::SplitEvent>()) s.layers_cut = sp->cut.layers_cut;
    if (!r.stable) {
      s.stable = false;
      std::fprintf(stderr, "    %s: unstable at step %lld: %s\n", name.c_str(), static_cast<long long>(k),
                   r.stability.reason.c_str());
    } else if ((k + 1) % every == 0) {
      measure(wr, rest, s, true, (k + 1) * sc->dt, (k + 1) % (every * 20) == 0);
      if (wr.state().anchors.empty() && !src)
        s.max_energy_growth = std::max(s.max_energy_growth, (wr.mechanical_energy() - e0) / wr.energy_scale());
    }
    t_prev = std::chrono::steady_clock::now();
  });
  sim::RunLimits lim;
  lim.end_step = src ? -1 : steps;
  sim::run_steps(w, src, {&obs}, lim);
  s.us_per_step = timed ? us / timed : 0;
  s.cg_iterations = timed ? s.cg_iterations / timed : 0;
  std::fprintf(stderr, "    %s: %.1f CG iterations per step, %.1f us/step, contact %.1f us\n", name.c_str(), s.cg_iterations, s.us_per_step, s.contact_us);
  s.contact_us = timed ? cus / timed : 0;
  return s;
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const sim::Scene base = sim::load_scene(common::data_dir() + "/side_to_side.json");
  const double rest_s = opt.quick ? 1.0 : 10.0;
  auto after = std::make_shared<const sim::Scene>(base);
  auto before = std::make_shared<const sim::Scene>(old_model(base));
  std::vector<Summary> rows;
  rows.push_back(run_case("before, at rest", before, rest_s, nullptr));
  rows.push_back(run_case("after, at rest", after, rest_s, nullptr));
  if (!opt.quick) {
    for (auto& [label, sc] : {std::pair{std::string("before, expert session"), before},
                              std::pair{std::string("after, expert session"), after}}) {
      auto src = sim::open_trajectory(common::data_dir() + "/expert.trajectory.json", *sc);
      rows.push_back(run_case(label, sc, 0, src.get()));
    }
  }
  const double rc = base.limbs[0].particle_radius;
  std::ostringstream md;
  md << "Command: `staplesim bench shape" << (opt.quick ? " --quick" : "") << "`  \n";
  md << "Machine: " << j["machine"]["cpu"].get<std::string>() << "; " << j["machine"]["date"].get<std::string>() << "\n\n";
  md << "Default scene (two 20 x 20 limbs, implicit Euler, dt 1 ms), " << rest_s
     << " s at rest on the table and the shipped expert session. Sampled every 100 ms. "
        "Lumen area: smallest layer area / its rest area over the run; h/w: smallest height / width of a layer; "
        "gaps: smallest particle-quad distance outside a particle's own neighbourhood (contact thickness "
     << rc * 1e3 << " mm), and the time of the sample with the smallest limb-limb gap; energy growth: largest (E(t) - E(0)) / (m g L) at rest (no tool work).\n\n";
  md << "| case | stable | min lumen area / rest (limb, layer) | min h/w | min quad corner deg | inverted quads | min wall-wall mm | "
        "min limb-limb mm | at t s | energy growth / mgL | layers cut | CG capped steps | us/step | contact us/step |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json arr = nlohmann::json::array();
  for (const Summary& s : rows) {
    char line[512];
    std::snprintf(line, sizeof line, "| %s | %s | %.2f (%s, %d) | %.2f | %.1f | %d | %.2f | %.2f | %.1f | %s | %d | %d | %.1f | %.1f |\n",
                  s.name.c_str(), s.stable ? "yes" : "NO", s.min_area_ratio, s.min_area_limb == 0 ? "A" : "B",
                  s.min_area_layer, s.min_hw, s.min_corner_deg, s.max_inverted, s.min_wall_gap * 1e3,
                  s.min_limb_gap * 1e3, s.t_limb_gap,
                  s.max_energy_growth > -1e8 ? (std::to_string(s.max_energy_growth)).c_str() : "-", s.layers_cut,
                  s.capped_steps, s.us_per_step, s.contact_us);
    md << line;
    std::printf("%s", line);
    arr.push_back({{"case", s.name}, {"stable", s.stable}, {"min_area_ratio", s.min_area_ratio},
                   {"min_height_over_width", s.min_hw}, {"min_corner_deg", s.min_corner_deg},
                   {"inverted", s.max_inverted}, {"min_wall_gap_mm", s.min_wall_gap * 1e3},
                   {"min_limb_gap_mm", s.min_limb_gap * 1e3},
                   {"min_wall_gap_t_s", s.t_wall_gap}, {"min_limb_gap_t_s", s.t_limb_gap}, {"energy_growth_mgL", s.max_energy_growth},
                   {"layers_cut", s.layers_cut}, {"cg_capped_steps", s.capped_steps}, {"cg_iterations_per_step", s.cg_iterations},
                   {"us_per_step", s.us_per_step}, {"contact_us_per_step", s.contact_us},
                   {"final_area_ratio", s.final_area_ratio}});
  }
  md << "\nLayer lumen area / rest at the end of each run (limb A then B, layers 0..19):\n\n";
  for (const Summary& s : rows) {
    md << "- " << s.name << ":";
    for (size_t l = 0; l < s.final_area_ratio.size(); ++l) {
      md << (l ? " | B" : " A");
      for (double v : s.final_area_ratio[l]) {
        char c[16];
        std::snprintf(c, sizeof c, " %.2f", v);
        md << c;
      }
    }
    md << "\n";
  }
  j["cases"] = arr;
  if (!opt.results_md.empty()) bench::write_results_section(opt.results_md, "Shape (bench shape)", md.str());
  return 0;
}

const bench::BenchRegistrar reg({"shape", "lumen area, height/width, quad angles, wall gaps, energy drift: before/after", run});

}  // namespace
