// Shared scenario builders and small numerical helpers of the numerics benchmarks (accuracy,
// stability, paper, peer). Benchmark code: libm is allowed here, nothing here feeds a recorded state.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/integrator.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"
#include "sim/tools.hpp"
#include "sim/world.hpp"

namespace bench {

// The shipped default scene (sessions/side_to_side.json).
sim::Scene default_scene();

// `base` with only its first limb (A), optionally without the table (the limb then hangs from its
// pinned far layer). Tools are kept (tool 0, the forceps, drives the anchors of the pull scenario).
sim::Scene single_limb(const sim::Scene& base, bool table);

// `base` with every limb resized to L layers x C particles per layer (far layer pinned, the
// antimesenteric index scaled with C), as bench step does for the paper's Table 1 sizes.
sim::Scene resized(const sim::Scene& base, int L, int C);

// Integrator settings of a scene (substeps < 1: the default, sim::IntegratorParams{}.substeps).
sim::Scene with_integrator(const sim::Scene& base, sim::IntegratorKind kind, double dt, int substeps = -1,
                           int iterations = 1, double cg_tolerance = 1e-6, int cg_max_iterations = 100);

// CPU time of the calling thread, s (robust against time slicing on a shared machine).
double thread_seconds();
// Wall clock, s.
double wall_seconds();

// The standard pull scenario of the accuracy suite: the default limb A alone, no table (hanging from
// its pinned layer 19), and zero-rest-length anchors (the forceps' grasp springs: stiffness and
// damping of the scene's forceps) from a few particles of layer 0 to a tool point that moves `pull`
// (20 mm up and back, away from the limb) along a quintic smoothstep (C2) between pull_start and
// pull_start + pull_duration. The run starts from `start` (settle_hanging: the static equilibrium
// of the hanging limb, so only the pull moves it) or, without one, from the rest shape released
// under gravity (the "drop" case; `grasp_j` empty: no anchors, a pure drop). The model is links,
// gravity, anchors and the bending hinges (sim/bending.hpp, recomputed at the start of every step
// as World::step does); no contact (the limb hangs alone: nothing to touch). The tool pose is set
// analytically at the end of every step and the integrator is called directly, so the scenario is
// one smooth ODE and every integrator converges to the same solution.
struct PullSpec {
  double T = 2.0;               // s simulated
  double pull_start = 0.25;     // s
  double pull_duration = 1.0;   // s
  sim::Vec3 pull{-0.0141421356237, 0, 0.0141421356237};  // m, 20 mm at 45 degrees
  std::vector<int> grasp_j{14, 15, 16};                   // particles j of layer 0
  double sample_dt = 0.01;      // s between stored samples
};

struct PullRun {
  bool stable = true;
  int64_t steps = 0;
  int64_t capped_steps = 0;      // implicit: steps whose CG stopped at its iteration cap
  double cpu_s = 0;              // integrator time (thread CPU), whole run
  double cg_iterations = 0;      // mean per step (implicit)
  std::vector<std::vector<sim::Vec3>> samples;  // free particles at t = k sample_dt, k = 0..T/sample_dt
};

// Tool position (m, relative to its start) and velocity of the pull at time t.
void pull_path(const PullSpec& p, double t, sim::Vec3* pos, sim::Vec3* vel);

// Static equilibrium of the hanging limb of `sc` (single_limb(..., false)): implicit Euler with a
// tight CG (1e-10) at a large dt with the velocities zeroed after every step (a damped Newton
// iteration on f(x) = 0: v = 0 is a fixed point only where the forces vanish), until the largest
// net force on a free particle is under `tol` m g or `max_steps` steps. Velocities are 0.
struct Settled {
  sim::State state;
  int steps = 0;
  double residual_mg = 0;   // largest |f| / (m g) over free particles at the end
  double sag_mm = 0;        // largest displacement from the rest shape
};
Settled settle_hanging(const sim::Scene& sc, double tol = 1e-9, int max_steps = 3000);

// Runs the pull scenario on `sc` (already single_limb(..., false) and with_integrator(...)) from
// `start` (nullptr: the scene's rest shape, at rest).
PullRun run_pull(const sim::Scene& sc, const PullSpec& p, const sim::State* start = nullptr);

// Position error of `run` against `ref` over the common samples (free particles), mm:
// final = RMS over particles at the last sample, max = largest particle error at any sample,
// rms = RMS over particles and samples.
struct ErrorStats {
  double final_mm = 0, max_mm = 0, rms_mm = 0;
};
ErrorStats compare(const PullRun& run, const PullRun& ref);

// Largest eigenvalue of M^-1 K (s^-2) of the state's spring network at its current configuration
// (free particles only; K = sum over links of the spring Hessian k [n n^T + g (I - n n^T)],
// g = max(0, 1 - L0 / l), and anchors k I), on the symmetric A = M^-1/2 K M^-1/2:
//  - power iteration (`power_iterations` steps, Rayleigh quotient; converges from below, slowly when
//    the top eigenvalues are clustered, as they are on a regular grid);
//  - Lanczos with full reorthogonalisation (`lanczos_steps` Krylov steps from the same start vector;
//    the Krylov refinement of the power iteration), with the residual |A y - lambda y| of its Ritz
//    vector y as the convergence check;
//  - the block Gershgorin upper bound max_i 2 sum k / m_i (every link block has norm <= k).
// beta_eff = y^T D y / y^T K y for the Lanczos Ritz vector (D = the links' and anchors' dashpots; equal
// to c / k when every dashpot is proportional to its spring and the links are at rest length).
struct OmegaMax {
  double power = 0;       // lambda_max estimate by power iteration
  double power_rel_change = 0;  // relative change of it over the last 10 % of the iterations
  double lanczos = 0;     // lambda_max by Lanczos
  double lanczos_residual = 0;  // |A y - lambda y| / lambda
  double gershgorin = 0;  // upper bound
  double beta_eff = 0;    // s
};
OmegaMax omega_max_sq(const sim::State& s, int power_iterations = 2000, int lanczos_steps = 200);

// Explicit (symplectic Euler) limit dt for a mode of angular frequency omega with Rayleigh damping
// D = beta K: sqrt(beta^2 + 4 / omega^2) - beta (beta = 0: 2 / omega).
double explicit_limit(double omega, double beta);

// Total mechanical energy (kinetic + elastic + gravity relative to z = 0), J.
double total_energy(const sim::Scene& sc, const sim::State& s);

// Largest |l / L0 - 1| over alive links.
double max_strain(const sim::State& s);

// Markdown helpers.
std::string fmt(const char* f, ...);
std::string machine_line(const nlohmann::json& j);

// The cut of a scripted fire on two side-by-side limbs: limb A's layer-0 in-layer link facing limb B,
// and B's link nearest to it (both crossed by one cutting plane), cutting Lc layers.
sim::FireRequest facing_fire(const sim::State& s, const std::vector<sim::LimbLayout>& limbs, int Lc);

}  // namespace bench
