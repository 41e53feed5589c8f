// Metrics of the simulated state: tool force, tissue strain, the staple line (seam).
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "scoring/metrics.hpp"
#include "sim/tool_geometry.hpp"

namespace scoring {

// ---- Force ------------------------------------------------------------------------------------

void ForceObserver::begin(const sim::World& w) {
  dt = w.scene().dt;
  tools.clear();
  for (const sim::ToolSpec& t : w.scene().tools) tools.push_back(t.name);
  magnitude_N.assign(tools.size(), {});
}

void ForceObserver::after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult&) {
  const auto& ts = w.state().tools;
  for (size_t t = 0; t < magnitude_N.size() && t < ts.size(); ++t)
    magnitude_N[t].push_back(static_cast<float>(sim::norm(ts[t].force)));
}

void force_metrics(const ForceObserver& f, const ScoringConfig& cfg, std::vector<Metric>& out) {
  for (size_t t = 0; t < f.tools.size(); ++t) {
    const std::vector<float>& m = f.magnitude_N[t];
    double mx = 0, sum = 0, sq = 0, above = 0;
    int64_t at = -1;
    for (size_t k = 0; k < m.size(); ++k) {
      const double v = m[k];
      if (v > mx) {
        mx = v;
        at = static_cast<int64_t>(k);
      }
      sum += v;
      sq += v * v;
      if (v > cfg.force_threshold_N) above += f.dt;
    }
    const bool any = !m.empty();
    const double n = static_cast<double>(m.size());
    const std::optional<int64_t> last = any ? std::optional<int64_t>(static_cast<int64_t>(m.size()) - 1) : std::nullopt;
    const std::string& name = f.tools[t];
    add_metric(out, "force_max", "force", name, any ? std::optional<double>(mx) : std::nullopt, "N",
               at >= 0 ? std::optional<int64_t>(at) : last, true, "largest |force of the tissue on the tool| over the session");
    add_metric(out, "force_mean", "force", name, any ? std::optional<double>(sum / n) : std::nullopt, "N", last, true,
               "mean |tissue force| over every step of the session");
    add_metric(out, "force_rms", "force", name, any ? std::optional<double>(std::sqrt(sq / n)) : std::nullopt, "N", last, true,
               "root mean square |tissue force| over every step");
    add_metric(out, "force_integral", "force", name, any ? std::optional<double>(sum * f.dt) : std::nullopt, "N s", last, true,
               "force-time integral: sum of |tissue force| * dt");
    add_metric(out, "force_time_above", "force", name, any ? std::optional<double>(above) : std::nullopt, "s", last, true,
               "time the |tissue force| was above force.threshold_N");
  }
}

// ---- Strain (tissue damage proxy) ---------------------------------------------------------------

void StrainObserver::begin(const sim::World& w) { dt = w.scene().dt; }

void StrainObserver::after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult&) {
  const sim::State& s = w.state();
  int64_t over = 0;
  for (const sim::Link& l : s.links) {
    // The wall's stretch links (in-layer, cross-layer); seam links and the quads' shear diagonals
    // (sim/shear.hpp: they strain with the same stretch and would count it twice) are left out.
    if (!l.alive || l.ring != 1 || l.kind == sim::LinkKind::Seam || l.kind == sim::LinkKind::Shear ||
        !(l.rest > 0))
      continue;
    const double e = (sim::norm(s.x[l.a] - s.x[l.b]) - l.rest) / l.rest;
    if (e > limit_) ++over;
    if (e > max_strain) {
      max_strain = e;
      max_strain_step = s.step - 1;
    }
  }
  if (over > 0) ++steps_over;
  if (over > max_links_over) {
    max_links_over = over;
    max_links_step = s.step - 1;
  }
}

void strain_metrics(const StrainObserver& s, std::vector<Metric>& out) {
  add_metric(out, "damage_time", "force", "", s.steps_over * s.dt, "s", std::nullopt, true,
             "time any stretch link of the tissue was strained beyond force.strain_limit (tissue damage proxy)");
  add_metric(out, "damage_extent", "force", "", static_cast<double>(s.max_links_over), "links",
             s.max_links_step >= 0 ? std::optional<int64_t>(s.max_links_step) : std::nullopt, true,
             "largest number of stretch links strained beyond force.strain_limit at one step");
  add_metric(out, "max_link_strain", "force", "", s.max_strain, "ratio",
             s.max_strain_step >= 0 ? std::optional<int64_t>(s.max_strain_step) : std::nullopt, true,
             "largest (l - l0) / l0 of any stretch link over the session (seam links excluded)");
}

// ---- Seam -------------------------------------------------------------------------------------

void SeamObserver::after_step(const sim::World& w, const sim::InputFrame&, const sim::StepResult& r) {
  for (const sim::Event& e : r.events) {
    if (const sim::FireEvent* p = e.as<sim::FireEvent>(); p && fire_step < 0) {
      fire_step = e.step;
      const sim::Scene& sc = w.scene();
      int ia = -1, ic = -1;
      for (int t = 0; t < static_cast<int>(sc.tools.size()); ++t) {
        if (sc.tools[t].kind == sim::ToolKind::StaplerAnvil && ia < 0) ia = t;
        if (sc.tools[t].kind == sim::ToolKind::StaplerCartridge && ic < 0) ic = t;
      }
      if (ia < 0 || ic < 0) continue;
      // The cutting plane of sim/tool_stapler.cpp: through the anvil centre, spanned by the mean fork
      // axis u and the lateral offset towards the cartridge centre.
      const sim::ToolState& A = w.state().tools[ia];
      const sim::ToolState& B = w.state().tools[ic];
      sim::Vec3 u = sim::tool_axis(A) + sim::tool_axis(B);
      u = sim::norm(u) > 1e-9 ? sim::normalized(u) : sim::tool_axis(A);
      const sim::Vec3 cA = sim::tool_to_world(A, sim::Vec3{0.5 * sc.tools[ia].length, 0, 0});
      const sim::Vec3 cB = sim::tool_to_world(B, sim::Vec3{0.5 * sc.tools[ic].length, 0, 0});
      const sim::Vec3 off = cB - cA, lat = off - u * sim::dot(off, u);
      const sim::Vec3 nrm = sim::cross(u, lat);
      if (!(sim::norm(nrm) > 1e-12)) continue;
      const sim::Vec3 n = sim::normalized(nrm);
      const int64_t lc = p->layers_cut;
      double sq = 0;
      int cnt = 0;
      for (const std::string* name : {&p->limb_a, &p->limb_b}) {
        for (size_t l = 0; l < sc.limbs.size(); ++l) {
          if (sc.limbs[l].name != *name) continue;
          const sim::LimbLayout& lay = w.limbs()[l];
          for (int i = 0; i < lc && i < lay.layers; ++i) {
            const double d = sim::dot(w.state().x[lay.particle(i, sc.limbs[l].antimesenteric)] - cA, n);
            sq += d * d;
            ++cnt;
          }
        }
      }
      if (cnt > 0) am_plane_rms_mm = std::sqrt(sq / cnt) * 1e3;
    } else if (e.kind() == "withdraw" && fire_step >= 0) {
      withdrawn_after_fire = true;
      measure_seam(w);
      seam_step = e.step;
    }
  }
}

void SeamObserver::end(const sim::World& w) {
  if (fire_step >= 0 && !withdrawn_after_fire) {
    measure_seam(w);
    seam_step = w.step_count() - 1;
  }
}

void SeamObserver::measure_seam(const sim::World& w) {
  const sim::State& s = w.state();
  double mx = 0, sum = 0;
  int64_t n = 0;
  for (const sim::Link& l : s.links) {
    if (!l.alive || l.kind != sim::LinkKind::Seam || l.ring != 1 || !(l.rest > 0)) continue;
    const double e = (sim::norm(s.x[l.a] - s.x[l.b]) - l.rest) / l.rest;
    mx = std::max(mx, e);
    sum += e;
    ++n;
  }
  seam_links = n;
  if (n > 0) {
    seam_strain_max = mx;
    seam_strain_mean = sum / static_cast<double>(n);
  } else {
    seam_strain_max.reset();
    seam_strain_mean.reset();
  }
}

void seam_metrics(const SeamObserver& s, std::vector<Metric>& out) {
  const std::optional<int64_t> fire = s.fire_step >= 0 ? std::optional<int64_t>(s.fire_step) : std::nullopt;
  const std::optional<int64_t> seam = s.seam_step >= 0 ? std::optional<int64_t>(s.seam_step) : std::nullopt;
  add_metric(out, "am_plane_rms_mm", "alignment", "", s.am_plane_rms_mm, "mm", fire, true,
             "RMS distance of the antimesenteric particles of the cut layers (both limbs) from the cutting plane at the fire");
  add_metric(out, "seam_strain_max", "force", "", s.seam_strain_max, "ratio", seam, true,
             "largest strain (l - l0) / l0 of the seam (staple-line) links after the last withdrawal");
  add_metric(out, "seam_strain_mean", "force", "", s.seam_strain_mean, "ratio", seam, true,
             "mean strain of the seam links after the last withdrawal");
}

}  // namespace scoring
