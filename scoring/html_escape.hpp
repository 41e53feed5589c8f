// Escaping text for HTML and SVG (element content and double-quoted attribute values), shared by
// the debrief report, the study report and plots, and the benchmark plots.
#pragma once
#include <string>

namespace scoring {

inline std::string html_escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

}  // namespace scoring
