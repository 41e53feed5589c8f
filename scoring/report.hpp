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

// Frames of the session at r.key_events (the state after each event's step), rendered off-screen
// (backend "auto", "osmesa" or "egl"; replay/render.hpp).
std::vector<ReportFrame> render_key_frames(const std::string& db, const ScoreResult& r, const std::string& backend,
                                           int width, int height);

std::string base64(const std::string& bytes);

}  // namespace scoring
