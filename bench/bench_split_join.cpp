// staplesim bench split-join: the paper's Table 2 (grid resolution, 10 split layers) and Table 3
// (20 x 20 particles, 5 / 10 / 15 / 20 split layers) on the default scene's two ~6K-triangle limbs,
// split and join timed separately (median of repetitions, each on a fresh copy of the state).
//
// "20 split layers" on a 20-layer grid: the last cut layer needs a partially split quad after it
// (that is where the split ends and the particle-cube joins the meshes), so at most L - 1 = 19
// layers can be cut; the row "20" runs L_c = 19, the whole length up to the last quad, which is
// what the paper's Figure 9d shows (the cut stops short of the far end).
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <sstream>
#include <string>

#include "bench/bench.hpp"
#include "bench/scenarios.hpp"
#include "common/data_dir.hpp"
#include "sim/split_join.hpp"
#include "sim/world.hpp"

namespace {

struct Row {
  int table, L, C, layers_paper, Lc;
  double split_us, join_us, total_us;
  double paper_split_ms, paper_join_ms;
  int triangles, vertices_duplicated, vertices_inserted;
  int triangles_added = 0, seam_points_merged = 0;
  double max_shift_mm = 0, max_vertex_shift_mm = 0;
  double cpu_us = 0;  // thread CPU time of the whole split_and_join call (robust on a loaded machine)
};

// This thread's CPU time in microseconds (not wall clock: the machine may be shared).
double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

// The 1-minute load average (/proc/loadavg), "?" where there is none.
std::string load_average() {
  std::FILE* f = std::fopen("/proc/loadavg", "r");
  if (!f) return "?";
  char buf[64] = {0};
  const bool ok = std::fscanf(f, "%63s", buf) == 1;
  std::fclose(f);
  return ok ? std::string(buf) : "?";
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}


Row measure(const sim::Scene& base, int table, int L, int C, int layers_paper, double ps, double pj, int reps,
            const sim::SplitJoinOptions& sj = {}) {
  sim::Scene sc = base;
  for (auto& l : sc.limbs) {
    l.layers = L;
    l.per_layer = C;
    l.pinned_layers = {L - 1};
  }
  const sim::World w(std::make_shared<const sim::Scene>(std::move(sc)));
  Row r{table, L, C, layers_paper, std::min(layers_paper, L - 1), 0, 0, 0, ps, pj, 0, 0, 0};
  const sim::FireRequest f = bench::facing_fire(w.state(), w.limbs(), r.Lc);
  std::vector<double> split, join, total, cpu;
  for (int k = 0; k < reps + 1; ++k) {
    sim::State s = w.state();  // a fresh copy each time (not timed)
    const double c0 = thread_cpu_us();
    const sim::SplitJoinResult res = sim::split_and_join(s, w.limbs(), f, sj);
    const double c1 = thread_cpu_us();
    if (k == 0) {  // warm-up, and the counts
      r.triangles = static_cast<int>(w.state().meshes[0].triangles.size() + w.state().meshes[1].triangles.size());
      r.vertices_duplicated = res.split.vertices_duplicated[0] + res.split.vertices_duplicated[1];
      r.vertices_inserted = res.join.vertices_inserted[0] + res.join.vertices_inserted[1];
      r.max_shift_mm = res.join.max_shift_mm;
      r.max_vertex_shift_mm = res.join.max_vertex_shift_mm;
      r.triangles_added = res.join.triangles_added[0] + res.join.triangles_added[1];
      r.seam_points_merged = res.join.seam_points_merged;
      continue;
    }
    split.push_back(res.split_us);
    join.push_back(res.join_us);
    total.push_back(res.split_us + res.join_us);
    cpu.push_back(c1 - c0);
  }
  r.cpu_us = median(cpu);
  r.split_us = median(split);
  r.join_us = median(join);
  r.total_us = median(total);
  return r;
}

// Issue 17: the same split and join on sessions/bent_limbs.json (S-bent, elliptic and lobed limbs) with
// the medial-axis grid and with the paper's straight one: fit of the particles to the mesh, the join's
// largest vertex shift at firing, and the timings.
struct BentRow {
  const char* construction;
  const char* seam;
  int Lc;
  double fit_max_mm, fit_rms_mm;
  Row r;
};

std::string bent_section(const bench::Options& opt, nlohmann::json& j, int reps) {
  const sim::Scene base = sim::load_scene(common::data_dir() + "/bent_limbs.json");
  std::vector<BentRow> rows;
  for (sim::GridConstruction c : {sim::GridConstruction::MedialAxis, sim::GridConstruction::Straight}) {
    sim::Scene sc = base;
    for (auto& l : sc.limbs) l.construction = c;
    const sim::World w(std::make_shared<const sim::Scene>(sc));
    double fmax = 0, fsum2 = 0;
    size_t n = 0;
    for (size_t l = 0; l < w.limbs().size(); ++l) {
      const sim::GridFit f = sim::grid_fit(w.state(), w.limbs()[l], sc.rest_meshes[l]);
      fmax = std::max(fmax, f.max_mm);
      fsum2 += f.rms_mm * f.rms_mm * w.limbs()[l].particle_count();
      n += w.limbs()[l].particle_count();
    }
    struct Seam {
      const char* name;
      bool bridge, at_cut;
    };
    for (int Lc : {10, 19}) {
      if (opt.quick && Lc != 10) continue;
      for (const Seam sm : {Seam{"bridged", true, false}, Seam{"merged", false, false}, Seam{"merged at cut", false, true}}) {
        sim::SplitJoinOptions so;
        so.bridge = sm.bridge;
        so.seam_at_cut = sm.at_cut;
        BentRow b{c == sim::GridConstruction::MedialAxis ? "medial_axis" : "straight", sm.name, Lc, fmax,
                  std::sqrt(fsum2 / static_cast<double>(n)), measure(sc, 3, 20, 20, Lc, 0, 0, reps, so)};
        rows.push_back(b);
      }
    }
  }
  std::ostringstream md;
  md << "\n**Bent limbs** (`sessions/bent_limbs.json`: S-curves with a 14 mm far-end offset, A elliptic 0.85, B three "
        "lobes of 8 %, irregular rings; 20 x 20 per limb, cut at the facing links at rest). Fit: distance of the "
        "particles to the mesh surface; shift: the largest move at firing of a vertex the join rebinds (`max_shift_mm`: "
        "non-seam vertices only; `max_vertex_shift_mm`: every vertex, seam vertices included). Seam: `bridged` (the "
        "default: every rebound vertex bound where it is, the cut's two edges a 0.1 mm kerf apart, new triangles "
        "between the two limbs' cut edges), `merged` (the paper's: both limbs' seam points identified on the seam "
        "quads' mid lines, made conforming), `merged at cut` (identified at the centre of the four cut particles). "
        "At rest the limbs are 4 mm apart; the expert session's numbers at firing are in "
        "tests/replay/bent_limbs_test.cpp.\n\n"
     << "| construction | seam | L_c | fit max / rms mm | split us | join us | CPU us | inserted | triangles added | "
        "merged | max_shift_mm | max_vertex_shift_mm |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json arr = nlohmann::json::array();
  for (const BentRow& b : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %s | %d | %.3f / %.3f | %.1f | %.1f | %.1f | %d | %d | %d | %.3f | %.3f |\n",
                  b.construction, b.seam, b.Lc, b.fit_max_mm, b.fit_rms_mm, b.r.split_us, b.r.join_us, b.r.cpu_us,
                  b.r.vertices_inserted, b.r.triangles_added, b.r.seam_points_merged, b.r.max_shift_mm,
                  b.r.max_vertex_shift_mm);
    md << line;
    std::printf("bent %-12s %-13s Lc %2d fit %.3f/%.3f mm split %.1f us join %.1f us CPU %.1f us inserted %d "
                "triangles %d merged %d shift %.3f / %.3f mm\n",
                b.construction, b.seam, b.Lc, b.fit_max_mm, b.fit_rms_mm, b.r.split_us, b.r.join_us, b.r.cpu_us,
                b.r.vertices_inserted, b.r.triangles_added, b.r.seam_points_merged, b.r.max_shift_mm,
                b.r.max_vertex_shift_mm);
    arr.push_back({{"construction", b.construction},
                   {"seam", b.seam},
                   {"triangles_added", b.r.triangles_added},
                   {"seam_points_merged", b.r.seam_points_merged},
                   {"layers_cut", b.Lc},
                   {"fit_max_mm", b.fit_max_mm},
                   {"fit_rms_mm", b.fit_rms_mm},
                   {"split_us", b.r.split_us},
                   {"join_us", b.r.join_us},
                   {"cpu_us", b.r.cpu_us},
                   {"vertices_inserted", b.r.vertices_inserted},
                   {"max_shift_mm", b.r.max_shift_mm},
                   {"max_vertex_shift_mm", b.r.max_vertex_shift_mm}});
  }
  j["bent_limbs"] = arr;
  return md.str();
}

int run(const bench::Options& opt, nlohmann::json& j) {
  const sim::Scene base = sim::load_scene(common::data_dir() + "/side_to_side.json");
  const int reps = opt.quick ? 5 : 51;
  std::vector<Row> rows;
  // Table 2: 10 split layers, increasing resolution; paper: split 73/75/78/80 ms, join 5 ms.
  const int t2[4][2] = {{20, 20}, {25, 20}, {25, 24}, {26, 27}};
  const double t2_split[4] = {73, 75, 78, 80};
  for (int k = 0; k < (opt.quick ? 1 : 4); ++k)
    rows.push_back(measure(base, 2, t2[k][0], t2[k][1], 10, t2_split[k], 5, reps));
  // Table 3: 20 x 20, 5 / 10 / 15 / 20 split layers; paper: split 58/73/98/121, join 4/5/7/9 ms.
  const int t3[4] = {5, 10, 15, 20};
  const double t3_split[4] = {58, 73, 98, 121}, t3_join[4] = {4, 5, 7, 9};
  for (int k = 0; k < 4; ++k)
    if (!opt.quick || k == 3) rows.push_back(measure(base, 3, 20, 20, t3[k], t3_split[k], t3_join[k], reps));

  std::ostringstream md;
  const nlohmann::json m = bench::machine_info();
  md << "Command: `staplesim bench split-join --results bench/RESULTS.md`  \n"
     << "Machine: " << m.value("cpu", std::string("?")) << " (" << m.value("hardware_threads", 0)
     << " hardware threads, shared; one used), " << m.value("compiler", std::string("?")) << " "
     << m.value("build_type", std::string("?")) << " " << m.value("flags", std::string("")) << "; "
     << m.value("date", std::string("?")) << "; load average at the start " << load_average() << "\n\n"
     << "Default scene's limbs (two 120 x 30 mm tubes of 3120 vertices and 6144 triangles each), grids of L x C "
        "particles per limb with K = 2; split and join of both limbs' particles and meshes, the default (bridged) seam "
        "and bending links on; median of "
     << reps
     << " runs, each on a fresh copy of the state. Paper: Unity on an i7-4930K. \"20\" split layers on a 20-layer "
        "grid cut L_c = 19 (the last cut layer needs a partially split quad after it). split / join / total us: wall "
        "clock inside split_and_join (inflated on a shared machine); CPU us: this thread's CPU time of the whole call, "
        "which the speed-up and the target use.\n\n"
     << "| table | particles per limb | split layers (L_c) | split us | join us | total us | CPU us | paper split / join "
        "ms | speed-up (CPU) |\n|---|---|---|---|---|---|---|---|---|\n";
  std::printf("%-5s %-9s %-10s %10s %10s %10s %10s %18s %9s\n", "table", "grid", "layers", "split us", "join us",
              "total us", "CPU us", "paper split/join", "speed-up");
  nlohmann::json arr = nlohmann::json::array();
  bool target = true;
  for (const Row& r : rows) {
    const double paper_total_us = 1e3 * (r.paper_split_ms + r.paper_join_ms);
    const double speedup = paper_total_us / r.cpu_us;
    char layers[32];
    std::snprintf(layers, sizeof layers, "%d (%d)", r.layers_paper, r.Lc);
    std::printf("%-5d %2dx%-6d %-10s %10.1f %10.1f %10.1f %10.1f %11.0f / %-4.0f %8.0fx\n", r.table, r.L, r.C, layers,
                r.split_us, r.join_us, r.total_us, r.cpu_us, r.paper_split_ms, r.paper_join_ms, speedup);
    char line[256];
    std::snprintf(line, sizeof line, "| %d | %d x %d | %s | %.1f | %.1f | %.1f | %.1f | %.0f / %.0f | %.0fx |\n",
                  r.table, r.L, r.C, layers, r.split_us, r.join_us, r.total_us, r.cpu_us, r.paper_split_ms,
                  r.paper_join_ms, speedup);
    md << line;
    arr.push_back({{"table", r.table},
                   {"layers", r.L},
                   {"per_layer", r.C},
                   {"split_layers_paper", r.layers_paper},
                   {"layers_cut", r.Lc},
                   {"split_us", r.split_us},
                   {"join_us", r.join_us},
                   {"total_us", r.total_us},
                   {"cpu_us", r.cpu_us},
                   {"paper_split_ms", r.paper_split_ms},
                   {"paper_join_ms", r.paper_join_ms},
                   {"speedup", speedup},
                   {"triangles", r.triangles},
                   {"vertices_duplicated", r.vertices_duplicated},
                   {"vertices_inserted", r.vertices_inserted}});
    if (r.table == 3 && r.layers_paper == 20) target = r.cpu_us < 1000 && speedup > 100;
  }
  md << bent_section(opt, j, reps);
  md << "\nTarget: split + join of \"20\" layers under 1 ms of CPU and more than 100x faster than the paper's 130 ms: "
     << (target ? "met" : "NOT met") << ".\n";
  std::printf("target (20 layers: < 1 ms, > 100x the paper): %s\n", target ? "met" : "NOT met");
  j["rows"] = arr;
  j["repetitions"] = reps;
  j["target_met"] = target;
  if (!opt.results_md.empty())
    bench::write_results_section(opt.results_md, "split-join: the paper's Tables 2 and 3", md.str());
  return 0;
}

bench::BenchRegistrar reg({"split-join", "split and join timings: the paper's Tables 2 and 3", run});

}  // namespace
