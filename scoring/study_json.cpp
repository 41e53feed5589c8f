// study.json (schemas/study.schema.json).
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "scoring/study_output.hpp"

namespace scoring {
namespace {

using nlohmann::json;
using nlohmann::ordered_json;

ordered_json num(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }
ordered_json num(const std::optional<double>& v) { return v ? num(*v) : ordered_json(nullptr); }

ordered_json session_id(const SessionScore& s) {
  ordered_json j;
  j["digest"] = s.digest;
  j["file"] = s.file;
  j["study"] = s.study;
  j["participant"] = s.participant;
  j["cohort"] = s.cohort;
  j["attempt"] = s.attempt ? ordered_json(*s.attempt) : ordered_json(nullptr);
  j["experience"] = s.experience;
  j["status"] = s.status;
  j["synthetic"] = s.synthetic;
  j["scene_digest"] = s.scene_digest;
  return j;
}

ordered_json summary(const stats::Summary& s) {
  ordered_json j;
  j["n"] = s.n;
  j["median"] = num(s.median);
  j["q1"] = num(s.q1);
  j["q3"] = num(s.q3);
  j["iqr"] = num(s.iqr);
  j["mean"] = num(s.mean);
  j["sd"] = num(s.sd);
  j["min"] = num(s.min);
  j["max"] = num(s.max);
  return j;
}

}  // namespace

std::string study_json(const StudyResult& r) {
  ordered_json j;
  j["format"] = "staplesim-study";
  j["version"] = 1;
  j["studies"] = r.studies;
  j["scene_digest"] = r.scene_digest;
  j["methods"] = {
      {"quantiles", "R type 7 (Hyndman & Fan 1996); IQR = q3 - q1; SD with n - 1"},
      {"mann_whitney", "two-sided; exact null distribution when both n < 50 and no ties, else normal approximation with tie and continuity correction (R wilcox.test); rank-biserial = 2U/(n_a n_b) - 1 (> 0: first cohort larger); r = |z|/sqrt(N), z tie-corrected without continuity correction"},
      {"kruskal_wallis", "H with tie correction, chi-square with k - 1 df (R kruskal.test); Dunn (1964) z with tie correction, Holm within the pairs"},
      {"holm", "across metrics, per family (Kruskal-Wallis; each pair of cohorts)"},
      {"cronbach_alpha", "complete rows only, reverse-scored items scored scale + 1 - answer"},
      {"cusum", "failure = attempt worse than the proficiency level; Bolsin & Colson (2000) SPRT CUSUM"}};
  j["cohorts"] = r.cohorts;
  ordered_json inc = ordered_json::array();
  for (const SessionScore& s : r.included) inc.push_back(session_id(s));
  j["sessions"] = inc;
  ordered_json exc = ordered_json::array();
  for (const ExcludedSession& e : r.excluded) {
    ordered_json x = session_id(e.s);
    x["reason"] = e.reason;
    exc.push_back(x);
  }
  j["excluded"] = exc;
  ordered_json per_cohort = ordered_json::array();
  for (const std::string& c : r.cohorts) {
    std::set<std::string> ps;
    int n = 0;
    for (const SessionScore& s : r.included)
      if (s.cohort == c) { ps.insert(s.participant); ++n; }
    per_cohort.push_back({{"cohort", c}, {"participants", ps.size()}, {"sessions", n}});
  }
  j["cohort_sizes"] = per_cohort;
  ordered_json ms = ordered_json::array();
  for (const MetricStudy& m : r.metrics) {
    ordered_json x;
    x["id"] = m.info.id;
    x["group"] = m.info.group;
    x["unit"] = m.info.unit;
    x["lower_is_better"] = m.info.lower_is_better;
    x["headline"] = m.info.headline;
    x["definition"] = m.info.definition;
    ordered_json pc = ordered_json::array();
    for (size_t c = 0; c < r.cohorts.size(); ++c) {
      ordered_json s = summary(m.summary[c]);
      s["cohort"] = r.cohorts[c];
      s["missing"] = m.missing[c];
      pc.push_back(s);
    }
    x["cohorts"] = pc;
    ordered_json pairs = ordered_json::array();
    for (const PairTest& p : m.pairs) {
      ordered_json t;
      t["a"] = r.cohorts[static_cast<size_t>(p.a)];
      t["b"] = r.cohorts[static_cast<size_t>(p.b)];
      t["n_a"] = p.mw.nx;
      t["n_b"] = p.mw.ny;
      t["u"] = p.mw.w;
      t["p"] = num(p.mw.p);
      t["p_holm"] = num(p.p_holm);
      t["exact"] = p.mw.exact;
      t["z"] = num(p.mw.z);
      t["rank_biserial"] = num(p.mw.rank_biserial);
      t["r"] = num(p.mw.r);
      pairs.push_back(t);
    }
    x["mann_whitney"] = pairs;
    if (m.kw) {
      ordered_json k;
      k["h"] = num(m.kw->h);
      k["df"] = m.kw->df;
      k["p"] = num(m.kw->p);
      k["p_holm"] = num(m.kw_p_holm);
      ordered_json d = ordered_json::array();
      for (const stats::DunnPair& dp : m.kw->dunn)
        d.push_back({{"a", r.cohorts[static_cast<size_t>(dp.a)]}, {"b", r.cohorts[static_cast<size_t>(dp.b)]},
                     {"z", num(dp.z)}, {"p", num(dp.p)}, {"p_holm", num(dp.p_holm)}});
      k["dunn"] = d;
      x["kruskal_wallis"] = k;
    } else {
      x["kruskal_wallis"] = nullptr;
    }
    ms.push_back(x);
  }
  j["metrics"] = ms;
  if (r.face) {
    const FaceValidity& f = *r.face;
    ordered_json fv;
    fv["instrument"] = f.instrument;
    fv["version"] = f.version;
    fv["participants"] = f.participants;
    auto alpha = [](const stats::CronbachAlpha& a) {
      return ordered_json{{"alpha", num(a.alpha)}, {"items", a.items}, {"complete_rows", a.complete_rows},
                          {"excluded_rows", a.excluded_rows}};
    };
    fv["cronbach_alpha"] = alpha(f.alpha);
    ordered_json abc = ordered_json::array();
    for (size_t c = 0; c < r.cohorts.size(); ++c) {
      ordered_json a = alpha(f.alpha_by_cohort[c]);
      a["cohort"] = r.cohorts[c];
      abc.push_back(a);
    }
    fv["cronbach_alpha_by_cohort"] = abc;
    ordered_json items = ordered_json::array();
    for (const ItemStudy& it : f.items) {
      ordered_json x;
      x["id"] = it.id;
      x["domain"] = it.domain;
      x["text"] = it.text;
      x["scale"] = it.scale;
      x["reverse_scored"] = it.reverse_scored;
      ordered_json pc = ordered_json::array();
      for (size_t c = 0; c < r.cohorts.size(); ++c) {
        ordered_json s = summary(it.summary[c]);
        s["cohort"] = r.cohorts[c];
        s["share_favourable"] = num(it.share_favourable[c]);
        s["declined"] = it.declined[c];
        pc.push_back(s);
      }
      x["cohorts"] = pc;
      items.push_back(x);
    }
    fv["items"] = items;
    j["face_validity"] = fv;
  } else {
    j["face_validity"] = nullptr;
  }
  ordered_json lcs = ordered_json::array();
  for (const LearningCurve& lc : r.learning) {
    ordered_json x;
    x["metric"] = lc.metric;
    x["lower_is_better"] = lc.lower_is_better;
    x["attempts"] = lc.attempts;
    x["expert_band"] = {{"q1", num(lc.expert_q1)}, {"q3", num(lc.expert_q3)}};
    x["proficiency"] = {{"level", num(lc.proficiency)}, {"source", lc.proficiency_source}};
    ordered_json med = ordered_json::array();
    for (size_t c = 0; c < r.cohorts.size(); ++c) {
      ordered_json row = ordered_json::array();
      for (const auto& v : lc.median[c]) row.push_back(num(v));
      med.push_back({{"cohort", r.cohorts[c]}, {"median_by_attempt", row},
                     {"improved", lc.improved[c] ? ordered_json(*lc.improved[c]) : ordered_json(nullptr)}});
    }
    x["cohorts"] = med;
    ordered_json ps = ordered_json::array();
    for (const ParticipantCurve& pc : lc.participants) {
      ordered_json p;
      p["participant"] = pc.participant;
      p["cohort"] = r.cohorts[static_cast<size_t>(pc.cohort)];
      ordered_json pts = ordered_json::array();
      for (const auto& [a, v] : pc.points) pts.push_back({a, num(v)});
      p["values"] = pts;
      ordered_json path = ordered_json::array();
      for (double v : pc.cusum.path) path.push_back(num(v));
      p["cusum"] = path;
      p["cusum_proficient_at"] = pc.cusum.first_below > 0 ? ordered_json(pc.cusum.first_below) : ordered_json(nullptr);
      p["cusum_alarm_at"] = pc.cusum.first_above > 0 ? ordered_json(pc.cusum.first_above) : ordered_json(nullptr);
      ps.push_back(p);
    }
    x["participants"] = ps;
    if (!lc.participants.empty() && lc.proficiency) {
      const stats::Cusum& c0 = lc.participants.front().cusum;
      x["cusum"] = {{"p0", r.cusum.p0}, {"p1", r.cusum.p1}, {"alpha", r.cusum.alpha}, {"beta", r.cusum.beta},
                    {"s", num(c0.s)}, {"h0", num(c0.h0)}, {"h1", num(c0.h1)}};
    } else {
      x["cusum"] = nullptr;
    }
    lcs.push_back(x);
  }
  j["learning_curves"] = lcs;
  j["notes"] = r.notes;
  return j.dump(1) + "\n";
}

}  // namespace scoring
