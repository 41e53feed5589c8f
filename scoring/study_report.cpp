// report.html: one self-contained page (inline CSS and SVG, no scripts, no external files) with
// the tables as a validation paper prints them, and write_study() that writes every output.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "scoring/study_output.hpp"
#include "scoring/html_escape.hpp"

namespace scoring {
namespace {

std::string esc(const std::string& s) { return scoring::html_escape(s); }

std::string p_str(double p) {
  if (!std::isfinite(p)) return "&ndash;";
  if (p < 0.001) return "&lt;0.001";
  char b[16];
  std::snprintf(b, sizeof b, "%.3f", p);
  return b;
}

std::string med_iqr(const stats::Summary& s) {
  if (s.n == 0) return "&ndash;";
  return fmt_num(s.median) + " (" + fmt_num(s.q1) + "&ndash;" + fmt_num(s.q3) + ")";
}

std::string f2(double v) {
  if (!std::isfinite(v)) return "&ndash;";
  char b[16];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

}  // namespace

std::string study_report_html(const StudyResult& r, const std::vector<SvgFile>& plots) {
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>staplesim validation study</title>\n";
  h += "<style>body{font-family:Georgia,serif;max-width:1100px;margin:2em auto;color:#222}"
       "table{border-collapse:collapse;margin:1em 0;font-size:13px}caption{text-align:left;font-weight:bold;margin-bottom:.4em}"
       "th,td{padding:3px 8px;text-align:right}th{border-bottom:1px solid #000}thead tr:first-child th{border-top:2px solid #000}"
       "tbody tr:last-child td{border-bottom:2px solid #000}td.l,th.l{text-align:left}.sig{font-weight:bold}"
       ".note{font-size:12px;color:#555}.plots svg{margin:4px;border:1px solid #ddd}.synthetic{background:#fff3cd;padding:6px 10px;border:1px solid #e0c060}"
       "</style></head><body>\n";
  h += "<h1>Validation study</h1>\n";
  std::string studies;
  for (const std::string& s : r.studies) studies += (studies.empty() ? "" : ", ") + esc(s.empty() ? "(no study id)" : s);
  h += "<p>Study: " + studies + ". Scene digest: <code>" + esc(r.scene_digest) + "</code>. " +
       std::to_string(r.included.size()) + " sessions analysed, " + std::to_string(r.excluded.size()) + " excluded.</p>\n";
  int synthetic = 0;
  for (const SessionScore& s : r.included) synthetic += s.synthetic ? 1 : 0;
  if (synthetic > 0)
    h += "<p class=\"synthetic\">" + std::to_string(synthetic) + " of the analysed sessions are SYNTHETIC (made by staplesim synth-study from seeded error models), not recordings of people.</p>\n";

  // Table 1: participants.
  h += "<table><caption>Table 1. Participants and sessions per cohort</caption><thead><tr><th class=\"l\">Cohort</th><th>Participants</th><th>Sessions</th><th class=\"l\">Experience</th></tr></thead><tbody>\n";
  for (const std::string& c : r.cohorts) {
    std::set<std::string> ps, ex;
    int n = 0;
    for (const SessionScore& s : r.included)
      if (s.cohort == c) { ps.insert(s.participant); ++n; if (!s.experience.empty()) ex.insert(s.experience); }
    std::string e;
    for (const std::string& x : ex) e += (e.empty() ? "" : ", ") + esc(x);
    h += "<tr><td class=\"l\">" + esc(c) + "</td><td>" + std::to_string(ps.size()) + "</td><td>" + std::to_string(n) +
         "</td><td class=\"l\">" + e + "</td></tr>\n";
  }
  h += "</tbody></table>\n";

  // Table 2: construct validity, one row per metric; the pair of the first and the last cohort
  // (novice vs expert) in the table, every pair in Table 3.
  const size_t nc = r.cohorts.size();
  const int first = 0, last = static_cast<int>(nc) - 1;
  std::vector<std::string> unmeasured;
  h += "<table><caption>Table 2. Construct validity: median (IQR) per cohort, between-cohort tests</caption><thead><tr><th class=\"l\">Metric</th>";
  for (const std::string& c : r.cohorts) h += "<th>" + esc(c) + "</th>";
  if (nc >= 3) h += "<th>H</th><th>p</th><th>p (Holm)</th>";
  if (nc >= 2)
    h += "<th>U (" + esc(r.cohorts[0]) + " vs " + esc(r.cohorts[nc - 1]) + ")</th><th>p</th><th>p (Holm)</th><th>r</th><th>r<sub>rb</sub></th>";
  h += "</tr></thead><tbody>\n";
  for (const MetricStudy& m : r.metrics) {
    int n = 0;
    for (const auto& v : m.values) n += static_cast<int>(v.size());
    if (n == 0) { unmeasured.push_back(m.info.id); continue; }
    h += "<tr><td class=\"l\">" + esc(m.info.id) + (m.info.unit.empty() ? "" : " [" + esc(m.info.unit) + "]") +
         (m.info.lower_is_better ? " &darr;" : " &uarr;") + "</td>";
    for (size_t c = 0; c < nc; ++c) h += "<td>" + med_iqr(m.summary[c]) + "</td>";
    if (nc >= 3) {
      const std::string cls = m.kw && m.kw_p_holm < 0.05 ? " class=\"sig\"" : "";
      h += "<td>" + (m.kw ? f2(m.kw->h) : "&ndash;") + "</td><td>" + (m.kw ? p_str(m.kw->p) : "&ndash;") + "</td><td" + cls +
           ">" + (m.kw ? p_str(m.kw_p_holm) : "&ndash;") + "</td>";
    }
    if (nc >= 2) {
      const PairTest* pt = nullptr;
      for (const PairTest& p : m.pairs)
        if (p.a == first && p.b == last) pt = &p;
      if (pt) {
        const std::string cls = pt->p_holm < 0.05 ? " class=\"sig\"" : "";
        h += "<td>" + fmt_num(pt->mw.w) + (pt->mw.exact ? "" : "*") + "</td><td>" + p_str(pt->mw.p) + "</td><td" + cls + ">" +
             p_str(pt->p_holm) + "</td><td>" + f2(pt->mw.r) + "</td><td>" + f2(pt->mw.rank_biserial) + "</td>";
      } else {
        h += "<td>&ndash;</td><td></td><td></td><td></td><td></td>";
      }
    }
    h += "</tr>\n";
  }
  h += "</tbody></table>\n<p class=\"note\">Quartiles R type 7. Two-sided Mann&ndash;Whitney U, exact null distribution without ties "
       "and n &lt; 50 (* = normal approximation with tie and continuity correction); r = |z|/&radic;N; r<sub>rb</sub> = rank-biserial "
       "(&gt; 0: the first cohort scores higher). Kruskal&ndash;Wallis H with tie correction; Holm across metrics per family. "
       "&darr; lower is better, &uarr; higher is better. Bold: p (Holm) &lt; 0.05.";
  if (!unmeasured.empty()) {
    h += " Not measured in any analysed session:";
    for (size_t i = 0; i < unmeasured.size(); ++i) h += (i ? ", " : " ") + esc(unmeasured[i]);
    h += ".";
  }
  h += "</p>\n";

  // Table 3: every pair of cohorts (Mann-Whitney) and Dunn's test after Kruskal-Wallis.
  if (nc >= 2) {
    h += "<table><caption>Table 3. Pairwise comparisons: Mann&ndash;Whitney U (Holm across metrics) and Dunn's z (Holm within the metric)</caption><thead><tr><th class=\"l\">Metric</th><th class=\"l\">Pair</th><th>U</th><th>p</th><th>p (Holm)</th><th>r</th><th>r<sub>rb</sub></th><th>Dunn z</th><th>p</th><th>p (Holm)</th></tr></thead><tbody>\n";
    for (const MetricStudy& m : r.metrics)
      for (const PairTest& p : m.pairs) {
        const stats::DunnPair* d = nullptr;
        if (m.kw)
          for (const stats::DunnPair& x : m.kw->dunn)
            if (x.a == p.a && x.b == p.b) d = &x;
        h += "<tr><td class=\"l\">" + esc(m.info.id) + "</td><td class=\"l\">" + esc(r.cohorts[static_cast<size_t>(p.a)]) + " vs " +
             esc(r.cohorts[static_cast<size_t>(p.b)]) + "</td><td>" + fmt_num(p.mw.w) + (p.mw.exact ? "" : "*") + "</td><td>" +
             p_str(p.mw.p) + "</td><td" + (p.p_holm < 0.05 ? " class=\"sig\"" : "") + ">" + p_str(p.p_holm) + "</td><td>" +
             f2(p.mw.r) + "</td><td>" + f2(p.mw.rank_biserial) + "</td><td>" + (d ? f2(d->z) : "&ndash;") + "</td><td>" +
             (d ? p_str(d->p) : "&ndash;") + "</td><td>" + (d ? p_str(d->p_holm) : "&ndash;") + "</td></tr>\n";
      }
    h += "</tbody></table>\n";
  }

  // Face validity.
  if (r.face) {
    const FaceValidity& f = *r.face;
    h += "<table><caption>Table 4. Face validity (" + esc(f.instrument) + " v" + esc(f.version) +
         "): median (IQR), mean &plusmn; SD and share rating 4&ndash;5 per cohort</caption><thead><tr><th class=\"l\">Item</th>";
    for (const std::string& c : r.cohorts) h += "<th>" + esc(c) + "</th>";
    h += "</tr></thead><tbody>\n";
    for (const ItemStudy& it : f.items) {
      h += "<tr><td class=\"l\">" + esc(it.text) + (it.reverse_scored ? " (R)" : "") + "</td>";
      for (size_t c = 0; c < nc; ++c) {
        const stats::Summary& s = it.summary[c];
        h += "<td>" + med_iqr(s) + "<br>" + f2(s.mean) + " &plusmn; " + f2(s.sd) + "<br>" +
             (std::isfinite(it.share_favourable[c]) ? fmt_num(100 * it.share_favourable[c]) + " %" : "&ndash;") + "</td>";
      }
      h += "</tr>\n";
    }
    h += "</tbody></table>\n<p class=\"note\">(R) reverse-scored: shown and analysed as scale + 1 &minus; answer, so higher is "
         "more favourable throughout. Cronbach's &alpha; = " + f2(f.alpha.alpha) + " (" + std::to_string(f.alpha.items) + " items, " +
         std::to_string(f.alpha.complete_rows) + " complete answer sets, " + std::to_string(f.alpha.excluded_rows) +
         " incomplete excluded).</p>\n";
  }

  // Learning.
  if (!r.learning.empty()) {
    h += "<table><caption>Table 5. Learning: cohort median per attempt (headline metrics)</caption><thead><tr><th class=\"l\">Metric</th><th class=\"l\">Cohort</th>";
    const std::vector<int64_t>& att = r.learning.front().attempts;
    for (int64_t a : att) h += "<th>attempt " + std::to_string(a) + "</th>";
    h += "<th class=\"l\">improved</th><th>expert band</th></tr></thead><tbody>\n";
    for (const LearningCurve& lc : r.learning)
      for (size_t c = 0; c < nc; ++c) {
        h += "<tr><td class=\"l\">" + esc(lc.metric) + "</td><td class=\"l\">" + esc(r.cohorts[c]) + "</td>";
        for (size_t i = 0; i < lc.attempts.size(); ++i) h += "<td>" + (lc.median[c][i] ? fmt_num(*lc.median[c][i]) : "&ndash;") + "</td>";
        h += "<td class=\"l\">" + std::string(lc.improved[c] ? (*lc.improved[c] ? "yes" : "no") : "&ndash;") + "</td><td>" +
             (lc.expert_q1 ? fmt_num(*lc.expert_q1) + "&ndash;" + fmt_num(*lc.expert_q3) : "&ndash;") + "</td></tr>\n";
      }
    h += "</tbody></table>\n";
    if (!r.learning.empty() && r.learning.front().proficiency && !r.learning.front().participants.empty()) {
      const stats::Cusum& c0 = r.learning.front().participants.front().cusum;
      h += "<p class=\"note\">CUSUM: an attempt fails when worse than the proficiency level (default: the expert cohort's worse "
           "quartile); p0 = " + fmt_num(r.cusum.p0) + ", p1 = " + fmt_num(r.cusum.p1) + ", &alpha; = " + fmt_num(r.cusum.alpha) +
           ", &beta; = " + fmt_num(r.cusum.beta) + ": s = " + fmt_num(c0.s) + ", decision limits h1 = " + fmt_num(c0.h1) +
           " and &minus;h0 = " + fmt_num(-c0.h0) + ".</p>\n";
    }
  }

  if (!r.excluded.empty()) {
    h += "<table><caption>Excluded sessions</caption><thead><tr><th class=\"l\">Session</th><th class=\"l\">Participant</th><th class=\"l\">Cohort</th><th>Attempt</th><th class=\"l\">Reason</th></tr></thead><tbody>\n";
    for (const ExcludedSession& e : r.excluded)
      h += "<tr><td class=\"l\">" + esc(e.s.file.empty() ? e.s.digest : e.s.file) + "</td><td class=\"l\">" + esc(e.s.participant) +
           "</td><td class=\"l\">" + esc(e.s.cohort) + "</td><td>" + (e.s.attempt ? std::to_string(*e.s.attempt) : "") +
           "</td><td class=\"l\">" + esc(e.reason) + "</td></tr>\n";
    h += "</tbody></table>\n";
  }
  for (const std::string& n : r.notes) h += "<p class=\"note\">" + esc(n) + "</p>\n";

  h += "<h2>Figures</h2>\n<div class=\"plots\">\n";
  for (const SvgFile& p : plots) h += p.svg;
  h += "</div>\n</body></html>\n";
  return h;
}

std::vector<std::string> write_study(const StudyResult& r, const std::string& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(fs::path(dir) / "plots");
  std::vector<std::string> names;
  auto put = [&](const std::string& name, const std::string& text) {
    const fs::path p = fs::path(dir) / name;
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) throw std::runtime_error("cannot write " + p.string());
    names.push_back(name);
  };
  const std::vector<SvgFile> plots = study_plots(r);
  put("study.json", study_json(r));
  put("sessions_wide.csv", study_wide_csv(r));
  put("metrics_long.csv", study_long_csv(r));
  for (const SvgFile& p : plots) put("plots/" + p.name, p.svg);
  put("report.html", study_report_html(r, plots));
  return names;
}

}  // namespace scoring
