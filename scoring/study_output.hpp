// Writers of a study's results (issue 14): study.json (schemas/study.schema.json), the wide and
// the tidy long CSV, SVG plots and the self-contained report.html. Every output is a function of
// the StudyResult only (no paths of the machine, no clock), so the same sessions give the same bytes.
#pragma once
#include <string>
#include <vector>

#include "scoring/study_analysis.hpp"

namespace scoring {

std::string study_json(const StudyResult& r);
// One row per session (included and excluded): identification, inclusion, every metric with its
// unit in the column name, the leak-risk index and every component (raw value and points).
std::string study_wide_csv(const StudyResult& r);
// One row per (included session, metric) with a value or an empty value.
std::string study_long_csv(const StudyResult& r);

struct SvgFile {
  std::string name;  // e.g. box_time.total_s.svg
  std::string svg;
};
std::vector<SvgFile> study_plots(const StudyResult& r);
std::string study_report_html(const StudyResult& r, const std::vector<SvgFile>& plots);

// Writes all of the above into `dir` (created); returns the file names written.
std::vector<std::string> write_study(const StudyResult& r, const std::string& dir);

// Number formatting shared by the CSV, SVG and HTML writers: "" for NaN, else %.6g.
std::string fmt_num(double v);

}  // namespace scoring
