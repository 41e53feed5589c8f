// The debrief page of one scored session (staplesim report): a self-contained HTML file (no
// network: inline CSS, inline SVG plots, frames embedded as base64 PNG).
#pragma once
#include <string>
#include <vector>

#include "scoring/score.hpp"

namespace scoring {

struct ReportFrame {
  int64_t step = 0;
  std::string label;  // "fire", "insert anvil" ...
  std::string png;    // PNG file bytes
};

std::string debrief_html(const ScoreResult& r, const std::vector<ReportFrame>& frames);

std::string base64(const std::string& bytes);

}  // namespace scoring
