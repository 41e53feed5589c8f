#include "bench/scenarios.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <ctime>
#include <fstream>

#include <Eigen/Dense>

#include "common/data_dir.hpp"
#include "sim/bending.hpp"
#include "sim/force_terms.hpp"
#include "sim/forces.hpp"
#include "sim/stability.hpp"

namespace bench {

sim::Scene default_scene() { return sim::load_scene(common::data_dir() + "/side_to_side.json"); }

sim::Scene single_limb(const sim::Scene& base, bool table) {
  sim::Scene sc = base;
  sc.limbs.resize(1);
  sc.local_meshes.resize(1);
  sc.rest_meshes.resize(1);
  sc.table.present = table && base.table.present;
  return sc;
}

sim::Scene resized(const sim::Scene& base, int L, int C) {
  sim::Scene sc = base;
  for (auto& l : sc.limbs) {
    const int C0 = l.per_layer;
    l.layers = L;
    l.per_layer = C;
    l.pinned_layers = {L - 1};
    l.antimesenteric = l.antimesenteric * C / C0;
  }
  return sc;
}

sim::Scene with_integrator(const sim::Scene& base, sim::IntegratorKind kind, double dt, int substeps, int iterations,
                           double cg_tolerance, int cg_max_iterations) {
  sim::Scene sc = base;
  sc.dt = dt;
  sc.integrator.kind = kind;
  sc.integrator.substeps = substeps < 1 ? sim::IntegratorParams{}.substeps : substeps;
  sc.integrator.iterations = iterations;
  sc.integrator.cg_tolerance = cg_tolerance;
  sc.integrator.cg_max_iterations = cg_max_iterations;
  return sc;
}

double thread_seconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double wall_seconds() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void pull_path(const PullSpec& p, double t, sim::Vec3* pos, sim::Vec3* vel) {
  const double tau = std::clamp((t - p.pull_start) / p.pull_duration, 0.0, 1.0);
  const double s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);  // quintic smoothstep, C2
  const double ds = (tau > 0 && tau < 1) ? 30 * tau * tau * (1 - tau) * (1 - tau) / p.pull_duration : 0.0;
  *pos = p.pull * s;
  *vel = p.pull * ds;
}

namespace {
// Net force (links, gravity, anchors, hinges) at velocity v on every particle.
void net_force(const sim::Scene& sc, const sim::State& s, const std::vector<sim::Vec3>& v, sim::ForceTerms& terms,
               std::vector<sim::Vec3>& f) {
  terms.clear();
  sim::bending_terms(s, terms);
  sim::accumulate_forces(sc, s, s.x, v, f);
  sim::add_term_forces(terms, v, s.inv_mass, sc.dt, f, false);
}
}  // namespace

Settled settle_hanging(const sim::Scene& scene, double tol, int max_steps) {
  sim::Scene sc = with_integrator(scene, sim::IntegratorKind::ImplicitEuler, 5e-3, 1, 1, 1e-10, 1000);
  sim::World w(std::make_shared<const sim::Scene>(sc));
  Settled r;
  r.state = w.state();
  sim::State& s = r.state;
  const std::vector<sim::Vec3> x0 = s.x;
  auto integ = sim::make_integrator(sc.integrator);
  sim::ForceTerms terms;
  std::vector<sim::Vec3> f, zero(s.x.size());
  const double g = sim::norm(sc.gravity);
  auto residual = [&] {
    net_force(sc, s, zero, terms, f);
    double worst = 0;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (s.inv_mass[i] > 0) worst = std::max(worst, sim::norm(f[i]) / (s.mass[i] * g));
    return worst;
  };
  r.residual_mg = residual();
  while (r.steps < max_steps && r.residual_mg > tol) {
    integ->advance(sc, s, nullptr, &terms);  // terms: the hinges at this state (residual() built them)
    for (sim::Vec3& v : s.v) v = {};
    for (sim::Vec3& v : s.warm_dv) v = {};
    for (sim::Vec3& v : s.warm_dv_prev) v = {};
    ++r.steps;
    r.residual_mg = residual();
  }
  for (size_t i = 0; i < s.x.size(); ++i) r.sag_mm = std::max(r.sag_mm, sim::norm(s.x[i] - x0[i]) * 1e3);
  return r;
}

PullRun run_pull(const sim::Scene& scene, const PullSpec& p, const sim::State* start) {
  auto sc = std::make_shared<const sim::Scene>(scene);
  sim::World w(sc);
  sim::State s = start ? *start : w.state();
  const sim::LimbLayout& lay = w.limbs()[0];
  const sim::ToolSpec& forceps = sc->tools.at(0);
  const sim::Vec3 p0 = s.tools[0].position;
  s.tools[0].orientation = {};
  for (int j : p.grasp_j) {
    sim::AnchorSpring a;
    a.particle = lay.particle(0, j);
    a.tool = 0;
    a.local = s.x[a.particle] - p0;
    a.stiffness = forceps.grasp_stiffness;
    a.damping = forceps.grasp_damping;
    s.anchors.push_back(a);
  }
  std::vector<uint32_t> free_p;
  for (uint32_t i = 0; i < s.x.size(); ++i)
    if (s.inv_mass[i] > 0) free_p.push_back(i);
  auto integ = sim::make_integrator(sc->integrator);
  const double dt = sc->dt;
  const int64_t steps = std::llround(p.T / dt);
  const int64_t every = std::llround(p.sample_dt / dt);
  PullRun r;
  auto sample = [&] {
    std::vector<sim::Vec3> v(free_p.size());
    for (size_t k = 0; k < free_p.size(); ++k) v[k] = s.x[free_p[k]];
    r.samples.push_back(std::move(v));
  };
  sample();
  double cpu = 0, cg = 0;
  sim::ForceTerms terms;
  for (int64_t i = 1; i <= steps; ++i) {
    sim::Vec3 pos, vel;
    pull_path(p, static_cast<double>(i) * dt, &pos, &vel);  // end-of-step pose
    s.tools[0].position = p0 + pos;
    s.tools[0].velocity = vel;
    sim::IntegratorStats st;
    const double t0 = thread_seconds();
    terms.clear();
    sim::bending_terms(s, terms);
    integ->advance(*sc, s, &st, &terms);
    cpu += thread_seconds() - t0;
    cg += st.iterations;
    if (st.capped) ++r.capped_steps;
    r.steps = i;
    if (i % every == 0) {
      if (!sim::check_stability(*sc, s).stable) {  // the run-time detector (non-finite, speed, stretch)
        r.stable = false;
        break;
      }
      sample();
    }
  }
  r.cpu_s = cpu;
  r.cg_iterations = r.steps ? cg / static_cast<double>(r.steps) : 0;
  return r;
}

ErrorStats compare(const PullRun& run, const PullRun& ref) {
  ErrorStats e;
  const size_t n = std::min(run.samples.size(), ref.samples.size());
  double sum = 0;
  size_t cnt = 0;
  for (size_t k = 0; k < n; ++k) {
    double sk = 0;
    for (size_t i = 0; i < run.samples[k].size(); ++i) {
      const double d2 = sim::norm2(run.samples[k][i] - ref.samples[k][i]);
      sk += d2;
      e.max_mm = std::max(e.max_mm, std::sqrt(d2) * 1e3);
    }
    sum += sk;
    cnt += run.samples[k].size();
    if (k + 1 == n) e.final_mm = std::sqrt(sk / static_cast<double>(run.samples[k].size())) * 1e3;
  }
  e.rms_mm = cnt ? std::sqrt(sum / static_cast<double>(cnt)) * 1e3 : 0;
  return e;
}

namespace {
struct Sym3 {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
  sim::Vec3 mul(const sim::Vec3& p) const {
    return {xx * p.x + xy * p.y + xz * p.z, xy * p.x + yy * p.y + yz * p.z, xz * p.x + yz * p.y + zz * p.z};
  }
};
Sym3 spring_block(const sim::Vec3& d, double k, double rest) {
  const double l = sim::norm(d);
  Sym3 B;
  if (!(l > 0)) return B;
  const sim::Vec3 u = d / l;
  const double g = std::max(0.0, 1.0 - rest / l);
  const double a = k - k * g;
  B.xx = k * g + a * u.x * u.x;
  B.yy = k * g + a * u.y * u.y;
  B.zz = k * g + a * u.z * u.z;
  B.xy = a * u.x * u.y;
  B.xz = a * u.x * u.z;
  B.yz = a * u.y * u.z;
  return B;
}
}  // namespace

OmegaMax omega_max_sq(const sim::State& s, int power_iterations, int lanczos_steps) {
  const size_t n = s.x.size();
  std::vector<double> rsm(n, 0.0), ksum(n, 0.0);  // 1 / sqrt(m) of free particles (0: pinned)
  for (size_t i = 0; i < n; ++i) rsm[i] = s.inv_mass[i] > 0 ? std::sqrt(s.inv_mass[i]) : 0.0;
  struct L {
    uint32_t a, b;
    Sym3 K, D;
  };
  std::vector<L> links;
  std::vector<double> k_anchor(n, 0.0), c_anchor(n, 0.0);
  for (const sim::Link& l : s.links) {
    if (!l.alive || l.a == l.b) continue;
    const sim::Vec3 d = s.x[l.b] - s.x[l.a];
    L e{l.a, l.b, spring_block(d, std::max(0.0, l.stiffness), l.rest), {}};
    const double len = sim::norm(d);
    if (len > 0 && l.damping > 0) {
      const sim::Vec3 u = d / len;
      e.D = {l.damping * u.x * u.x, l.damping * u.y * u.y, l.damping * u.z * u.z,
             l.damping * u.x * u.y, l.damping * u.x * u.z, l.damping * u.y * u.z};
    }
    links.push_back(e);
    ksum[l.a] += std::max(0.0, l.stiffness);
    ksum[l.b] += std::max(0.0, l.stiffness);
  }
  for (const sim::AnchorSpring& a : s.anchors) {
    k_anchor[a.particle] += a.stiffness;
    c_anchor[a.particle] += a.damping;
    ksum[a.particle] += 0.5 * a.stiffness;  // the bound counts 2 ksum: an anchor has no off-diagonal block
  }
  OmegaMax r;
  for (size_t i = 0; i < n; ++i)
    if (s.inv_mass[i] > 0) r.gershgorin = std::max(r.gershgorin, 2 * ksum[i] * s.inv_mass[i]);
  std::vector<sim::Vec3> t(n);
  // out = M^-1/2 (K or D) M^-1/2 in, on free particles.
  auto apply = [&](const std::vector<sim::Vec3>& in, std::vector<sim::Vec3>& out, bool damping) {
    out.assign(n, sim::Vec3{});
    for (size_t i = 0; i < n; ++i) {
      t[i] = in[i] * rsm[i];
      out[i] = t[i] * (damping ? c_anchor[i] : k_anchor[i]);
    }
    for (const L& l : links) {
      const sim::Vec3 f = (damping ? l.D : l.K).mul(t[l.a] - t[l.b]);
      out[l.a] += f;
      out[l.b] -= f;
    }
    for (size_t i = 0; i < n; ++i) out[i] = out[i] * rsm[i];
  };
  auto dotv = [&](const std::vector<sim::Vec3>& a, const std::vector<sim::Vec3>& b) {
    double q = 0;
    for (size_t i = 0; i < n; ++i) q += sim::dot(a[i], b[i]);
    return q;
  };
  auto normalize = [&](std::vector<sim::Vec3>& a) {
    const double nn = std::sqrt(dotv(a, a));
    if (nn > 0)
      for (sim::Vec3& v : a) v = v / nn;
    return nn;
  };
  std::vector<sim::Vec3> x0(n);
  for (size_t i = 0; i < n; ++i)  // deterministic start with all directions present
    x0[i] = rsm[i] > 0 ? sim::Vec3{std::sin(1.0 + 0.37 * i), std::cos(0.3 + 0.91 * i), std::sin(2.1 + 1.73 * i)}
                       : sim::Vec3{};
  if (!(normalize(x0) > 0)) return r;
  // Power iteration.
  {
    std::vector<sim::Vec3> x = x0, y;
    double at90 = 0;
    for (int it = 0; it < power_iterations; ++it) {
      apply(x, y, false);
      r.power = dotv(x, y);
      if (it == power_iterations * 9 / 10) at90 = r.power;
      x = y;
      if (!(normalize(x) > 0)) break;
    }
    r.power_rel_change = r.power > 0 ? std::fabs(r.power - at90) / r.power : 0;
  }
  // Lanczos with full reorthogonalisation.
  {
    size_t dof = 0;
    for (size_t i = 0; i < n; ++i) dof += rsm[i] > 0 ? 3 : 0;
    const int m = static_cast<int>(std::min<size_t>(static_cast<size_t>(lanczos_steps), dof));
    std::vector<std::vector<sim::Vec3>> V;
    std::vector<double> alpha, beta;
    V.push_back(x0);
    std::vector<sim::Vec3> w;
    for (int k = 0; k < m; ++k) {
      apply(V[k], w, false);
      const double a = dotv(V[k], w);
      alpha.push_back(a);
      for (int pass = 0; pass < 2; ++pass)  // w -= V (V^T w), twice for stability
        for (const auto& v : V) {
          const double c = dotv(v, w);
          for (size_t i = 0; i < n; ++i) w[i] -= v[i] * c;
        }
      const double b = normalize(w);
      if (k + 1 == m || !(b > 1e-12 * std::fabs(a))) break;
      beta.push_back(b);
      V.push_back(w);
    }
    const int mm = static_cast<int>(alpha.size());
    Eigen::MatrixXd T = Eigen::MatrixXd::Zero(mm, mm);
    for (int k = 0; k < mm; ++k) {
      T(k, k) = alpha[k];
      if (k + 1 < mm) T(k, k + 1) = T(k + 1, k) = beta[k];
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(T);
    r.lanczos = es.eigenvalues()[mm - 1];
    const Eigen::VectorXd yk = es.eigenvectors().col(mm - 1);
    std::vector<sim::Vec3> y(n, sim::Vec3{}), ay, dy;
    for (int k = 0; k < mm; ++k)
      for (size_t i = 0; i < n; ++i) y[i] += V[k][i] * yk[k];
    normalize(y);
    apply(y, ay, false);
    double res = 0;
    for (size_t i = 0; i < n; ++i) res += sim::norm2(ay[i] - y[i] * r.lanczos);
    r.lanczos_residual = r.lanczos > 0 ? std::sqrt(res) / r.lanczos : 0;
    apply(y, dy, true);
    const double yky = dotv(y, ay);
    r.beta_eff = yky > 0 ? dotv(y, dy) / yky : 0;
  }
  return r;
}

double explicit_limit(double omega, double beta) {
  if (!(omega > 0)) return INFINITY;
  return std::sqrt(beta * beta + 4.0 / (omega * omega)) - beta;
}

double total_energy(const sim::Scene& sc, const sim::State& s) {
  return sim::kinetic_energy(s) + sim::elastic_energy(s) + sim::gravity_energy(sc, s);
}

double max_strain(const sim::State& s) {
  double m = 0;
  for (const sim::Link& l : s.links) {
    if (!l.alive || !(l.rest > 0)) continue;
    m = std::max(m, std::fabs(sim::norm(s.x[l.b] - s.x[l.a]) / l.rest - 1.0));
  }
  return m;
}

std::string fmt(const char* f, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

std::string machine_line(const nlohmann::json& j) {
  const nlohmann::json& m = j["machine"];
  auto str = [&](const char* k) { return m.contains(k) ? m[k].get<std::string>() : std::string("?"); };
  std::string load;
  {
    std::ifstream f("/proc/loadavg");
    double l1 = 0, l5 = 0;
    if (f >> l1 >> l5) load = fmt("; load average at the start %.2f (1 min), %.2f (5 min)", l1, l5);
  }
  return "Machine: " + str("cpu") + " (" + std::to_string(m.value("hardware_threads", 0)) +
         " hardware threads, shared with other jobs; one core used), " + str("compiler") + " " + str("flags") +
         "; " + str("date") + load;
}

sim::FireRequest facing_fire(const sim::State& s, const std::vector<sim::LimbLayout>& limbs, int Lc) {
  auto link_mid = [&](const sim::LimbLayout& lay, int j) {
    return 0.5 * (s.x[lay.particle(0, j)] + s.x[lay.particle(0, j + 1)]);
  };
  const sim::LimbLayout &A = limbs[0], &B = limbs[1];
  sim::Vec3 dir = B.origin - A.origin;
  dir = dir - dot(dir, A.axis) * A.axis;
  sim::FireRequest f;
  f.layers_cut = Lc;
  double best = -1e300;
  for (int j = 0; j < A.per_layer; ++j)
    if (dot(link_mid(A, j) - A.origin, dir) > best + 1e-12) {
      best = dot(link_mid(A, j) - A.origin, dir);
      f.jc_a = j;
    }
  double d = 1e300;
  for (int j = 0; j < B.per_layer; ++j)
    if (norm(link_mid(B, j) - link_mid(A, f.jc_a)) < d - 1e-12) {
      d = norm(link_mid(B, j) - link_mid(A, f.jc_a));
      f.jc_b = j;
    }
  return f;
}

}  // namespace bench
