// The debrief HTML page. Written for a surgeon reading it after a session: the verdict first (the
// leak-risk index and what drove it), then the timeline, the frames at the key moments, the plots
// and the full metric table.
#include "scoring/report.hpp"
#include "scoring/html_escape.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace scoring {

std::string base64(const std::string& in) {
  static const char* T = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    out += T[v >> 18];
    out += T[(v >> 12) & 63];
    out += T[(v >> 6) & 63];
    out += T[v & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    out += T[v >> 18];
    out += T[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += T[v >> 18];
    out += T[(v >> 12) & 63];
    out += T[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

namespace {

std::string esc(const std::string& s) { return scoring::html_escape(s); }

std::string f(double v, int prec = 2) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string fmt_value(const Metric& m) {
  if (!m.value) return "&ndash;";
  const double v = *m.value;
  if (m.unit == "count" || m.unit == "layers" || m.unit == "links") return f(v, std::floor(v) == v ? 0 : 1);
  const double a = std::fabs(v);
  if (a != 0 && a < 0.01) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2e", v);
    return b;
  }
  return f(v, a >= 100 ? 0 : a >= 10 ? 1 : 2);
}

const char* band_colour(const std::string& band) {
  return band == "low" ? "#1d7a3a" : band == "moderate" ? "#b86e00" : "#b3261e";
}

// Plain-language names of the leak-risk components and metric groups.
std::string component_name(const std::string& id) {
  static const std::map<std::string, std::string> n = {
      {"compression_time", "Compression before firing"},
      {"antimesenteric_misalignment", "Cut off the antimesenteric border"},
      {"incomplete_insertion", "Incomplete fork insertion"},
      {"depth_mismatch", "Unequal fork depths"},
      {"fork_parallelism", "Forks not parallel"},
      {"staple_line_tension", "Staple line under tension"},
      {"handling_errors", "Handling errors"},
      {"seam_integrity", "Staple line integrity"}};
  const auto it = n.find(id);
  return it == n.end() ? id : it->second;
}

std::string group_name(const std::string& g) {
  static const std::map<std::string, std::string> n = {{"timing", "Timing"},
                                                       {"motion", "Instrument motion (tool tip)"},
                                                       {"force", "Force and tissue handling"},
                                                       {"alignment", "Stapler placement at the fire"},
                                                       {"handling", "Handling counts"}};
  const auto it = n.find(g);
  return it == n.end() ? g : it->second;
}

const char* kPhaseColours[] = {"#8ecae6", "#ffb703", "#90be6d", "#f4a261", "#e76f51", "#b5838d", "#6d6875", "#a8dadc"};
const char* kToolColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b"};

struct Axis {
  double t0 = 0, t1 = 1;
  int x0 = 60, x1 = 880;
  double x(double t) const { return x0 + (t - t0) / (t1 - t0) * (x1 - x0); }
};

// A time plot of one quantity per tool, with the phases shaded behind it.
std::string plot(const std::string& title, const std::string& unit, const Series& s,
                 const std::vector<std::vector<double>>& rows, const std::vector<Phase>& phases, double dt) {
  const int W = 900, H = 200, top = 24, bottom = 170;
  Axis ax;
  ax.t1 = s.t_s.empty() ? 1 : std::max(1e-9, s.t_s.back());
  double vmax = 0;
  for (const auto& r : rows)
    for (double v : r) vmax = std::max(vmax, v);
  if (!(vmax > 0)) vmax = 1;
  // A round upper bound: 1, 2 or 5 times a power of ten.
  const double p = std::pow(10.0, std::floor(std::log10(vmax)));
  const double ymax = vmax <= p ? p : vmax <= 2 * p ? 2 * p : vmax <= 5 * p ? 5 * p : 10 * p;
  auto y = [&](double v) { return bottom - v / ymax * (bottom - top); };
  std::string o = "<svg class=\"plot\" viewBox=\"0 0 " + std::to_string(W) + " " + std::to_string(H) +
                  "\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"" + esc(title) + "\">";
  for (size_t i = 0; i < phases.size(); ++i) {
    const double a = ax.x(phases[i].from_step * dt), b = ax.x(phases[i].to_step * dt);
    o += "<rect x=\"" + f(a, 1) + "\" y=\"" + std::to_string(top) + "\" width=\"" + f(std::max(1.0, b - a), 1) +
         "\" height=\"" + std::to_string(bottom - top) + "\" fill=\"" + kPhaseColours[i % 8] + "\" opacity=\"0.18\"/>";
  }
  o += "<text x=\"" + std::to_string(ax.x0) + "\" y=\"16\" class=\"pt\">" + esc(title) + " (" + esc(unit) + ")</text>";
  const int ticks = ymax / p > 1.5 && ymax / p < 2.5 ? 4 : 5;  // 0.5 steps for 2 x 10^k, else 1 or 0.2
  for (int k = 0; k <= ticks; ++k) {
    const double v = ymax * k / ticks;
    o += "<line x1=\"" + std::to_string(ax.x0) + "\" x2=\"" + std::to_string(ax.x1) + "\" y1=\"" + f(y(v), 1) +
         "\" y2=\"" + f(y(v), 1) + "\" class=\"grid\"/>";
    o += "<text x=\"" + std::to_string(ax.x0 - 6) + "\" y=\"" + f(y(v) + 4, 1) + "\" class=\"yl\">" +
         f(v, ymax / ticks >= 1 ? 0 : ymax / ticks >= 0.1 ? 1 : 2) + "</text>";
  }
  const double step_s = ax.t1 > 40 ? 10 : ax.t1 > 10 ? 5 : 1;
  for (double t = 0; t <= ax.t1 + 1e-9; t += step_s)
    o += "<text x=\"" + f(ax.x(t), 1) + "\" y=\"" + std::to_string(bottom + 16) + "\" class=\"xl\">" + f(t, 0) +
         " s</text>";
  for (size_t r = 0; r < rows.size(); ++r) {
    std::string pts;
    for (size_t i = 0; i < rows[r].size() && i < s.t_s.size(); ++i)
      pts += f(ax.x(s.t_s[i]), 1) + "," + f(y(std::min(rows[r][i], ymax)), 1) + " ";
    o += "<polyline fill=\"none\" stroke=\"" + std::string(kToolColours[r % 5]) + "\" stroke-width=\"1.6\" points=\"" +
         pts + "\"/>";
    const int lx = ax.x1 - 110 * static_cast<int>(rows.size() - r);
    o += "<rect x=\"" + std::to_string(lx) + "\" y=\"6\" width=\"12\" height=\"4\" fill=\"" + kToolColours[r % 5] +
         "\"/><text x=\"" + std::to_string(lx + 16) + "\" y=\"12\" class=\"lg\">" +
         esc(r < s.tools.size() ? s.tools[r] : "") + "</text>";
  }
  o += "</svg>";
  return o;
}

std::string timeline(const ScoreResult& r) {
  const int W = 900, H = 40 + 26 * static_cast<int>(std::max<size_t>(1, r.phases.size()));
  const double dt = r.session.dt_s;
  Axis ax;
  ax.t1 = std::max(1e-9, r.session.steps * dt);
  std::string o = "<svg class=\"timeline\" viewBox=\"0 0 " + std::to_string(W) + " " + std::to_string(H + 30) +
                  "\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"phase timeline\">";
  for (size_t i = 0; i < r.phases.size(); ++i) {
    const Phase& p = r.phases[i];
    const double a = ax.x(p.from_step * dt), b = ax.x(p.to_step * dt);
    const int yy = 10 + 26 * static_cast<int>(i);
    o += "<rect x=\"" + f(a, 1) + "\" y=\"" + std::to_string(yy) + "\" width=\"" + f(std::max(2.0, b - a), 1) +
         "\" height=\"18\" rx=\"3\" fill=\"" + kPhaseColours[i % 8] + "\"/>";
    // The label right of the bar, or left of it near the right edge.
    const bool left = b > ax.x1 - 160;
    o += "<text x=\"" + f(left ? a - 6 : b + 6, 1) + "\" y=\"" + std::to_string(yy + 13) + "\" class=\"lg\"" +
         (left ? " text-anchor=\"end\"" : "") + ">" + esc(p.name) + " " + f((p.to_step - p.from_step) * dt, 1) + " s</text>";
  }
  for (const auto& [step, kind] : r.key_events) {
    const double x = ax.x(step * dt);
    o += "<line x1=\"" + f(x, 1) + "\" x2=\"" + f(x, 1) + "\" y1=\"4\" y2=\"" + std::to_string(H) +
         "\" stroke=\"#333\" stroke-dasharray=\"3,3\"/>";
  }
  const double step_s = ax.t1 > 40 ? 10 : ax.t1 > 10 ? 5 : 1;
  for (double t = 0; t <= ax.t1 + 1e-9; t += step_s)
    o += "<text x=\"" + f(ax.x(t), 1) + "\" y=\"" + std::to_string(H + 16) + "\" class=\"xl\">" + f(t, 0) + " s</text>";
  o += "</svg>";
  return o;
}

const char* kStyle = R"(
body{font-family:-apple-system,"Segoe UI",Roboto,"Helvetica Neue",Arial,sans-serif;color:#1b1b1b;margin:0;background:#f4f5f7}
main{max-width:960px;margin:0 auto;padding:24px 28px 48px;background:#fff}
h1{font-size:24px;margin:0 0 4px} h2{font-size:18px;margin:28px 0 10px;border-bottom:2px solid #e3e5e8;padding-bottom:4px}
.sub{color:#555;font-size:14px;margin-bottom:18px}
.verdict{display:flex;gap:20px;align-items:stretch;margin:8px 0 4px}
.card{border-radius:8px;padding:14px 18px;color:#fff;min-width:210px}
.card .big{font-size:44px;font-weight:700;line-height:1} .card .band{font-size:16px;text-transform:uppercase;letter-spacing:.05em;margin-top:6px}
.kf{flex:1;border:1px solid #e3e5e8;border-radius:8px;padding:10px 16px;font-size:14px}
.kf ul{margin:6px 0 0 18px;padding:0} .kf li{margin:3px 0}
.note{font-size:12px;color:#666;margin-top:6px}
table{border-collapse:collapse;width:100%;font-size:13px} th,td{padding:5px 8px;border-bottom:1px solid #eceef1;text-align:left;vertical-align:top}
th{background:#f7f8fa;font-weight:600} td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
tr.grp td{background:#eef2f6;font-weight:600}
.bar{background:#eceef1;border-radius:3px;height:10px;width:120px;display:inline-block;vertical-align:middle}
.bar span{display:block;height:10px;border-radius:3px}
.def{color:#666;font-size:12px}
.frames{display:grid;grid-template-columns:repeat(3,1fr);gap:10px}
.frames figure{margin:0} .frames img{width:100%;border-radius:4px;border:1px solid #ddd} .frames figcaption{font-size:13px;color:#333;margin-top:2px}
svg.plot,svg.timeline{width:100%;height:auto;display:block;margin:4px 0 10px}
svg text{font-size:11px;fill:#333} svg .pt{font-size:13px;font-weight:600} svg .yl{text-anchor:end} svg .xl{text-anchor:middle}
svg .grid{stroke:#e6e8eb;stroke-width:1}
)";

}  // namespace

std::string debrief_html(const ScoreResult& r, const std::vector<ReportFrame>& frames) {
  const SessionInfo& s = r.session;
  const LeakRisk& lr = r.leak_risk;
  std::string o = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                  "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
                  "<title>Debrief: " + esc(s.file) + "</title><style>" + kStyle + "</style></head><body><main>\n";
  o += "<h1>Stapled side-to-side anastomosis: debrief</h1>\n<div class=\"sub\">Session <b>" + esc(s.file) + "</b>";
  if (!s.participant.empty()) o += " &middot; participant <b>" + esc(s.participant) + "</b>";
  if (!s.cohort.empty()) o += " &middot; " + esc(s.cohort);
  if (s.attempt) o += " &middot; attempt " + std::to_string(*s.attempt);
  o += " &middot; " + f(s.steps * s.dt_s, 1) + " s recorded &middot; status " + esc(s.status) + "</div>\n";

  // Verdict: the index and the components that cost the most points.
  std::vector<const LeakComponent*> worst;
  for (const LeakComponent& c : lr.components)
    if (c.points > 0) worst.push_back(&c);
  std::stable_sort(worst.begin(), worst.end(), [](auto* a, auto* b) { return a->points > b->points; });
  o += "<div class=\"verdict\"><div class=\"card\" id=\"leak-risk\" style=\"background:" +
       std::string(band_colour(lr.band)) + "\"><div>Leak-risk index</div><div class=\"big\">" + f(lr.index, 0) +
       "<span style=\"font-size:20px\"> / 100</span></div><div class=\"band\">" + esc(lr.band) + " risk</div></div>";
  o += "<div class=\"kf\"><b>What drove the index</b><ul>";
  if (worst.empty()) o += "<li>No component above its threshold.</li>";
  for (size_t i = 0; i < worst.size() && i < 4; ++i) {
    const LeakComponent& c = *worst[i];
    o += "<li><b>" + esc(component_name(c.id)) + "</b>: " +
         (c.raw ? f(*c.raw, 2) + " " + esc(c.unit) + " (threshold " + f(c.threshold, 2) + ")" : esc(c.note)) + ", " +
         f(c.points, 1) + " points</li>";
  }
  const Metric* tt = r.metric("task_time");
  const Metric* ct = r.metric("compression_time");
  o += "</ul><div style=\"margin-top:8px\">Task time <b>" + (tt ? fmt_value(*tt) : "&ndash;") +
       " s</b> &middot; compression before firing <b>" + (ct ? fmt_value(*ct) : "&ndash;") + " s</b></div>";
  o += "<div class=\"note\">A model-based training index computed from the simulated performance, not a calibrated "
       "clinical probability of leakage.</div></div></div>\n";

  o += "<h2>Phase timeline</h2>\n" + timeline(r) + "\n";

  if (!frames.empty()) {
    o += "<h2>Key moments</h2>\n<div class=\"frames\">";
    for (const ReportFrame& fr : frames)
      o += "<figure><img alt=\"" + esc(fr.label) + "\" src=\"data:image/png;base64," + base64(fr.png) +
           "\"><figcaption><b>" + esc(fr.label) + "</b> at " + f(fr.step * s.dt_s, 2) + " s</figcaption></figure>";
    o += "</div>\n";
  }

  o += "<h2>Leak-risk breakdown</h2>\n<table id=\"leak-components\"><tr><th>component</th><th>measured</th>"
       "<th>fine up to</th><th>score 1 at</th><th>score</th><th>weight</th><th>points</th></tr>";
  for (const LeakComponent& c : lr.components) {
    const int pct = static_cast<int>(std::lround(100 * c.score));
    o += "<tr><td>" + esc(component_name(c.id)) + (c.note.empty() ? "" : "<div class=\"def\">" + esc(c.note) + "</div>") +
         "</td><td class=\"num\">" + (c.raw ? f(*c.raw, 2) + " " + esc(c.unit) : "&ndash;") + "</td><td class=\"num\">" +
         f(c.threshold, 2) + "</td><td class=\"num\">" + f(c.saturation, 2) + "</td><td><span class=\"bar\"><span style=\"width:" +
         std::to_string(pct) + "%;background:" + (c.score < 0.25 ? "#1d7a3a" : c.score < 0.6 ? "#b86e00" : "#b3261e") +
         "\"></span></span> " + f(c.score, 2) + "</td><td class=\"num\">" + f(c.weight, 0) + "</td><td class=\"num\">" +
         f(c.points, 1) + "</td></tr>";
  }
  o += "</table>\n<div class=\"note\">Not assessed (not modelled by the simulator, never scored as zero): ";
  for (size_t i = 0; i < lr.not_assessed.size(); ++i)
    o += (i ? "; " : "") + esc(lr.not_assessed[i].id) + " (" + esc(lr.not_assessed[i].reason) + ")";
  o += ".</div>\n";

  o += "<h2>Over time</h2>\n";
  o += plot("Tool-tip speed", "mm/s", r.series, r.series.speed_mm_s, r.phases, s.dt_s);
  if (!r.series.force_N.empty()) o += plot("Force of the tissue on each tool", "N", r.series, r.series.force_N, r.phases, s.dt_s);
  o += plot("Jaw opening (1 open, 0 closed)", "1", r.series, r.series.jaw, r.phases, s.dt_s);

  o += "<h2>All metrics</h2>\n<table id=\"metrics\"><tr><th>metric</th><th>tool</th><th>value</th><th>unit</th>"
       "<th>at</th><th>definition</th></tr>";
  std::string group;
  for (const Metric& m : r.metrics) {
    if (m.group != group) {
      group = m.group;
      o += "<tr class=\"grp\"><td colspan=\"6\">" + esc(group_name(group)) + "</td></tr>";
    }
    o += "<tr data-metric=\"" + esc(m.id) + "\"><td>" + esc(m.id) + "</td><td>" + esc(m.tool) +
         (m.limb.empty() ? "" : " (limb " + esc(m.limb) + ")") + "</td><td class=\"num\">" + fmt_value(m) + "</td><td>" +
         esc(m.unit) + "</td><td class=\"num\">" + (m.step ? f(*m.step * s.dt_s, 2) + " s" : "") +
         "</td><td class=\"def\">" + esc(m.definition) + (m.lower_is_better ? "" : " (higher is better)") + "</td></tr>";
  }
  o += "</table>\n<div class=\"note\">Session digest " + esc(s.digest) + " &middot; build " + esc(s.build) + " &middot; " +
       (r.with_replay ? "force, strain and seam metrics from the replayed simulation" : "events and samples only") +
       ". Definitions: scoring/METRICS.md.</div>\n</main></body></html>\n";
  return o;
}

}  // namespace scoring
