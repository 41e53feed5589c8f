// Stapler depth alignment at the fire, from the fire event and the scene.
#include <algorithm>
#include <cmath>

#include "scoring/metrics.hpp"

namespace scoring {

namespace {

// A field of the fire event, if there was a fire.
template <class T>
std::optional<double> num(const sim::FireEvent* p, T sim::FireEvent::*field) {
  if (!p) return std::nullopt;
  return static_cast<double>(p->*field);
}

const LimbInfo* limb_named(const SessionData& s, const sim::FireEvent* p, std::string sim::FireEvent::*field) {
  if (!p) return nullptr;
  for (const LimbInfo& l : s.limbs)
    if (l.name == p->*field) return &l;
  return nullptr;
}

// Signed circular offset of j_c + 1/2 from the antimesenteric index, in links, in (-C/2, C/2].
double offset(int jc, int am, int C) {
  double d = (jc + 0.5) - am;
  while (d > 0.5 * C) d -= C;
  while (d <= -0.5 * C) d += C;
  return d;
}

}  // namespace

void alignment_metrics(const SessionData& s, std::vector<Metric>& out) {
  const sim::Event* fire = nullptr;
  for (const sim::Event& e : s.events)
    if (e.kind() == "fire") {
      fire = &e;
      break;
    }
  const sim::FireEvent* p = fire ? fire->as<sim::FireEvent>() : nullptr;
  // am/dj are unknown (-1) in files recorded before they were added: then from the scene and jc.
  const sim::FireEvent* am = p && p->am_a >= 0 && p->am_b >= 0 ? p : nullptr;
  const std::optional<int64_t> at = fire ? std::optional<int64_t>(fire->step) : std::nullopt;
  const ToolTrack *anvil = nullptr, *cart = nullptr;
  for (const ToolTrack& t : s.tools) {
    if (t.kind == sim::ToolKind::StaplerAnvil && !anvil) anvil = &t;
    if (t.kind == sim::ToolKind::StaplerCartridge && !cart) cart = &t;
  }
  const LimbInfo* la = limb_named(s, p, &sim::FireEvent::limb_a);
  const LimbInfo* lb = limb_named(s, p, &sim::FireEvent::limb_b);
  struct Fork {
    const ToolTrack* tool;
    const LimbInfo* limb;
    std::optional<double> depth, layers, jc, am, dj;
  };
  using F = sim::FireEvent;
  Fork forks[2] = {{anvil, la, num(p, &F::depth_anvil_mm), num(p, &F::layers_anvil), num(p, &F::jc_a), num(am, &F::am_a),
                    num(am, &F::dj_a)},
                   {cart, lb, num(p, &F::depth_cartridge_mm), num(p, &F::layers_cartridge), num(p, &F::jc_b),
                    num(am, &F::am_b), num(am, &F::dj_b)}};
  std::optional<double> worst_deg, min_ratio;
  for (Fork& f : forks) {
    if (!f.tool) continue;
    const std::string& name = f.tool->name;
    const std::string limb = f.limb ? f.limb->name : "";
    std::optional<double> ratio;
    if (f.depth && f.tool->length_mm > 0) ratio = *f.depth / f.tool->length_mm;
    if (ratio) min_ratio = min_ratio ? std::min(*min_ratio, *ratio) : *ratio;
    add_metric(out, "insertion_depth_mm", "alignment", name, f.depth, "mm", at, false,
               "the fork's insertion depth along its limb's axis from the open end at the fire", limb);
    add_metric(out, "insertion_depth_layers", "alignment", name, f.layers, "layers", at, false,
               "particle layers i with i * layer_spacing <= depth at the fire", limb);
    add_metric(out, "insertion_ratio", "alignment", name, ratio, "ratio", at, false,
               "insertion depth over the fork length at the fire (1 = fully inserted)", limb);
    // Antimesenteric error: |j_c + 1/2 - am| on the ring; the cut lies between two particles, so
    // the grid cannot do better than 1/2 link.
    std::optional<double> links, deg, arc;
    if (f.limb && f.jc) {
      const int C = f.limb->per_layer;
      const int am = f.am ? static_cast<int>(*f.am) : f.limb->antimesenteric;
      const double d = f.dj ? *f.dj : offset(static_cast<int>(*f.jc), am, C);
      links = std::fabs(d);
      deg = *links * 360.0 / C;
      arc = *links * 2 * M_PI * f.limb->radius_mm / C;
      worst_deg = worst_deg ? std::max(*worst_deg, *deg) : *deg;
    }
    const std::string floor_note = " (the cut lies between particles j_c and j_c + 1: 1/2 link is the grid's floor)";
    add_metric(out, "antimesenteric_error_links", "alignment", name, links, "links", at, true,
               "circular distance of the cut j_c + 1/2 from the limb's antimesenteric index" + floor_note, limb);
    add_metric(out, "antimesenteric_error_deg", "alignment", name, deg, "deg", at, true,
               "antimesenteric error as an angle about the limb axis: links * 360 / C" + floor_note, limb);
    add_metric(out, "antimesenteric_error_mm", "alignment", name, arc, "mm", at, true,
               "antimesenteric error as arc length on the limb's rest circle: links * 2 pi r / C" + floor_note, limb);
  }
  add_metric(out, "antimesenteric_error_deg", "alignment", "", worst_deg, "deg", at, true,
             "the larger of the two limbs' antimesenteric errors (deg)");
  std::optional<double> mm, layers;
  if (forks[0].depth && forks[1].depth) mm = std::fabs(*forks[0].depth - *forks[1].depth);
  if (forks[0].layers && forks[1].layers) layers = std::fabs(*forks[0].layers - *forks[1].layers);
  add_metric(out, "depth_mismatch_mm", "alignment", "", mm, "mm", at, true, "|depth anvil - depth cartridge| at the fire");
  add_metric(out, "depth_mismatch_layers", "alignment", "", layers, "layers", at, true,
             "|layers anvil - layers cartridge| at the fire");
  add_metric(out, "min_insertion_ratio", "alignment", "", min_ratio, "ratio", at, false,
             "the smaller of the two forks' insertion ratios");
  // Layers cut against the layers the forks could cut: a fully inserted fork covers
  // floor(length / spacing) + 1 layers; split and join cut at most L - 1.
  const std::optional<double> cut = num(p, &sim::FireEvent::layers_cut);
  std::optional<double> possible, cut_ratio, line;
  if (la && lb && anvil && cart) {
    auto cap = [](const LimbInfo& l, const ToolTrack& t) {
      return std::min(l.layers, static_cast<int>(std::floor(t.length_mm / l.spacing_mm)) + 1);
    };
    possible = std::min({cap(*la, *anvil), cap(*lb, *cart), std::min(la->layers, lb->layers) - 1});
    if (cut && *possible > 0) cut_ratio = *cut / *possible;
    if (cut) line = std::max(0.0, *cut - 1) * std::min(la->spacing_mm, lb->spacing_mm);
  }
  add_metric(out, "layers_cut", "alignment", "", cut, "layers", at, false, "L_c, the layers cut by the fire");
  add_metric(out, "layers_possible", "alignment", "", possible, "layers", at, false,
             "layers fully inserted forks could cut: min(floor(fork length / spacing) + 1 per limb, L - 1)");
  add_metric(out, "layers_cut_ratio", "alignment", "", cut_ratio, "ratio", at, false, "layers_cut / layers_possible");
  add_metric(out, "fork_angle_deg", "alignment", "", num(p, &sim::FireEvent::angle_deg), "deg", at, true,
             "angle between the two fork axes at the fire");
  const std::optional<double> heel = num(p, &sim::FireEvent::heel_offset_mm);
  add_metric(out, "heel_offset_mm", "alignment", "", heel ? std::optional<double>(std::fabs(*heel)) : std::nullopt, "mm", at,
             true, "|offset of the two fork heels along the mean fork axis| at the fire");
  add_metric(out, "staple_line_length_mm", "alignment", "", line, "mm", at, false,
             "common channel length: (L_c - 1) * layer spacing, from the open end to the last cut layer");
}

}  // namespace scoring
