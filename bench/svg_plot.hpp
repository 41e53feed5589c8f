// A small hand-written SVG line plot (no dependencies) for the benchmark suites: linear or log axes,
// one polyline with markers per series, decade ticks on log axes, a legend.
#pragma once
#include <array>
#include <string>
#include <vector>

namespace bench {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  std::string color = "#1f77b4";
  bool line = true;                 // false: markers only
  std::vector<std::string> labels;  // optional text next to each point (e.g. "dt=1ms")
};

struct Plot {
  std::string title, xlabel, ylabel;
  bool logx = true, logy = true;
  int width = 980, height = 600;
  std::vector<PlotSeries> series;
};

// The SVG document (points with non-finite or, on a log axis, non-positive coordinates are skipped).
std::string render_svg(const Plot& p);
// Writes render_svg(p) to `path`; returns false if the file cannot be written.
bool write_svg(const Plot& p, const std::string& path);

// A colour of a fixed palette.
std::string palette(int i);

}  // namespace bench
