// SVG plots of a study: box plots with every session's point per metric and cohort, learning
// curves with the expert band, CUSUM charts with their decision limits. Plain SVG 1.1, no scripts.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "scoring/study_output.hpp"
#include "scoring/html_escape.hpp"

namespace scoring {
namespace {

constexpr double kW = 520, kH = 330, kL = 70, kR = 20, kT = 36, kB = 50;

std::string colour(const std::string& cohort) {
  if (cohort == "novice") return "#d62728";
  if (cohort == "intermediate") return "#ff7f0e";
  if (cohort == "expert") return "#1f77b4";
  return "#7f7f7f";
}

std::string esc(const std::string& s) { return scoring::html_escape(s); }

std::string f2(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

struct Axis {
  double lo = 0, hi = 1;
  void fit(double a, double b) {
    lo = a;
    hi = b;
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const double pad = 0.06 * (hi - lo);
    lo -= pad;
    hi += pad;
  }
  double y(double v) const { return kT + (kH - kT - kB) * (1 - (v - lo) / (hi - lo)); }
};

std::string head(const std::string& title, const std::string& ylabel, const Axis& ax) {
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + f2(kW) + "\" height=\"" + f2(kH) +
                  "\" viewBox=\"0 0 " + f2(kW) + " " + f2(kH) + "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + f2(kW / 2) + "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">" + esc(title) + "</text>\n";
  s += "<text transform=\"translate(14," + f2((kT + kH - kB) / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
       esc(ylabel) + "</text>\n";
  for (int i = 0; i <= 4; ++i) {
    const double v = ax.lo + (ax.hi - ax.lo) * i / 4;
    const double y = ax.y(v);
    s += "<line x1=\"" + f2(kL) + "\" x2=\"" + f2(kW - kR) + "\" y1=\"" + f2(y) + "\" y2=\"" + f2(y) +
         "\" stroke=\"#e0e0e0\"/>\n";
    s += "<text x=\"" + f2(kL - 6) + "\" y=\"" + f2(y + 4) + "\" text-anchor=\"end\">" + fmt_num(v) + "</text>\n";
  }
  s += "<line x1=\"" + f2(kL) + "\" x2=\"" + f2(kL) + "\" y1=\"" + f2(kT) + "\" y2=\"" + f2(kH - kB) + "\" stroke=\"black\"/>\n";
  s += "<line x1=\"" + f2(kL) + "\" x2=\"" + f2(kW - kR) + "\" y1=\"" + f2(kH - kB) + "\" y2=\"" + f2(kH - kB) + "\" stroke=\"black\"/>\n";
  return s;
}

std::string label(const MetricInfo& m) { return m.unit.empty() ? m.id : m.id + " [" + m.unit + "]"; }
std::string file_id(const std::string& id) {
  std::string o;
  for (char c : id) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-') ? c : '_';
  return o;
}

std::string box_plot(const StudyResult& r, const MetricStudy& m) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& v : m.values)
    for (double x : v) { lo = std::min(lo, x); hi = std::max(hi, x); }
  if (!std::isfinite(lo)) { lo = 0; hi = 1; }
  Axis ax;
  ax.fit(lo, hi);
  std::string s = head(m.info.id + (m.info.lower_is_better ? " (lower is better)" : " (higher is better)"), label(m.info), ax);
  const double band = (kW - kL - kR) / static_cast<double>(std::max<size_t>(1, r.cohorts.size()));
  for (size_t c = 0; c < r.cohorts.size(); ++c) {
    const double cx = kL + band * (c + 0.5);
    const std::string col = colour(r.cohorts[c]);
    s += "<text x=\"" + f2(cx) + "\" y=\"" + f2(kH - kB + 16) + "\" text-anchor=\"middle\">" + esc(r.cohorts[c]) +
         " (n=" + std::to_string(m.values[c].size()) + ")</text>\n";
    if (m.values[c].empty()) continue;
    const stats::Summary& su = m.summary[c];
    const double w = band * 0.35;
    s += "<line x1=\"" + f2(cx) + "\" x2=\"" + f2(cx) + "\" y1=\"" + f2(ax.y(su.min)) + "\" y2=\"" + f2(ax.y(su.max)) +
         "\" stroke=\"" + col + "\"/>\n";
    s += "<rect x=\"" + f2(cx - w / 2) + "\" y=\"" + f2(ax.y(su.q3)) + "\" width=\"" + f2(w) + "\" height=\"" +
         f2(std::max(0.5, ax.y(su.q1) - ax.y(su.q3))) + "\" fill=\"" + col + "\" fill-opacity=\"0.15\" stroke=\"" + col + "\"/>\n";
    s += "<line x1=\"" + f2(cx - w / 2) + "\" x2=\"" + f2(cx + w / 2) + "\" y1=\"" + f2(ax.y(su.median)) + "\" y2=\"" +
         f2(ax.y(su.median)) + "\" stroke=\"" + col + "\" stroke-width=\"2.5\"/>\n";
    for (size_t i = 0; i < m.values[c].size(); ++i) {
      const double jit = (static_cast<double>((i * 7919) % 21) - 10) / 10 * w * 0.45;  // fixed, not random
      s += "<circle cx=\"" + f2(cx + jit) + "\" cy=\"" + f2(ax.y(m.values[c][i])) + "\" r=\"3\" fill=\"" + col +
           "\" fill-opacity=\"0.7\"/>\n";
    }
  }
  s += "<text x=\"" + f2(kW - kR) + "\" y=\"" + f2(kH - 8) +
       "\" text-anchor=\"end\" fill=\"#555\">box: quartiles (R type 7), line: median, whiskers: min-max, dots: sessions</text>\n";
  return s + "</svg>\n";
}

double attempt_x(int64_t a, int64_t amax) {
  return kL + (kW - kL - kR) * (static_cast<double>(a) - 0.5) / static_cast<double>(std::max<int64_t>(1, amax));
}

std::string x_axis(int64_t amax, const std::string& name) {
  std::string s;
  for (int64_t a = 1; a <= amax; ++a)
    s += "<text x=\"" + f2(attempt_x(a, amax)) + "\" y=\"" + f2(kH - kB + 16) + "\" text-anchor=\"middle\">" +
         std::to_string(a) + "</text>\n";
  s += "<text x=\"" + f2((kL + kW - kR) / 2) + "\" y=\"" + f2(kH - kB + 32) + "\" text-anchor=\"middle\">" + name + "</text>\n";
  return s;
}

std::string learning_plot(const StudyResult& r, const LearningCurve& lc, const MetricInfo& info) {
  double lo = INFINITY, hi = -INFINITY;
  int64_t amax = 1;
  for (const ParticipantCurve& p : lc.participants)
    for (const auto& [a, v] : p.points) { lo = std::min(lo, v); hi = std::max(hi, v); amax = std::max(amax, a); }
  if (!std::isfinite(lo)) { lo = 0; hi = 1; }
  Axis ax;
  ax.fit(lo, hi);
  std::string s = head("learning curve: " + lc.metric, label(info), ax);
  if (lc.expert_q1 && lc.expert_q3) {
    const double y1 = ax.y(*lc.expert_q3), y2 = ax.y(*lc.expert_q1);
    s += "<rect x=\"" + f2(kL) + "\" y=\"" + f2(y1) + "\" width=\"" + f2(kW - kL - kR) + "\" height=\"" +
         f2(std::max(0.5, y2 - y1)) + "\" fill=\"#1f77b4\" fill-opacity=\"0.12\"/>\n";
    s += "<text x=\"" + f2(kW - kR - 4) + "\" y=\"" + f2(y1 - 3) + "\" text-anchor=\"end\" fill=\"#1f77b4\">expert IQR</text>\n";
  }
  for (const ParticipantCurve& p : lc.participants) {
    std::string pts;
    for (const auto& [a, v] : p.points) pts += f2(attempt_x(a, amax)) + "," + f2(ax.y(v)) + " ";
    s += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + colour(r.cohorts[static_cast<size_t>(p.cohort)]) +
         "\" stroke-opacity=\"0.35\"/>\n";
  }
  for (size_t c = 0; c < r.cohorts.size(); ++c) {
    std::string pts;
    for (size_t i = 0; i < lc.attempts.size(); ++i)
      if (lc.median[c][i]) pts += f2(attempt_x(lc.attempts[i], amax)) + "," + f2(ax.y(*lc.median[c][i])) + " ";
    if (pts.empty()) continue;
    s += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + colour(r.cohorts[c]) + "\" stroke-width=\"3\"/>\n";
    s += "<text x=\"" + f2(kL + 8) + "\" y=\"" + f2(kT + 14 + 14 * static_cast<double>(c)) + "\" fill=\"" +
         colour(r.cohorts[c]) + "\">" + esc(r.cohorts[c]) + " median</text>\n";
  }
  s += x_axis(amax, "attempt");
  return s + "</svg>\n";
}

std::string cusum_plot(const StudyResult& r, const LearningCurve& lc) {
  if (lc.participants.empty() || !lc.proficiency) return "";
  const stats::Cusum& c0 = lc.participants.front().cusum;
  double lo = -c0.h0, hi = c0.h1;
  int64_t amax = 1;
  for (const ParticipantCurve& p : lc.participants) {
    amax = std::max<int64_t>(amax, static_cast<int64_t>(p.cusum.path.size()));
    for (double v : p.cusum.path) { lo = std::min(lo, v); hi = std::max(hi, v); }
  }
  lo = std::min(lo, 0.0);
  Axis ax;
  ax.fit(lo, hi);
  std::string s = head("CUSUM: " + lc.metric + " (proficiency " + fmt_num(*lc.proficiency) + ", " + lc.proficiency_source + ")",
                       "cumulative sum", ax);
  auto hline = [&](double v, const std::string& col, const std::string& text) {
    s += "<line x1=\"" + f2(kL) + "\" x2=\"" + f2(kW - kR) + "\" y1=\"" + f2(ax.y(v)) + "\" y2=\"" + f2(ax.y(v)) +
         "\" stroke=\"" + col + "\" stroke-dasharray=\"6 4\"/>\n";
    s += "<text x=\"" + f2(kW - kR - 4) + "\" y=\"" + f2(ax.y(v) - 3) + "\" text-anchor=\"end\" fill=\"" + col + "\">" +
         text + "</text>\n";
  };
  hline(c0.h1, "#d62728", "h1 = " + fmt_num(c0.h1) + " (unacceptable)");
  hline(-c0.h0, "#2ca02c", "-h0 = " + fmt_num(-c0.h0) + " (proficient)");
  auto x = [&](double t) { return kL + (kW - kL - kR) * t / static_cast<double>(amax); };
  for (const ParticipantCurve& p : lc.participants) {
    std::string pts = f2(x(0)) + "," + f2(ax.y(0)) + " ";
    for (size_t i = 0; i < p.cusum.path.size(); ++i) pts += f2(x(static_cast<double>(i + 1))) + "," + f2(ax.y(p.cusum.path[i])) + " ";
    s += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"" + colour(r.cohorts[static_cast<size_t>(p.cohort)]) +
         "\" stroke-opacity=\"0.6\" stroke-width=\"1.5\"/>\n";
  }
  for (int64_t a = 0; a <= amax; ++a)
    s += "<text x=\"" + f2(x(static_cast<double>(a))) + "\" y=\"" + f2(kH - kB + 16) + "\" text-anchor=\"middle\">" +
         std::to_string(a) + "</text>\n";
  s += "<text x=\"" + f2((kL + kW - kR) / 2) + "\" y=\"" + f2(kH - kB + 32) + "\" text-anchor=\"middle\">attempt</text>\n";
  return s + "</svg>\n";
}

}  // namespace

std::vector<SvgFile> study_plots(const StudyResult& r) {
  std::vector<SvgFile> out;
  for (const MetricStudy& m : r.metrics) {
    size_t n = 0;
    for (const auto& v : m.values) n += v.size();
    if (n > 0) out.push_back({"box_" + file_id(m.info.id) + ".svg", box_plot(r, m)});  // nothing to plot otherwise
  }
  for (const LearningCurve& lc : r.learning) {
    const MetricInfo* info = nullptr;
    for (const MetricStudy& m : r.metrics)
      if (m.info.id == lc.metric) info = &m.info;
    out.push_back({"learning_" + file_id(lc.metric) + ".svg", learning_plot(r, lc, *info)});
    const std::string c = cusum_plot(r, lc);
    if (!c.empty()) out.push_back({"cusum_" + file_id(lc.metric) + ".svg", c});
  }
  return out;
}

}  // namespace scoring
