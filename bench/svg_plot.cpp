#include "bench/svg_plot.hpp"
#include "scoring/html_escape.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace bench {

namespace {

std::string esc(const std::string& s) { return scoring::html_escape(s); }

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

std::string tick_label(double v, bool log) {
  char b[32];
  if (log) {
    const int e = static_cast<int>(std::lround(std::log10(v)));
    if (e >= -2 && e <= 3) std::snprintf(b, sizeof b, "%g", std::pow(10.0, e));
    else std::snprintf(b, sizeof b, "1e%d", e);
  } else {
    std::snprintf(b, sizeof b, "%g", v);
  }
  return b;
}

struct Axis {
  bool log = true;
  double lo = 0, hi = 1;
  double map(double v) const { return log ? std::log10(v) : v; }
  double frac(double v) const { return (map(v) - lo) / (hi - lo); }
};

Axis make_axis(const std::vector<double>& vals, bool log) {
  Axis a;
  a.log = log;
  double lo = INFINITY, hi = -INFINITY;
  for (double v : vals) {
    if (!std::isfinite(v) || (log && !(v > 0))) continue;
    lo = std::min(lo, a.map(v));
    hi = std::max(hi, a.map(v));
  }
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (log) {
    lo = std::floor(lo);
    hi = std::ceil(hi);
    if (hi <= lo) hi = lo + 1;
  } else {
    const double pad = (hi - lo) * 0.05 + (hi == lo ? 1 : 0);
    lo -= pad;
    hi += pad;
  }
  a.lo = lo;
  a.hi = hi;
  return a;
}

std::vector<double> ticks(const Axis& a) {
  std::vector<double> t;
  if (a.log) {
    for (int e = static_cast<int>(a.lo); e <= static_cast<int>(a.hi); ++e) t.push_back(std::pow(10.0, e));
  } else {
    const double span = a.hi - a.lo;
    const double raw = span / 6;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    double step = mag;
    for (double m : {1.0, 2.0, 5.0, 10.0})
      if (raw <= m * mag) { step = m * mag; break; }
    for (double v = std::ceil(a.lo / step) * step; v <= a.hi + 1e-12 * span; v += step) t.push_back(v);
  }
  return t;
}

bool ok(const Axis& a, double v) { return std::isfinite(v) && (!a.log || v > 0); }

}  // namespace

std::string palette(int i) {
  static const char* c[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  return c[((i % 8) + 8) % 8];
}

std::string render_svg(const Plot& p) {
  std::vector<double> xs, ys;
  for (const PlotSeries& s : p.series) {
    xs.insert(xs.end(), s.x.begin(), s.x.end());
    ys.insert(ys.end(), s.y.begin(), s.y.end());
  }
  const Axis ax = make_axis(xs, p.logx), ay = make_axis(ys, p.logy);
  size_t longest = 0;
  for (const PlotSeries& s : p.series) longest = std::max(longest, s.name.size());
  const double L = 90, R = std::max(210.0, 60.0 + 6.8 * static_cast<double>(longest)), T = 50, B = 70;  // legend right
  const double W = std::max(p.width, static_cast<int>(L + R + 400)) - L - R, H = p.height - T - B;
  auto X = [&](double v) { return L + ax.frac(v) * W; };
  auto Y = [&](double v) { return T + (1 - ay.frac(v)) * H; };
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  const int width = std::max(p.width, static_cast<int>(L + R + 400));
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << p.height
    << "\" viewBox=\"0 0 " << width << " " << p.height << "\" font-family=\"Helvetica, Arial, sans-serif\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"" << num(L + W / 2) << "\" y=\"28\" font-size=\"16\" text-anchor=\"middle\">" << esc(p.title)
    << "</text>\n";
  // Grid and ticks.
  for (double t : ticks(ax)) {
    const double x = X(t);
    o << "<line x1=\"" << num(x) << "\" y1=\"" << num(T) << "\" x2=\"" << num(x) << "\" y2=\"" << num(T + H)
      << "\" stroke=\"#e0e0e0\"/>\n";
    o << "<text x=\"" << num(x) << "\" y=\"" << num(T + H + 18) << "\" font-size=\"12\" text-anchor=\"middle\">"
      << tick_label(t, ax.log) << "</text>\n";
  }
  for (double t : ticks(ay)) {
    const double y = Y(t);
    o << "<line x1=\"" << num(L) << "\" y1=\"" << num(y) << "\" x2=\"" << num(L + W) << "\" y2=\"" << num(y)
      << "\" stroke=\"#e0e0e0\"/>\n";
    o << "<text x=\"" << num(L - 8) << "\" y=\"" << num(y + 4) << "\" font-size=\"12\" text-anchor=\"end\">"
      << tick_label(t, ay.log) << "</text>\n";
  }
  o << "<rect x=\"" << num(L) << "\" y=\"" << num(T) << "\" width=\"" << num(W) << "\" height=\"" << num(H)
    << "\" fill=\"none\" stroke=\"#333\"/>\n";
  o << "<text x=\"" << num(L + W / 2) << "\" y=\"" << num(p.height - 22) << "\" font-size=\"13\" text-anchor=\"middle\">"
    << esc(p.xlabel) << "</text>\n";
  o << "<text transform=\"translate(22," << num(T + H / 2) << ") rotate(-90)\" font-size=\"13\" text-anchor=\"middle\">"
    << esc(p.ylabel) << "</text>\n";
  // Series. A point label is skipped where it would overlap one already drawn (or a marker).
  struct Box {
    double x0, y0, x1, y1;
  };
  std::vector<Box> taken;
  for (const PlotSeries& s : p.series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (ok(ax, s.x[i]) && ok(ay, s.y[i])) taken.push_back({X(s.x[i]) - 4, Y(s.y[i]) - 4, X(s.x[i]) + 4, Y(s.y[i]) + 4});
  auto free_box = [&](const Box& b) {
    for (const Box& t : taken)
      if (b.x0 < t.x1 && t.x0 < b.x1 && b.y0 < t.y1 && t.y0 < b.y1) return false;
    return true;
  };
  int idx = 0;
  for (const PlotSeries& s : p.series) {
    std::string pts;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (ok(ax, s.x[i]) && ok(ay, s.y[i])) pts += num(X(s.x[i])) + "," + num(Y(s.y[i])) + " ";
    if (s.line && !pts.empty())
      o << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"2\" points=\"" << pts << "\"/>\n";
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!ok(ax, s.x[i]) || !ok(ay, s.y[i])) continue;
      o << "<circle cx=\"" << num(X(s.x[i])) << "\" cy=\"" << num(Y(s.y[i])) << "\" r=\"3.5\" fill=\"" << s.color
        << "\"/>\n";
      if (i < s.labels.size() && !s.labels[i].empty()) {
        const Box b{X(s.x[i]) + 6, Y(s.y[i]) - 15, X(s.x[i]) + 6 + 5.6 * static_cast<double>(s.labels[i].size()),
                    Y(s.y[i]) - 5};
        if (!free_box(b)) continue;
        taken.push_back(b);
        o << "<text x=\"" << num(X(s.x[i]) + 6) << "\" y=\"" << num(Y(s.y[i]) - 6) << "\" font-size=\"10\" fill=\""
          << s.color << "\">" << esc(s.labels[i]) << "</text>\n";
      }
    }
    const double ly = T + 14 + 20 * idx;
    o << "<line x1=\"" << num(L + W + 16) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(L + W + 40) << "\" y2=\""
      << num(ly) << "\" stroke=\"" << s.color << "\" stroke-width=\"2\"/>\n";
    o << "<circle cx=\"" << num(L + W + 28) << "\" cy=\"" << num(ly) << "\" r=\"3.5\" fill=\"" << s.color << "\"/>\n";
    o << "<text x=\"" << num(L + W + 46) << "\" y=\"" << num(ly + 4) << "\" font-size=\"12\">" << esc(s.name)
      << "</text>\n";
    ++idx;
  }
  o << "</svg>\n";
  return o.str();
}

bool write_svg(const Plot& p, const std::string& path) {
  std::ofstream f(path);
  if (!f) return false;
  f << render_svg(p);
  return static_cast<bool>(f);
}

}  // namespace bench
